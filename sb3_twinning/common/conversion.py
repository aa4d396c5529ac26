"""SB3 actor ⇄ the numpy policy the twin evaluates (eq. 6 and its MLP generalisation).

An SB3 TD3/DDPG ``Actor`` is ``mu = Sequential(Linear, act, …, Linear, Tanh)`` (``create_mlp`` with
``squash_output=True``) followed by ``unscale_action``: a = a_min + (tanh(z_L) + 1) / 2 · (a_max − a_min).
SAC's stochastic ``Actor`` (without gSDE) acts deterministically (``deterministic=True``) with the tanh of
its mean, ``tanh(mu(latent_pi(e)))`` with ``latent_pi = Sequential(Linear, act, …)`` and ``mu`` a ``Linear``:
the same function, so the twin evaluates and optimises that deterministic action and leaves the log-std
head alone.

- No hidden layer (``net_arch=[]``): ``mu = Sequential(Linear(obs_dim, action_dim), Tanh())`` is exactly the
  policy of eq. (6) with the same W and b, read into a :class:`~sb3_twinning.common.twin_policies.LinearTanhPolicy`
  (the twin's fast path for the drone).
- Hidden layers: an :class:`~sb3_twinning.common.twin_policies.SquashedMLP` with the same layer sizes, hidden
  activation and parameters, flat in the order of ``parameters_to_vector(mu.parameters())``.

Both directions copy values only: :func:`policy_to_actor` writes into the actor's existing parameter
tensors, so its optimiser (and anything else holding the parameters) stays valid.
"""

from __future__ import annotations

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.sac.policies import Actor as SACActor
from stable_baselines3.td3.policies import Actor
from torch import nn

from sb3_twinning.common.twin_policies import ACTIVATIONS, LinearTanhPolicy, SquashedMLP, TwinPolicy

#: Parameters of the hidden activations the numpy/compiled twin policies implement (torch's defaults).
_ACTIVATION_SETTINGS: dict[str, dict[str, float]] = {
    "LeakyReLU": {"negative_slope": 0.01},
    "ELU": {"alpha": 1.0},
}


def _check_activation(module: nn.Module) -> str:
    """The :data:`~sb3_twinning.common.twin_policies.ACTIVATIONS` name of a hidden activation module."""
    name = type(module).__name__
    if name not in ACTIVATIONS or type(module) is not getattr(nn, name):
        raise ValueError(
            f"the twin implements the hidden activations {sorted(ACTIVATIONS)} (torch.nn classes), got "
            f"{type(module).__module__}.{type(module).__qualname__}"
        )
    for attribute, expected in _ACTIVATION_SETTINGS.get(name, {}).items():
        if getattr(module, attribute) != expected:
            raise ValueError(
                f"the twin implements {name} with {attribute}={expected} only, got {getattr(module, attribute)}"
            )
    return name


def squashed_modules(actor: nn.Module) -> list[nn.Module]:
    """The modules of an SB3 actor's deterministic action in order, ``Linear, act, …, Linear, Tanh``.

    :param actor: a TD3/DDPG ``Actor`` (its ``mu``) or a SAC ``Actor`` without gSDE (``latent_pi``, ``mu``
        and the tanh its distribution squashes with).
    """
    if isinstance(actor, SACActor):
        if actor.use_sde:
            raise ValueError(
                "the twin evaluates SAC's deterministic action tanh(mu); gSDE actors (use_sde=True) are not supported"
            )
        return [*actor.latent_pi, actor.mu, nn.Tanh()]
    if isinstance(actor, Actor):
        return list(actor.mu)
    raise ValueError(
        f"the twin reads SB3's TD3/DDPG and SAC actors, got {type(actor).__module__}.{type(actor).__qualname__}"
    )


