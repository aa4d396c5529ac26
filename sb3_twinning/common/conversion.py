"""SB3 ``Actor`` (net_arch=[]) ⇄ :class:`LinearTanhPolicy` — both are the policy of paper eq. (6).

An SB3 ``Actor`` with no hidden layer is ``mu = Sequential(Linear(obs_dim, action_dim), Tanh())``;
SB3 then maps its output from [−1, 1] to [a_min, a_max] with ``unscale_action``:
a = a_min + (tanh(W e + b) + 1) / 2 · (a_max − a_min), i.e. eq. (6) with the same W and b.
"""

from __future__ import annotations

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.td3.policies import Actor
from torch import nn

from sb3_twinning.common.twin import LinearTanhPolicy


def linear_layer(actor: Actor) -> nn.Linear:
    """The single ``Linear`` of an eq.-(6) actor; ValueError if the actor has hidden layers.

    :param actor: an SB3 TD3/DDPG actor built with ``net_arch=[]``.
    """
    layers = list(actor.mu)
    if len(layers) != 2 or not isinstance(layers[0], nn.Linear) or not isinstance(layers[1], nn.Tanh):
        raise ValueError(
            "the actor must be Linear -> Tanh (net_arch=[], paper eq. 6), "
            f"got {[type(m).__name__ for m in layers]}"
        )
    return layers[0]


def actor_to_policy(actor: Actor, action_space: spaces.Box) -> LinearTanhPolicy:
    """Read W, b of an eq.-(6) actor into a numpy :class:`LinearTanhPolicy`.

    :param actor: the actor (``net_arch=[]``).
    :param action_space: its Box action space (a_min = ``low``, a_max = ``high``).
    """
    layer = linear_layer(actor)
    with th.no_grad():
        weight = layer.weight.detach().cpu().numpy().astype(np.float64)
        bias = layer.bias.detach().cpu().numpy().astype(np.float64)
    return LinearTanhPolicy(weight, bias, action_space.low, action_space.high)


def policy_to_actor(policy: LinearTanhPolicy, actor: Actor) -> None:
    """Write W, b of ``policy`` into ``actor`` in place (same parameter objects: optimisers stay valid).

    :param policy: the eq.-(6) policy; its W must have the actor's shape and finite entries.
    :param actor: the destination actor (``net_arch=[]``).
    """
    layer = linear_layer(actor)
    if policy.weight.shape != tuple(layer.weight.shape):
        raise ValueError(
            f"policy W has shape {policy.weight.shape}, the actor expects {tuple(layer.weight.shape)}"
        )
    if not np.all(np.isfinite(policy.params)):
        raise ValueError("refusing to write non-finite policy weights into the actor")
    with th.no_grad():
        layer.weight.copy_(th.as_tensor(policy.weight, dtype=layer.weight.dtype))
        layer.bias.copy_(th.as_tensor(policy.bias, dtype=layer.bias.dtype))
