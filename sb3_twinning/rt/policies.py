"""The dual-actor policies of RT (paper §3.1): a model-free and a model-based actor behind one SB3 policy.

:class:`DualActorMixin` adds to any SB3 actor-critic policy with an ``actor`` and ``make_actor`` (TD3's,
SAC's):

- ``mb_actor``: the model-based policy π_mb, a second ``make_actor()`` of the same class and architecture,
  initialised independently (PyTorch's default ``Linear`` initialisation), trained by the adjoint loop
  (eq. 14) through the twin and never touched by the model-free optimiser;
- a ``live`` selector that chooses which actor acts (``predict`` / ``forward``), a registered buffer, so it
  travels with the policy's ``state_dict`` (``save``/``load``/``get_parameters``);
- the twin's view of either actor (:meth:`~DualActorMixin.get_twin_policy`, a numpy
  :class:`~sb3_twinning.common.twin_policies.LinearTanhPolicy` (eq. 6) or
  :class:`~sb3_twinning.common.twin_policies.SquashedMLP`, :mod:`sb3_twinning.common.conversion`) and the
  referee's switch and clone.

The actor that flies is :attr:`~DualActorMixin.live_actor`; ``policy.actor`` stays the model-free actor,
the one SB3's update (``train()``) trains: export ``policy`` itself (its ``forward`` flies the live actor)
or ``policy.live_actor``, not ``policy.actor``, once the model-based actor may be live (``docs/rtddpg.md``).

:class:`RTPolicy` is the mixin on SB3's ``TD3Policy`` (RTDDPG, RTTD3): deterministic actors ``mu`` with a
target actor, the §3.2 critic. :class:`RTSACPolicy` is the mixin on ``SACPolicy`` (RTSAC): two stochastic
actors of the same class; the live one acts as SAC acts (sampled in training, its mean squashed with
``deterministic=True``), and the twin sees and optimises each actor's deterministic action.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.torch_layers import FlattenExtractor
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from stable_baselines3.sac.policies import SACPolicy
from stable_baselines3.td3.policies import TD3Policy
from torch import nn

from sb3_twinning.common.conversion import actor_layers, actor_to_policy, policy_to_actor
from sb3_twinning.common.defaults import DEFAULT_NET_ARCH
from sb3_twinning.common.policy_types import MODEL_BASED, MODEL_FREE, check_policy_type, counterpart
from sb3_twinning.common.twin_policies import TwinPolicy


def check_rt_policy_arguments(observation_space: spaces.Space, kwargs: dict[str, Any]) -> None:
    """ValueError unless the policy's actors act on the raw 1-D observation the twin evaluates too.

    :param observation_space: the policy's observation space.
    :param kwargs: the policy's further arguments (``features_extractor_class`` is checked).
    """
    extractor = kwargs.get("features_extractor_class", FlattenExtractor)
    if extractor is not FlattenExtractor:
        raise ValueError(
            f"RT's actors act on the raw observation e, which the twin evaluates too; a features "
            f"extractor ({getattr(extractor, '__name__', extractor)}) would make the twin judge a "
            "different function from the one that flies. Leave features_extractor_class at its default."
        )
    if not isinstance(observation_space, spaces.Box) or len(observation_space.shape) != 1:
        raise ValueError(f"RT's policies need a 1-D Box observation space, got {observation_space}")


class DualActorMixin:
    """A model-based actor and a live selector on top of an SB3 actor-critic policy (module docstring).

    Comes first in the bases: ``class RTPolicy(DualActorMixin, TD3Policy)``.
    """

    actor: nn.Module
    mb_actor: nn.Module
    live_model_based: th.Tensor
    action_space: spaces.Box

    def _build(self, lr_schedule: Schedule) -> None:
        super()._build(lr_schedule)  # type: ignore[misc]
        self.mb_actor = self.make_actor(features_extractor=None)  # type: ignore[attr-defined]
        self.mb_actor.set_training_mode(False)
        self.register_buffer("live_model_based", th.zeros((), dtype=th.bool))  # type: ignore[attr-defined]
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

    @property
    def live_actor(self) -> nn.Module:
        """The actor that flies (``predict``, ``forward``): the one to export or inspect."""
        return self.actor_of(self.live)

    def set_live(self, which: str) -> None:
        """Make ``which`` the live policy.

        :param which: ``"model_free"`` or ``"model_based"``.
        """
        self.live_model_based.fill_(check_policy_type(which) == MODEL_BASED)

    def actor_of(self, which: str) -> nn.Module:
        """The actor module of a policy type.

        :param which: ``"model_free"`` (``actor``) or ``"model_based"`` (``mb_actor``).
        """
        return self.mb_actor if check_policy_type(which) == MODEL_BASED else self.actor

    # -- weights ---------------------------------------------------------------------------------------
    def get_twin_policy(self, which: str) -> TwinPolicy:
        """The actor ``which`` as the numpy policy the twin optimises and evaluates (its deterministic action).

        A :class:`~sb3_twinning.common.twin_policies.LinearTanhPolicy` (eq. 6) for ``pi=[]``, else a
        :class:`~sb3_twinning.common.twin_policies.SquashedMLP`.

        :param which: policy type.
        """
        return actor_to_policy(self.actor_of(which), self.action_space)

    def set_twin_policy(self, which: str, policy: TwinPolicy) -> None:
        """Overwrite the weights of actor ``which`` (a write into the model-free actor also sets its target).

        :param which: policy type.
        :param policy: finite weights of the actor's architecture (as :meth:`get_twin_policy` returns).
        """
        policy_to_actor(policy, self.actor_of(which))
        if which == MODEL_FREE:
            self._model_free_written()

    def clone(self, source: str) -> str:
        """Copy the whole state of actor ``source`` into the other actor (referee mechanism 3, weight cloning).

        Also the reset of the model-based actor (``source="model_free"``, referee mechanism 0). A clone into
        the model-free actor also overwrites its target actor, if the policy has one, so that the critic
        target (§3.2; the actor of eq. 9) follows the new weights; the actor optimiser's moments are kept.
        Returns the target type.

        :param source: the policy type whose weights are copied.
        """
        target = counterpart(source)
        self.actor_of(target).load_state_dict(self.actor_of(source).state_dict())
        if target == MODEL_FREE:
            self._model_free_written()
        return target

    def _model_free_written(self) -> None:
        """The model-free actor's weights were overwritten: its target actor (TD3's) follows."""
        target = getattr(self, "actor_target", None)
        if target is not None:
            target.load_state_dict(self.actor.state_dict())

    def flat_weights(self, which: str) -> np.ndarray:
        """w_a of actor ``which``: ``parameters_to_vector`` of its parameters, as float64.

        For the eq.-(6) actor this is [vec(W), b] (W row-major), the
        :attr:`~sb3_twinning.common.twin_policies.LinearTanhPolicy.params` order. Used for the referee's
        normalised update dw_a.

        :param which: policy type.
        """
        vector = th.nn.utils.parameters_to_vector(self.actor_of(which).parameters())
        return vector.detach().cpu().numpy().astype(np.float64)

    # -- acting ---------------------------------------------------------------------------------------
    def _act(self, actor: nn.Module, observation: PyTorchObs, deterministic: bool) -> th.Tensor:
        """The action of ``actor``: a deterministic actor ignores ``deterministic`` (TD3/DDPG)."""
        return actor(observation)

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        return self._act(self.live_actor, observation, deterministic)


class RTPolicy(DualActorMixin, TD3Policy):
    """TD3/DDPG policy with a second (model-based) actor and a live selector (RTDDPG, RTTD3).

    Takes the ``TD3Policy`` arguments; ``net_arch`` defaults to ``dict(pi=[], qf=[256, 256])`` (eq. 6 actor,
    §3.2 critic) and any ``pi`` is accepted whose hidden activation the twin implements
    (``activation_fn`` in :data:`~sb3_twinning.common.twin_policies.ACTIVATIONS`; checked at construction).
    The model-free actor is live at the start (paper §5.2).

    :param observation_space: observation space (the tracking error e).
    :param action_space: Box action space [a_min, a_max].
    :param lr_schedule: learning-rate schedule of the DDPG/TD3 optimisers.
    :param net_arch: ``dict(pi=[...], qf=[...])`` or one list for both (as in SB3).
    :param kwargs: further ``TD3Policy`` arguments.
    """

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        net_arch: list[int] | dict[str, list[int]] | None = None,
        **kwargs: Any,
    ) -> None:
        check_rt_policy_arguments(observation_space, kwargs)
        net_arch = dict(DEFAULT_NET_ARCH) if net_arch is None else net_arch
        super().__init__(observation_space, action_space, lr_schedule, net_arch=net_arch, **kwargs)


#: SB3's habitual policy name: ``RTDDPG("MlpPolicy", env)`` builds an :class:`RTPolicy`.
MlpPolicy = RTPolicy


class RTSACPolicy(DualActorMixin, SACPolicy):
    """SAC policy with a second (model-based) SAC actor and a live selector (RTSAC).

    Takes the ``SACPolicy`` arguments (``net_arch`` as in SAC; gSDE is refused: the twin evaluates the
    deterministic action tanh(mu)). The model-based actor has its own log-std head, which the twin does not
    train: while it is live, RTSAC explores with the head's initial spread. The model-free actor is live at
    the start.

    :param observation_space: observation space.
    :param action_space: Box action space [a_min, a_max].
    :param lr_schedule: learning-rate schedule of the SAC optimisers.
    :param kwargs: further ``SACPolicy`` arguments.
    """

    def __init__(
        self, observation_space: spaces.Space, action_space: spaces.Box, lr_schedule: Schedule, **kwargs: Any
    ) -> None:
        check_rt_policy_arguments(observation_space, kwargs)
        if kwargs.get("use_sde", False):
            raise ValueError(
                "RTSAC's twin evaluates the deterministic action tanh(mu); use_sde=True is not supported"
            )
        super().__init__(observation_space, action_space, lr_schedule, **kwargs)

    def _act(self, actor: nn.Module, observation: PyTorchObs, deterministic: bool) -> th.Tensor:
        """SAC's action of ``actor``: sampled, or the squashed mean if ``deterministic``."""
        return actor(observation, deterministic=deterministic)