def actor_layers(actor: nn.Module) -> tuple[list[nn.Linear], str | None]:
    """The ``Linear`` layers of a squashed SB3 actor and its hidden activation (None without hidden layer).

    ValueError unless the actor's :func:`squashed_modules` are ``Linear, act, Linear, act, …, Linear, Tanh``
    with one activation class of :data:`~sb3_twinning.common.twin_policies.ACTIVATIONS` (LeakyReLU with slope
    0.01, ELU with α = 1) and biases on every layer.

    :param actor: an SB3 TD3/DDPG or SAC actor (any ``net_arch``).
    """
    modules = squashed_modules(actor)
    shape = [type(m).__name__ for m in modules]
    if not modules or len(modules) % 2 or not isinstance(modules[-1], nn.Tanh):
        raise ValueError(
            f"the actor must be Linear, act, ..., Linear, Tanh (SB3's squashed MLP), got {shape}"
        )
    linears = [m for m in modules[0:-1:2] if isinstance(m, nn.Linear) and m.bias is not None]
    if len(linears) != len(modules) // 2:
        raise ValueError(f"every other module of the actor must be a Linear layer with bias, got {shape}")
    names = {_check_activation(m) for m in modules[1:-1:2]}
    if len(names) > 1:
        raise ValueError(f"the actor's hidden activations must all be of one class, got {shape}")
    return linears, (names.pop() if names else None)


def _sizes(linears: list[nn.Linear]) -> tuple[int, ...]:
    return (linears[0].in_features, *(layer.out_features for layer in linears))


def _to_numpy(tensor: th.Tensor) -> np.ndarray:
    return tensor.detach().cpu().numpy().astype(np.float64)


def actor_to_policy(actor: nn.Module, action_space: spaces.Box) -> TwinPolicy:
    """The actor as a numpy policy: a :class:`LinearTanhPolicy` (eq. 6) without hidden layer, else an
    :class:`SquashedMLP`.

    :param actor: the SB3 TD3/DDPG or SAC actor.
    :param action_space: its Box action space (a_min = ``low``, a_max = ``high``).
    """
    linears, activation = actor_layers(actor)
    with th.no_grad():
        if activation is None:
            (layer,) = linears
            return LinearTanhPolicy(
                _to_numpy(layer.weight), _to_numpy(layer.bias), action_space.low, action_space.high
            )
        flat = _to_numpy(
            nn.utils.parameters_to_vector(p for layer in linears for p in (layer.weight, layer.bias))
        )
    return SquashedMLP(_sizes(linears), activation, flat, action_space.low, action_space.high)


def _layer_values(policy: TwinPolicy) -> tuple[tuple[int, ...], list[tuple[np.ndarray, np.ndarray]]]:
    """Layer sizes and (W_l, b_l) of either policy form."""
    if isinstance(policy, LinearTanhPolicy):
        return (policy.weight.shape[1], policy.weight.shape[0]), [(policy.weight, policy.bias)]
    if isinstance(policy, SquashedMLP):
        return policy.sizes, policy.layers()
    raise TypeError(f"expected a LinearTanhPolicy or an SquashedMLP, got {type(policy).__name__}")


def policy_to_actor(policy: TwinPolicy, actor: nn.Module) -> None:
    """Write the weights of ``policy`` into ``actor`` in place (same parameter objects: optimisers stay valid).

    ValueError, leaving the actor untouched, if the policy has another layer structure (sizes or hidden
    activation) than the actor or non-finite weights.

    :param policy: a :class:`LinearTanhPolicy` or an :class:`SquashedMLP` of the actor's architecture.
    :param actor: the destination SB3 TD3/DDPG or SAC actor (SAC's log-std head is left as it is).
    """
    linears, activation = actor_layers(actor)
    sizes, values = _layer_values(policy)
    expected = _sizes(linears)
    if sizes != expected:
        raise ValueError(f"the policy has layer shape {sizes}, the actor expects {expected}")
    if isinstance(policy, SquashedMLP) and activation is not None and policy.activation != activation:
        raise ValueError(
            f"the policy's hidden activation is {policy.activation}, the actor's is {activation}"
        )
    if not np.all(np.isfinite(policy.params)):
        raise ValueError("refusing to write non-finite policy weights into the actor")
    with th.no_grad():
        for layer, (weight, bias) in zip(linears, values, strict=True):
            layer.weight.copy_(th.as_tensor(weight, dtype=layer.weight.dtype))
            layer.bias.copy_(th.as_tensor(bias, dtype=layer.bias.dtype))
