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
from typing import Protocol

import numpy as np

from sb3_twinning.common.trajectories import Trajectories
from sb3_twinning.common.twin_policies import TwinPolicy


class TerminalValue(Protocol):
    """A differentiable value of the state where a twin episode stops at its horizon (e.g. the model-free
    critic's Q(e, π(e))): what the episode would earn beyond the horizon."""

    def __call__(
        self, e: np.ndarray, params: np.ndarray, weights: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """V_b = V(e_b; w_a) and the gradients of Σ_b weights_b V_b.

        :param e: the policy's inputs at the end states, (B, d).
        :param params: the policy's parameters w_a (its ``params``).
        :param weights: a weight per end state, (B,).
        :return: V (B,), ∂(Σ w V)/∂e (B, d), ∂(Σ w V)/∂w_a (P,).
        """


@dataclass(frozen=True)
class PolicyObjective:
    """What a model-based update optimises beyond the paper's J_a (eq. 13):
    J = −(1/B) Σ_b [Σ_{k<L_b} γ^k r_k + γ^{L_b} V(e_{L_b})], over B episodes of L_b ≤ H steps, V counted only
    for an episode that reached the horizon (not after a termination). The default is the paper's J_a.

    :param starts: reported states (B, d) the episodes start from; None: the twin's own start states.
    :param horizon: H; None: the twin's.
    :param discount: γ (1: the paper's sum).
    :param terminal: V, or None (the paper's: nothing beyond the horizon).
    """

    starts: np.ndarray | None = None
    horizon: int | None = None
    discount: float = 1.0
    terminal: TerminalValue | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.discount) and 0.0 <= self.discount <= 1.0):  # 0: an algorithm's gamma = 0
            raise ValueError(f"discount must be in [0, 1], got {self.discount!r}")
        if self.horizon is not None and (int(self.horizon) != self.horizon or self.horizon < 1):
            raise ValueError(f"horizon must be an integer >= 1 or None, got {self.horizon!r}")
        if self.starts is not None:
            starts = np.asarray(self.starts)
            if starts.ndim != 2 or len(starts) == 0 or not np.all(np.isfinite(starts)):
                raise ValueError(f"starts must be a non-empty finite (B, d) array, got shape {starts.shape}")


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

    def observe_step(self, state: np.ndarray, terminated: bool) -> None:  # noqa: B027 (an optional hook)
        """Count a state a real episode reached after a step, and whether the env ended the episode there: what
        a twin that learns the env's termination needs (RT calls it for every stored transition). The
        default ignores it.

        :param state: the reported state after the step.
        :param terminated: the env ended the episode there (not a time limit's truncation).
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

    #: The twin also optimises and evaluates a :class:`PolicyObjective` (:meth:`optimize_objective`,
    #: :meth:`objective_cost`, :meth:`observation_states`): what RT's model-based options (``model_based=``)
    #: need.
    supports_objectives: bool = False

    def observation_states(self, observations: np.ndarray) -> np.ndarray:
        """The twin's reported states at which the policy saw ``observations`` (start states of a
        :class:`PolicyObjective` drawn from the replay buffer; only if :attr:`supports_objectives`).

        :param observations: (B, observation dimension).
        """
        raise NotImplementedError(f"{type(self).__name__} does not map observations to states")

    def optimize_objective(
        self, policy: TwinPolicy, n_iter: int, objective: PolicyObjective
    ) -> tuple[TwinPolicy, OptimizationReport]:
        """:meth:`optimize_policy` on ``objective`` instead of J_a (only if :attr:`supports_objectives`).

        :param policy: the starting policy (not modified).
        :param n_iter: ADAM iterations.
        :param objective: what to minimise.
        """
        raise NotImplementedError(f"{type(self).__name__} does not optimise a PolicyObjective")

    def objective_cost(self, policy: TwinPolicy, objective: PolicyObjective) -> float:
        """The value of ``objective`` for ``policy`` (inf if an episode diverges; only if
        :attr:`supports_objectives`).

        :param policy: the policy.
        :param objective: what to evaluate.
        """
        raise NotImplementedError(f"{type(self).__name__} does not evaluate a PolicyObjective")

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


def safe_objective_cost(twin: DigitalTwin, policy: TwinPolicy, objective: PolicyObjective | None) -> float:
    """:meth:`DigitalTwin.objective_cost` (the paper's J_a, :func:`safe_policy_cost`, when ``objective`` is
    None); inf on any arithmetic failure.

    :param twin: the digital twin.
    :param policy: a policy the twin accepts.
    :param objective: what to evaluate, or None.
    """
    if objective is None:
        return safe_policy_cost(twin, policy)
    return _finite_or_inf(lambda: twin.objective_cost(policy, objective))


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
