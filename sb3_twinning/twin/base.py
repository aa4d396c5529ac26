"""The contract between the reinforcement-twinning machinery and a digital twin (drone-independent).

RT (``sb3_twinning.rtddpg`` and ``sb3_twinning.callbacks``) only talks to a twin through
:class:`DigitalTwin`; the flapping-wing surrogate is one implementation. Conventions:

- A trajectory is what the real environment reports per cycle: ``states[k]`` is the cycle-averaged
  state s_k in the observation order (tracking error + target), ``states[0]`` the initial state, and
  ``actions[k]`` the physical action applied during cycle k+1 (so ``states`` has one more row).
- Costs are non-negative and lower is better: the control cost of a policy is
  J_a = −Σ_k r(e_k) over the episode's cycles (eq. 13 on the cycle grid, up to the constant Δt), the
  same number the real environment's episode return gives with the sign flipped; that is what the
  referee's RVET (eq. 15) compares.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


@dataclass
class Trajectories:
    """A batch of recorded episodes.

    :param states: shape (n, N_c + 1, state_dim), cycle-averaged states incl. the initial one.
    :param actions: shape (n, N_c, action_dim), physical (unscaled) actions.
    """

    states: np.ndarray
    actions: np.ndarray

    def __post_init__(self) -> None:
        self.states = np.asarray(self.states, dtype=np.float64)
        self.actions = np.asarray(self.actions, dtype=np.float64)
        if self.states.ndim == 2:
            self.states = self.states[None]
        if self.actions.ndim == 2:
            self.actions = self.actions[None]
        if self.states.ndim != 3 or self.actions.ndim != 3:
            raise ValueError(
                "states must be (n, N+1, ds) and actions (n, N, da), "
                f"got {self.states.shape} / {self.actions.shape}"
            )
        n, n1, _ = self.states.shape
        if self.actions.shape[:2] != (n, n1 - 1):
            raise ValueError(
                f"actions shape {self.actions.shape} does not match states shape {self.states.shape}: "
                "expected actions (n, N, da) with states (n, N+1, ds)"
            )
        if not (np.all(np.isfinite(self.states)) and np.all(np.isfinite(self.actions))):
            raise ValueError("trajectories contain NaN or inf")

    def __len__(self) -> int:
        return self.states.shape[0]

    def __getitem__(self, index: int | slice | np.ndarray) -> Trajectories:
        return Trajectories(self.states[index], self.actions[index])

    def save(self, path: str | Path) -> None:
        """Write to a ``.npz`` file with arrays ``states`` and ``actions``.

        :param path: destination file.
        """
        np.savez(path, states=self.states, actions=self.actions)

    @classmethod
    def load(cls, path: str | Path) -> Trajectories:
        """Read a file written by :meth:`save`.

        :param path: source file.
        """
        with np.load(path) as data:
            return cls(data["states"], data["actions"])


@dataclass
class LinearTanhPolicy:
    """The policy of eq. (6): a = (tanh(W e + b) + 1) / 2 · (a_max − a_min) + a_min.

    Identical to SB3's ``Actor`` with ``net_arch=[]`` followed by ``unscale_action``.

    :param weight: W, shape (action_dim, obs_dim).
    :param bias: b, shape (action_dim,).
    :param low: a_min, shape (action_dim,).
    :param high: a_max, shape (action_dim,).
    """

    weight: np.ndarray
    bias: np.ndarray
    low: np.ndarray
    high: np.ndarray

    def __post_init__(self) -> None:
        self.weight = np.array(self.weight, dtype=np.float64)
        self.bias = np.array(self.bias, dtype=np.float64).reshape(-1)
        self.low = np.array(self.low, dtype=np.float64).reshape(-1)
        self.high = np.array(self.high, dtype=np.float64).reshape(-1)
        da = self.bias.shape[0]
        if (
            self.weight.ndim != 2
            or self.weight.shape[0] != da
            or self.low.shape != (da,)
            or self.high.shape != (da,)
        ):
            raise ValueError(
                f"inconsistent policy shapes: W {self.weight.shape}, b {self.bias.shape}, "
                f"low {self.low.shape}, high {self.high.shape}"
            )

    @property
    def params(self) -> np.ndarray:
        """w_a = [vec(W), b] as one flat vector."""
        return np.concatenate([self.weight.ravel(), self.bias])

    def with_params(self, params: np.ndarray) -> LinearTanhPolicy:
        """A copy with w_a replaced.

        :param params: flat vector as returned by :attr:`params`.
        """
        n_w = self.weight.size
        return LinearTanhPolicy(params[:n_w].reshape(self.weight.shape), params[n_w:], self.low, self.high)

    def __call__(self, e: np.ndarray) -> np.ndarray:
        """π(e), vectorised over leading axes of ``e`` (shape (..., obs_dim)).

        :param e: tracking error(s).
        """
        pre = np.asarray(e) @ self.weight.T + self.bias
        return 0.5 * (np.tanh(pre) + 1.0) * (self.high - self.low) + self.low


@dataclass
class FitReport:
    """Outcome of :meth:`DigitalTwin.fit`.

    :param costs: J_p before each accepted ADAM iteration and after the last one.
    :param n_rejected: iterations whose step was rejected because the rollout diverged.
    :param diverged: True if the final weights still give a non-finite cost (weights are then left as
        they were before the call).
    """

    costs: np.ndarray = field(default_factory=lambda: np.zeros(0))
    n_rejected: int = 0
    diverged: bool = False


@dataclass
class PolicyReport:
    """Outcome of :meth:`DigitalTwin.optimize_policy`.

    :param costs: J_a during the iterations.
    :param n_rejected: rejected (non-finite) steps.
    :param diverged: True if no finite cost could be computed at all.
    """

    costs: np.ndarray = field(default_factory=lambda: np.zeros(0))
    n_rejected: int = 0
    diverged: bool = False


class DigitalTwin(ABC):
    """A differentiable virtual environment that RT can assimilate and optimise a policy in."""

    #: Dimension of the state / observation (6 for the drone).
    state_dim: int
    #: Dimension of the action (3 for the drone).
    action_dim: int
    #: Cycles per episode N_c.
    n_steps: int

    @abstractmethod
    def assimilation_cost(self, data: Trajectories) -> float:
        """J_p (eq. 10) of the current closure weights on recorded trajectories (inf if it diverges).

        :param data: real trajectories replayed open-loop.
        """

    @abstractmethod
    def fit(self, data: Trajectories, n_iter: int) -> FitReport:
        """Run ``n_iter`` ADAM iterations on w_p with adjoint gradients of J_p (eqs. 10–12).

        :param data: real trajectories (the assimilation buffer).
        :param n_iter: n_G.
        """

    @abstractmethod
    def policy_cost(self, policy: LinearTanhPolicy) -> float:
        """J_a of ``policy`` run closed-loop for one episode in the twin (inf if it diverges).

        :param policy: the policy to evaluate.
        """

    @abstractmethod
    def optimize_policy(self, policy: LinearTanhPolicy, n_iter: int) -> tuple[LinearTanhPolicy, PolicyReport]:
        """Run ``n_iter`` ADAM iterations on w_a with adjoint gradients of J_a (eqs. 13–14).

        :param policy: the starting policy (not modified).
        :param n_iter: n_mb.
        :return: the improved policy and a report.
        """

    @abstractmethod
    def rollout(self, policy: LinearTanhPolicy) -> Trajectories:
        """One closed-loop twin episode of ``policy`` in the real environment's reporting convention.

        :param policy: the policy to run.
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
