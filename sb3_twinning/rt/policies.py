"""RTPolicy: SB3's ``TD3Policy`` holding the model-free and the model-based actor of RT (paper §3.1).

- ``actor`` / ``actor_target``: the model-free policy π_mf trained by DDPG/TD3 (eq. 9) with its target.
- ``mb_actor``: the model-based policy π_mb, same class and architecture, trained by the adjoint loop
  (eq. 14) through the twin.
- ``critic`` / ``critic_target``: q(e, a; w_q), by default two hidden layers of 256 ReLU units (§3.2).
- A ``live`` selector chooses which actor acts (``predict`` / ``forward``); it is a registered buffer, so it
  travels with the policy's ``state_dict`` (``save``/``load``/``get_parameters``).

The actors are SB3's squashed MLP actors of any ``net_arch["pi"]``: with ``pi=[]`` (the default) exactly the
policy of eq. (6), which the twin evaluates as a :class:`~sb3_twinning.common.twin_policies.LinearTanhPolicy`; with
hidden layers an :class:`~sb3_twinning.common.twin_policies.SquashedMLP` (:mod:`sb3_twinning.common.conversion`).
The referee's decisions (step 7: switch, clone, reset of the model-based actor) are applied with
:meth:`RTPolicy.set_live` and :meth:`RTPolicy.clone`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.torch_layers import FlattenExtractor
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from stable_baselines3.td3.policies import Actor, TD3Policy

from sb3_twinning.common.conversion import TwinPolicy, actor_layers, actor_to_policy, policy_to_actor
from sb3_twinning.common.defaults import DEFAULT_NET_ARCH
from sb3_twinning.common.policy_types import MODEL_BASED, MODEL_FREE, check_policy_type, counterpart


class RTPolicy(TD3Policy):
    """TD3/DDPG policy with a second (model-based) actor and a live selector.

    Takes the ``TD3Policy`` arguments; ``net_arch`` defaults to ``dict(pi=[], qf=[256, 256])`` (eq. 6 actor,
    §3.2 critic) and any ``pi`` is accepted whose hidden activation the twin implements
    (``activation_fn`` in :data:`~sb3_twinning.common.twin_policies.ACTIVATIONS`; checked at construction).
    The model-based actor is a second ``make_actor()``: the same class and architecture, initialised
    independently (PyTorch's default ``Linear`` initialisation) and never touched by the model-free
    optimiser. The model-free actor is live at the start (paper §5.2).

    :param observation_space: observation space (the tracking error e).
    :param action_space: Box action space [a_min, a_max].
    :param lr_schedule: learning-rate schedule of the DDPG/TD3 optimisers.
    :param net_arch: ``dict(pi=[...], qf=[...])`` or one list for both (as in SB3).
    :param kwargs: further ``TD3Policy`` arguments.
    """

    mb_actor: Actor
    live_model_based: th.Tensor

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        net_arch: list[int] | dict[str, list[int]] | None = None,
        **kwargs: Any,
    ) -> None:
        net_arch = dict(DEFAULT_NET_ARCH) if net_arch is None else net_arch
        extractor = kwargs.get("features_extractor_class", FlattenExtractor)
        if extractor is not FlattenExtractor:
            raise ValueError(
                f"RTPolicy's actors act on the raw observation e, which the twin evaluates too; a features "
                f"extractor ({getattr(extractor, '__name__', extractor)}) would make the twin judge a "
                "different function from the one that flies. Leave features_extractor_class at its default."
            )
        if not isinstance(observation_space, spaces.Box) or len(observation_space.shape) != 1:
            raise ValueError(f"RTPolicy needs a 1-D Box observation space, got {observation_space}")
        super().__init__(observation_space, action_space, lr_schedule, net_arch=net_arch, **kwargs)

    def _build(self, lr_schedule: Schedule) -> None:
        super()._build(lr_schedule)
        self.mb_actor = self.make_actor(features_extractor=None)
        self.mb_actor.set_training_mode(False)
        self.register_buffer("live_model_based", th.zeros((), dtype=th.bool))
        actor_layers(self.mb_actor)  # ValueError now, not in the first twin call, for an unsupported actor

    # -- live selector --------------------------------------------------------------------------------
    @property
    def live(self) -> str:
        """The policy type acting in the real environment: ``"model_free"`` or ``"model_based"``."""
        return MODEL_BASED if bool(self.live_model_based) else MODEL_FREE

    @property
    def idle(self) -> str:
        """The policy type that is not live."""
        return counterpart(self.live)

    def set_live(self, which: str) -> None:
        """Make ``which`` the live policy.

        :param which: ``"model_free"`` or ``"model_based"``.
        """
        self.live_model_based.fill_(check_policy_type(which) == MODEL_BASED)

    def actor_of(self, which: str) -> Actor:
        """The actor module of a policy type.

        :param which: ``"model_free"`` (``actor``) or ``"model_based"`` (``mb_actor``).
        """
        return self.mb_actor if check_policy_type(which) == MODEL_BASED else self.actor

    # -- weights ---------------------------------------------------------------------------------------
    def get_twin_policy(self, which: str) -> TwinPolicy:
        """The actor ``which`` as the numpy policy the twin optimises and evaluates.

        A :class:`~sb3_twinning.common.twin_policies.LinearTanhPolicy` (eq. 6) for ``pi=[]``, else an
        :class:`~sb3_twinning.common.twin_policies.SquashedMLP`.

        :param which: policy type.
        """
        assert isinstance(self.action_space, spaces.Box)
        return actor_to_policy(self.actor_of(which), self.action_space)

    def set_twin_policy(self, which: str, policy: TwinPolicy) -> None:
        """Overwrite the weights of actor ``which`` (a write into the model-free actor also sets its target).

        :param which: policy type.
        :param policy: finite weights of the actor's architecture (as :meth:`get_twin_policy` returns).
        """
        policy_to_actor(policy, self.actor_of(which))
        if which == MODEL_FREE:
            self.actor_target.load_state_dict(self.actor.state_dict())

    def clone(self, source: str) -> str:
        """Copy the weights of ``source`` into the other actor (referee mechanism 3, weight cloning).

        Also the reset of the model-based actor (``source="model_free"``, referee mechanism 0). A clone into
        the model-free actor also overwrites ``actor_target`` so that the target actor of the critic
        target (§3.2; the actor of eq. 9) follows the new weights; the actor optimiser's moments are kept.
        Returns the target type.

        :param source: the policy type whose weights are copied.
        """
        target = counterpart(source)
        self.actor_of(target).load_state_dict(self.actor_of(source).state_dict())
        if target == MODEL_FREE:
            self.actor_target.load_state_dict(self.actor.state_dict())
        return target

    def flat_weights(self, which: str) -> np.ndarray:
        """w_a of actor ``which``: ``parameters_to_vector`` of its parameters, as float64.

        For the eq.-(6) actor this is [vec(W), b] (W row-major), the
        :attr:`~sb3_twinning.common.twin_policies.LinearTanhPolicy.params` order. Used for the referee's normalised
        update dw_a.

        :param which: policy type.
        """
        vector = th.nn.utils.parameters_to_vector(self.actor_of(which).parameters())
        return vector.detach().cpu().numpy().astype(np.float64)

    # -- acting ---------------------------------------------------------------------------------------
    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        return self.actor_of(self.live)(observation)


#: SB3's habitual policy name: ``RTDDPG("MlpPolicy", env)`` builds an :class:`RTPolicy`.
MlpPolicy = RTPolicy
