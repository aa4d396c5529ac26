"""The contract between the reinforcement-twinning machinery and a digital twin (drone-independent).

RT (``sb3_twinning.rtddpg`` and ``sb3_twinning.callbacks``) talks to a twin only through
:class:`DigitalTwin`; the flapping-wing surrogate (``sb3_twinning.envs.fwmav``) and the toy twin
(``sb3_twinning.common.envs.toy``) are implementations. Conventions:

- Data are :class:`~sb3_twinning.common.trajectories.Trajectories` as the real environment reports them.
- Costs are non-negative and lower is better: the control cost of a policy is
  J_a = −Σ_k r(e_k) over the episode's steps (eq. 13 on the step grid, up to the constant Δt), the
  same number the real environment's episode return gives with the sign flipped; that is what the
  referee's RVET (eq. 15) compares.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from sb3_twinning.common.trajectories import Trajectories
from sb3_twinning.common.twin_policies import TwinPolicy


@dataclass
class OptimizationReport:
    """Outcome of :meth:`DigitalTwin.fit` (on w_p) or :meth:`DigitalTwin.optimize_policy` (on w_a).

    :param costs: the cost before the first accepted ADAM iteration and after each accepted one.
    :param n_rejected: iterations whose step was rejected because the rollout diverged.
    :param diverged: True if no usable (finite) cost could be reached: the parameters are then left as
        they were before the call.
    """

    costs: np.ndarray = field(default_factory=lambda: np.zeros(0))
    n_rejected: int = 0
    diverged: bool = False


class DigitalTwin(ABC):
    """A differentiable virtual environment that RT can assimilate and optimise a policy in.

    The recorded trajectories it receives may hold episodes that ended early: then ``data.lengths`` says how
    many steps each has and the rest is padding (the last state and action repeated, rewards 0), which is
    not data. :meth:`Trajectories.by_length` gives the episodes in batches of one length without it.
    """

    #: Dimension of the recorded state (6 for the drone).
    state_dim: int
    #: Dimension of the action (3 for the drone).
    action_dim: int
    #: H, steps of a policy episode in the twin (the drone: N_c flapping cycles, the real episode's length).
    horizon: int

    @abstractmethod
    def assimilation_cost(self, data: Trajectories) -> float:
        """J_p (eq. 10) of the current closure weights on recorded trajectories (inf if it diverges).

        :param data: real trajectories replayed open-loop.
        """

    @abstractmethod
    def fit(self, data: Trajectories, n_iter: int) -> OptimizationReport:
        """Run ``n_iter`` ADAM iterations on w_p with adjoint gradients of J_p (eqs. 10–12).

        :param data: real trajectories (the assimilation buffer).
        :param n_iter: n_G.
        """

    @abstractmethod
    def policy_cost(self, policy: TwinPolicy) -> float:
        """J_a of ``policy`` run closed-loop for one episode in the twin (inf if it diverges).

        :param policy: the policy to evaluate.
        """

    def predict_episode_cost(self, policy: TwinPolicy, episode: Trajectories) -> float:
        """J_a the twin predicts for a real episode that ``policy`` flew: the paired cost of RVET (eq. 15).

        The referee compares the change of the real costs J̌ with the change of these predictions, so both
        must describe the same episodes. The default is :meth:`policy_cost`, which is that prediction for a
        twin whose policy episodes start where the real ones do and last as long (the paper's fixed start:
        the drone, the toy). A twin of an env with random start states, or with a horizon shorter than the
        real episode, overrides it to fly ``policy`` from ``episode``'s start state(s) for its length.

        :param policy: the policy that flew the episode (its weights during the episode).
        :param episode: the recorded real episode(s).
        """
        return self.policy_cost(policy)

    @abstractmethod
    def optimize_policy(self, policy: TwinPolicy, n_iter: int) -> tuple[TwinPolicy, OptimizationReport]:
        """Run ``n_iter`` ADAM iterations on w_a with adjoint gradients of J_a (eqs. 13–14).

        :param policy: the starting policy (not modified).
        :param n_iter: n_mb.
        :return: the improved policy and a report.
        """

    @abstractmethod
    def get_weights(self) -> np.ndarray:
        """w_p as a flat copy."""

    @abstractmethod
    def set_weights(self, weights: np.ndarray) -> None:
        """Replace w_p.

        :param weights: flat vector of the right length.
        """

    @abstractmethod
    def get_state(self) -> dict:
        """Everything needed to restore the twin exactly (weights, optimiser moments, ...), picklable."""

    @abstractmethod
    def set_state(self, state: dict) -> None:
        """Restore what :meth:`get_state` returned.

        :param state: a dict from :meth:`get_state`.
        """


def safe_policy_cost(twin: DigitalTwin, policy: TwinPolicy) -> float:
    """J_a of ``policy`` in ``twin`` (eq. 13); inf on any arithmetic failure (treated as model failure).

    :param twin: the digital twin.
    :param policy: a policy the twin accepts.
    """
    return _finite_or_inf(lambda: twin.policy_cost(policy))


def safe_predicted_cost(twin: DigitalTwin, policy: TwinPolicy, episode: Trajectories) -> float:
    """:meth:`DigitalTwin.predict_episode_cost`; inf on any arithmetic failure.

    :param twin: the digital twin.
    :param policy: the policy that flew ``episode``.
    :param episode: the recorded real episode.
    """
    return _finite_or_inf(lambda: twin.predict_episode_cost(policy, episode))


def _finite_or_inf(cost: Callable[[], float]) -> float:
    try:
        value = float(cost())
    except ArithmeticError:
        return math.inf
    return value if math.isfinite(value) else math.inf
