"""A polynomial digital twin with adjoint gradients (paper §3.3, eqs. 10–14, 23–25), for any system.

State equation: ds/dt = f(s, a; w_p) of a :class:`~sb3_twinning.twins.system.PolynomialSystem` (known terms
plus a polynomial closure, eqs. 23, 25). Actions are piecewise constant per step; each step is integrated
with M RK4 sub-steps and the reported state of a step is the Simpson average of Y(s) over it (see
:mod:`~sb3_twinning.twins.integrator`). Costs (lower is better):

- J_p = (1/n) Σ_i Σ_{k=1..N} Δt ‖ȳ_ik − š_ik‖²_q + α_p T0 ‖w_p‖²  (eq. 10 on the step grid;
  q = ``state_weights``, default all ones),
- J_a = −Σ_{k=1..N} r(ȳ_k − s̃) for the policy of eq. (6) run closed-loop from s_0 (eq. 13), with the
  tracking reward r of eqs. (2)–(3).

Gradients come from the adjoint of eqs. (11)–(12) and (14), exact for these discrete costs. The drone's
M1–M5 surrogate is one configuration (``sb3_twinning.envs.fwmav.twin.FWMAVTwin``).

Policies: the eq.-(6) :class:`LinearTanhPolicy` with the tracking reward from the initial state runs the
drone's compiled fast path; anything else (any squashed MLP actor, :class:`SquashedMLP`, a generated reward,
several recorded start states) runs the general compiled path, in which the twin's adjoint is composed
with the MLP's reverse pass (``integrator.backward_closed_mlp``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from types import ModuleType

import numpy as np

from sb3_twinning.common.adam import Adam, descend
from sb3_twinning.common.reward import TrackingReward
from sb3_twinning.common.trajectories import Trajectories
from sb3_twinning.common.twin import DigitalTwin, OptimizationReport, PolicyObjective
from sb3_twinning.common.twin_policies import LinearTanhPolicy, SquashedMLP, TwinPolicy
from sb3_twinning.twins.codegen import compiled, generic_kernels
from sb3_twinning.twins.library import ClosureModel
from sb3_twinning.twins.monomial_tables import MonomialTree, pack_constants
from sb3_twinning.twins.reward import PolynomialReward, SymbolicReward, SymbolicTermination, tracking_reward
from sb3_twinning.twins.system import PolynomialSystem
from sb3_twinning.twins.termination import LEARNED, LearnedTermination, TerminationBox

#: How a step's reported state is formed from the sub-step nodes.
REPORTED = ("average", "end")
#: Where the policy episodes of J_a start.
STARTS = ("initial", "recorded")


class TwinDivergenceError(RuntimeError):
    """A twin rollout left the admissible state box or stopped being finite."""


def simpson_weights(substeps: int) -> np.ndarray:
    """Composite Simpson weights c_m (Σ c_m = 1) of the cycle average over M + 1 sub-step nodes.

    :param substeps: M, even and ≥ 2.
    """
    if int(substeps) != substeps or substeps < 2 or substeps % 2:
        raise ValueError(f"substeps must be an even integer >= 2 (Simpson cycle average), got {substeps!r}")
    weights = np.ones(substeps + 1)
    weights[1:-1:2] = 4.0
    weights[2:-1:2] = 2.0
    return weights / (3.0 * substeps)


def end_weights(substeps: int) -> np.ndarray:
    """Weights c_m that report the state at the end of the step (c_M = 1, the others 0).

    :param substeps: M ≥ 1.
    """
    if int(substeps) != substeps or substeps < 1:
        raise ValueError(f"substeps must be an integer >= 1, got {substeps!r}")
    weights = np.zeros(int(substeps) + 1)
    weights[-1] = 1.0
    return weights


class PolynomialTwin(DigitalTwin):
    """A polynomial twin implementing :class:`~sb3_twinning.common.twin.DigitalTwin`.

    :param system: the known structure (known terms, closure variables, observation map).
    :param model: the closure model (its monomials, ``n_outputs == len(system.closure_rows)``).
    :param constants: c, the constants vector of the kernels (length ``system.n_constants``).
    :param dt: Δt, the duration of one env step.
    :param horizon: H, steps of a policy episode (the drone: N_c, the real episode's length).
    :param target: s̃, the tracking target in the reported order (the policy sees e = ȳ − s̃).
    :param reward: the reward of J_a: a :class:`~sb3_twinning.common.reward.TrackingReward` (eqs. 2–3 on
        e_{k+1}; enables the eq.-(6) fast path), a :class:`~sb3_twinning.twins.reward.SymbolicReward` (exact,
        e.g. a user's), or a :class:`~sb3_twinning.twins.reward.PolynomialReward` (fitted to the observed
        rewards by :meth:`fit`; needs trajectories with rewards).
    :param weights: initial w_p (length ``model.n_weights``); default N(0, init_scale²) entries.
    :param init_scale: standard deviation of the default "near-zero" initial weights.
    :param seed: seed of the default initial weights.
    :param substeps: M, RK4 sub-steps per step (even; the step average is Simpson's rule).
    :param alpha_p: α_p ≥ 0, the weight regularisation of eq. (10).
    :param lr: ADAM learning rate of :meth:`fit` (on the weights).
    :param policy_lr: ADAM learning rate of :meth:`optimize_policy`.
    :param initial_state: s_0 of policy episodes in the reported order (default all zeros).
    :param max_abs_state: a state entry beyond this magnitude marks a rollout as diverged.
    :param state_weights: q_j > 0 weighting each reported state component in J_p,
        ‖ȳ − š‖²_q = Σ_j q_j (ȳ_j − š_j)²; default all ones (the paper's plain 2-norm of eq. 10).
    :param reported: ``"average"`` (the step average of Y, the drone's cycle average, eq. 1) or ``"end"``
        (Y at the end of the step, what most gymnasium envs report).
    :param start_states: ``"initial"`` (every policy episode starts at ``initial_state``) or
        ``"recorded"`` (J_a is the mean over the start states of the trajectories last given to :meth:`fit`:
        the horizon-H cost from where the real episodes start).
    :param fit_window: if set, J_p replays the recorded episodes in windows of this many steps, each from
        its recorded start (:meth:`Trajectories.windows`; multiple shooting, for long or chaotic episodes);
        None replays whole episodes (the paper's eq. 10).
    :param termination: a condition on the reported state that ends the twin's episodes (the env's
        ``terminated``; generic systems only), or ``"learned"``: the box of the states real episodes survived,
        learned from the transitions given to :meth:`observe_step`
        (:mod:`~sb3_twinning.twins.termination`); None: they last the horizon (or the real episode's length).
    :param clip_bounds: per reported state entry, the magnitude at which the real env clips it (inf: never;
        Pendulum-v1 clips θ̇ at 8). A clipped trajectory is not the ODE's, so J_p leaves out every window
        (or episode) in which a clipped entry reaches its bound; if all of them do, it keeps them all.
        None: no entry is clipped.
    """

    def __init__(
        self,
        system: PolynomialSystem,
        model: ClosureModel,
        constants: np.ndarray,
        *,
        dt: float,
        horizon: int,
        target: np.ndarray,
        reward: TrackingReward | SymbolicReward | PolynomialReward,
        max_abs_state: float,
        weights: np.ndarray | None = None,
        init_scale: float = 1e-3,
        seed: int | None = None,
        substeps: int = 2,
        alpha_p: float = 1e-6,
        lr: float = 0.02,
        policy_lr: float = 0.02,
        initial_state: np.ndarray | None = None,
        state_weights: np.ndarray | None = None,
        reported: str = "average",
        start_states: str = "initial",
        fit_window: int | None = None,
        clip_bounds: np.ndarray | None = None,
        termination: SymbolicTermination | str | None = None,
    ) -> None:
        self.system, self.model = system, model
        d = system.state_dim
        clip = np.full(d, np.inf) if clip_bounds is None else np.asarray(clip_bounds, dtype=np.float64)
        if clip.shape != (d,) or np.any(np.isnan(clip)) or np.any(clip <= 0):
            raise ValueError(f"clip_bounds must be {d} numbers > 0 (inf: not clipped), got {clip_bounds!r}")
        self.clip_bounds = clip
        self.state_dim, self.action_dim = d, system.action_dim
        if not (math.isfinite(alpha_p) and alpha_p >= 0):
            raise ValueError(f"alpha_p must be finite and >= 0, got {alpha_p!r}")
        self.alpha_p = float(alpha_p)
        if reported not in REPORTED:
            raise ValueError(f"reported must be one of {REPORTED}, got {reported!r}")
        if start_states not in STARTS:
            raise ValueError(f"start_states must be one of {STARTS}, got {start_states!r}")
        self.reported, self.start_states = reported, start_states
        if fit_window is not None and (int(fit_window) != fit_window or fit_window < 1):
            raise ValueError(f"fit_window must be None or an integer >= 1, got {fit_window!r}")
        self.fit_window = None if fit_window is None else int(fit_window)
        self.substeps = int(substeps)
        self._quadrature = simpson_weights(substeps) if reported == "average" else end_weights(substeps)
        if int(horizon) != horizon or horizon < 1:
            raise ValueError(f"horizon must be an integer >= 1, got {horizon!r}")
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be finite and > 0, got {dt!r}")
        self.horizon, self.dt = int(horizon), float(dt)
        self._substep = self.dt / self.substeps
        self.system_constants = np.asarray(constants, dtype=np.float64)
        if self.system_constants.shape != (system.n_constants,) or not np.all(
            np.isfinite(self.system_constants)
        ):
            raise ValueError(f"constants must be {system.n_constants} finite numbers, got {constants!r}")
        bound = float(max_abs_state)
        if not (math.isfinite(bound) and bound > 0):
            raise ValueError(f"max_abs_state must be finite and > 0, got {max_abs_state!r}")
        self.max_abs_state = bound
        s0 = np.zeros(d) if initial_state is None else np.asarray(initial_state, dtype=np.float64)
        if s0.shape != (d,) or not np.all(np.isfinite(s0)):
            raise ValueError(
                f"initial_state must be {d} finite numbers (reported order), got {initial_state!r}"
            )
        self.initial_state = s0
        q = np.ones(d) if state_weights is None else np.asarray(state_weights, dtype=np.float64)
        if q.shape != (d,) or not np.all(np.isfinite(q)) or np.any(q <= 0):
            raise ValueError(f"state_weights must be {d} finite positive numbers, got {state_weights!r}")
        self.state_weights = q
        self._initial_internal = np.ascontiguousarray(system.internal_state(s0[None].copy())[0])
        self._target = np.asarray(target, dtype=np.float64)
        if self._target.shape != (d,):
            raise ValueError(f"target must have {d} entries, got {target!r}")
        self._tracking: TrackingReward | None = reward if isinstance(reward, TrackingReward) else None
        self._reward_model: PolynomialReward | None = reward if isinstance(reward, PolynomialReward) else None
        if isinstance(reward, TrackingReward):
            self._reward = tracking_reward(reward.eta, reward.inv_sigma2, self._target)
        elif isinstance(reward, PolynomialReward):
            self._reward = reward.initial()
        elif isinstance(reward, SymbolicReward):
            self._reward = reward
        else:
            raise ValueError(
                f"reward must be a TrackingReward, SymbolicReward or PolynomialReward, got {reward!r}"
            )
        self._recorded_starts: np.ndarray | None = None
        if termination is not None and not system.generic:
            raise ValueError(
                f"a termination condition needs a generic system (a box twin), got {system.name!r}"
            )
        if isinstance(termination, str) and termination != LEARNED:
            raise ValueError(
                f"termination must be a SymbolicTermination, {LEARNED!r} or None, got {termination!r}"
            )
        self.termination = termination
        #: The learned condition's statistics (``termination="learned"``), else None.
        self.termination_box = TerminationBox(system.state_dim) if termination == LEARNED else None
        self._kernels, self._constants = self._compile()
        if weights is None:
            if not (math.isfinite(init_scale) and init_scale >= 0):
                raise ValueError(f"init_scale must be finite and >= 0, got {init_scale!r}")
            weights = np.random.default_rng(seed).normal(0.0, init_scale, self.model.n_weights)
        self._weights = self._check_weights(weights)
        self._adam = Adam(self.model.n_weights, lr)
        if not (math.isfinite(policy_lr) and policy_lr > 0):
            raise ValueError(f"policy_lr must be finite and > 0, got {policy_lr!r}")
        self.policy_lr = float(policy_lr)

    def _compile(self) -> tuple[ModuleType, np.ndarray]:
        """The kernel module and the constants vector it reads.

        A generic system (the box twin) gets the generic kernels, compiled once for every dimension and
        degree, with the closure's (and a fitted reward's) monomial trees packed after the system's
        constants (:func:`~sb3_twinning.twins.monomial_tables.pack_constants`); any other system the kernels
        generated from its sympy derivation (the drone's M1–M5), with the system's constants as they are.
        """
        if not self.system.generic:
            return compiled(self.system, self.model, self._reward), self.system_constants
        d, m = self.state_dim, self.action_dim
        fitted = self._reward_model
        termination: SymbolicTermination | LearnedTermination | None
        base = self.system_constants
        if self.termination_box is not None:
            # the learned bounds (l, u) after the system's constants, before the tables
            termination = LearnedTermination()
            base = np.concatenate([base, *self.termination_box.bounds()])
        else:
            termination = self.termination  # type: ignore[assignment]
        module = generic_kernels(self.system, None if fitted is not None else self._reward, termination)
        constants = pack_constants(
            base,
            d,
            m,
            slice(0, d + m),
            slice(d + m, 2 * d + m),
            MonomialTree.of(self.model.monomials),
            self.model.n_features,
            None if fitted is None else MonomialTree.of(fitted.exponents),
            0 if fitted is None else len(fitted.exponents),
        )
        return module, constants

    def __getstate__(self) -> dict:
        """Pickle everything but the compiled kernel module (re-imported from the disk cache on load)."""
        state = dict(self.__dict__)
        del state["_kernels"]
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._kernels, self._constants = self._compile()

    @property
    def lr(self) -> float:
        """The ADAM learning rate of :meth:`fit` (settable, e.g. for a decaying schedule)."""
        return self._adam.lr

    @lr.setter
    def lr(self, value: float) -> None:
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"learning rate must be finite and > 0, got {value!r}")
        self._adam.lr = float(value)

    # weights and state --------------------------------------------------------------------------
    def _check_weights(self, weights: np.ndarray) -> np.ndarray:
        w = np.array(weights, dtype=np.float64).reshape(-1)
        if w.shape != (self.model.n_weights,):
            raise ValueError(
                f"closure weights for {self.model.name} must be {self.model.n_weights} finite numbers, "
                f"got shape {np.shape(weights)}"
            )
        if not np.all(np.isfinite(w)):
            bad = np.flatnonzero(~np.isfinite(w))
            raise ValueError(
                f"closure weights for {self.model.name} must be finite; entries {bad[:10].tolist()} are "
                f"{w[bad[:10]].tolist()}"
            )
        return w

    def get_weights(self) -> np.ndarray:
        """w_p as a flat copy (row-major W, see :mod:`~sb3_twinning.twins.library`)."""
        return self._weights.copy()

    def set_weights(self, weights: np.ndarray) -> None:
        """Replace w_p.

        :param weights: flat vector of length ``model.n_weights``, finite.
        """
        self._weights = self._check_weights(weights)

    def observe_step(self, state: np.ndarray, terminated: bool) -> None:
        """Count a state a real episode reached after a step for the learned termination (a no-op without
        ``termination="learned"``); the kernels see its new bounds at once.

        :param state: the reported state after the step.
        :param terminated: the env ended the episode there (not a time limit's truncation).
        """
        if self.termination_box is not None and self.termination_box.observe(state, terminated):
            self._write_termination_bounds()

    def _write_termination_bounds(self) -> None:
        """Copy the learned bounds (l, u) into the kernels' constants: the 2d entries before the tables, found
        as the kernel finds them (``codegen.LEARNED_TERMINATION``)."""
        assert self.termination_box is not None
        d = self.state_dim
        at = int(self._constants[-1]) - 2 * d
        lower, upper = self.termination_box.bounds()
        self._constants[at : at + d] = lower
        self._constants[at + d : at + 2 * d] = upper

    def get_state(self) -> dict:
        """Model name, weights, the ADAM state of :meth:`fit`, the model-based rate ``policy_lr``, the reward
        parameters, the recorded start states and the learned termination's statistics (picklable)."""
        starts = None if self._recorded_starts is None else self._recorded_starts.copy()
        state = {
            "model": self.model.name,
            "weights": self.get_weights(),
            "adam": self._adam.state_dict(),
            "policy_lr": self.policy_lr,
            "reward_params": self._reward.params.copy(),
            "recorded_starts": starts,
        }
        if self.termination_box is not None:
            state["termination"] = self.termination_box.get_state()
        return state

    def set_state(self, state: dict) -> None:
        """Restore :meth:`get_state`.

        :param state: a dict from :meth:`get_state` of a twin with the same model set.
        """
        if state.get("model") != self.model.name:
            raise ValueError(
                f"state is for closure model {state.get('model')!r}, this twin is {self.model.name!r}"
            )
        self.set_weights(state["weights"])
        self._adam.load_state_dict(state["adam"])
        self.policy_lr = float(state["policy_lr"])
        params = np.asarray(state["reward_params"], dtype=np.float64)
        if params.shape != self._reward.params.shape:
            raise ValueError(
                f"state has {params.size} reward parameters, this twin's reward has {self._reward.params.size}"
            )
        self._reward = SymbolicReward(self._reward.name, self._reward.builder, params, self._reward.identity)
        starts = state.get("recorded_starts")
        self._recorded_starts = None if starts is None else np.array(starts, dtype=np.float64)
        if self.termination_box is not None:
            if "termination" not in state:
                raise ValueError("state has no learned termination, and this twin learns one")
            self.termination_box.set_state(state["termination"])
            self._write_termination_bounds()

    # open loop: J_p -------------------------------------------------------------------------------
    def _check_data(self, data: Trajectories) -> None:
        if data.states.shape[2] != self.state_dim or data.actions.shape[2] != self.action_dim:
            raise ValueError(
                f"trajectories must have {self.state_dim} state and {self.action_dim} action entries, "
                f"got states {data.states.shape}, actions {data.actions.shape}"
            )

    def _fit_data(self, data: Trajectories) -> list[Trajectories]:
        """The data J_p replays, in batches of one length: the episodes (grouped by length when some ended
        early), or their windows (``fit_window``: the windows each episode has), without the clipped ones."""
        self._check_data(data)
        if self.fit_window is not None:
            data = data.windows(self.fit_window)
        return [self._unclipped(batch) for batch in data.by_length()]

    def _unclipped(self, data: Trajectories) -> Trajectories:
        """``data`` without the episodes (windows) in which a clipped entry reaches its bound (all of them
        if every one does)."""
        keep = ~np.any(self.clipped(data.states), axis=(1, 2))
        if np.all(keep) or not np.any(keep):
            return data
        rewards = None if data.rewards is None else data.rewards[keep]
        return Trajectories(data.states[keep], data.actions[keep], rewards)

    def clipped(self, states: np.ndarray) -> np.ndarray:
        """Where a clipped entry sits at its bound (within 1e-6 relative), elementwise over ``states``.

        :param states: reported states, last axis the state entries.
        """
        return np.abs(states) >= self.clip_bounds * (1.0 - 1e-6)

    def _forward_open(self, data: Trajectories, weights: np.ndarray) -> tuple:
        self._check_data(data)
        s0 = np.ascontiguousarray(self.system.internal_state(np.array(data.states[:, 0], dtype=np.float64)))
        actions = np.ascontiguousarray(data.actions)
        out = self._kernels.forward_open(
            s0,
            actions,
            weights,
            self._constants,
            self.substeps,
            self._substep,
            self._quadrature,
            self.max_abs_state,
        )
        return (*out, actions)

    def replay(self, data: Trajectories) -> tuple[np.ndarray, np.ndarray]:
        """Open-loop replay of the recorded actions from the recorded initial states, tolerating divergence.

        :param data: recorded trajectories (padded ones: each replayed for the steps it has, its last state
            repeated beyond, as in :meth:`Trajectories.padded`).
        :return: twin states (n, N+1, d) in the reported order (rows of diverged replays are +inf) and
            a boolean mask of the replays that stayed finite.
        """
        _, _, ybar, status, _ = self._forward_open(data, self._weights)
        steps = data.steps
        ok = (status == 0) | (status > steps)  # a divergence in the padding is not the episode's
        if data.lengths is not None:
            for i, n in enumerate(steps):
                ybar[i, n + 1 :] = ybar[i, n]
        ybar[~ok] = np.inf
        return ybar, ok

    def simulate(self, data: Trajectories) -> Trajectories:
        """Open-loop replay of the recorded actions from the recorded initial states (reported convention).

        Strict variant of :meth:`replay`: it **raises** as soon as one replay of the batch diverges (a
        state leaves ±``max_abs_state`` or stops being finite), which a twin fitted from near-zero
        weights or with over-fitted state terms (M4, M5) can do on unseen actions. Code that evaluates
        many trajectories (test errors, model selection) should call :meth:`replay` and use its ``ok``
        mask instead.

        :param data: recorded trajectories.
        :return: the twin's trajectories, states (n, N+1, d) in the reported order, the recorded actions.
        :raises TwinDivergenceError: if any replay diverges; the message lists the diverged trajectories.
        """
        states, ok = self.replay(data)
        if not np.all(ok):
            raise TwinDivergenceError(
                f"open-loop replay diverged for trajectories {np.flatnonzero(~ok).tolist()}"
            )
        return Trajectories(states, data.actions, lengths=data.lengths)

    def _assimilation(self, batches: list[Trajectories], weights: np.ndarray, gradient: bool) -> tuple:
        """J_p (eq. 10) over batches of one length each (:meth:`_fit_data`) and, if asked, its gradient; the
        regularisation's T0 is the longest batch's duration."""
        n = sum(len(batch) for batch in batches)
        total, grad = 0.0, None
        for batch in batches:
            nodes, stages, ybar, status, actions = self._forward_open(batch, weights)
            if np.any(status):
                return math.inf, None
            resid = ybar[:, 1:] - batch.states[:, 1:]
            total += float(np.sum(resid * resid * self.state_weights))
            if gradient:
                ybar_bar = np.zeros_like(ybar)
                ybar_bar[:, 1:] = (2.0 * self.dt / n) * resid * self.state_weights
                part = self._kernels.backward_open(
                    nodes,
                    stages,
                    actions,
                    weights,
                    self._constants,
                    self.substeps,
                    self._substep,
                    self._quadrature,
                    ybar_bar,
                )
                grad = part if grad is None else grad + part
        n_cycles = max(batch.actions.shape[1] for batch in batches)
        cost = self.dt * total / n + self.alpha_p * n_cycles * self.dt * float(weights @ weights)
        if not math.isfinite(cost):
            return math.inf, None
        if not gradient:
            return cost, None
        grad += (2.0 * self.alpha_p * n_cycles * self.dt) * weights
        if not np.all(np.isfinite(grad)):  # finite cost, but the backward pass overflowed
            return math.inf, None
        return cost, grad

    def assimilation_cost(self, data: Trajectories) -> float:
        """J_p (eq. 10) of the current weights on ``data`` (inf if a replay diverges).

        :param data: recorded trajectories.
        """
        return self._assimilation(self._fit_data(data), self._weights, False)[0]

    def assimilation_gradient(self, data: Trajectories, weights: np.ndarray | None = None) -> tuple:
        """J_p (eq. 10) and dJ_p/dw_p by the adjoint of eqs. (11)–(12).

        A replay that diverges, or a gradient that is not finite, gives (inf, None): the point is unusable
        for a gradient step either way.

        :param data: recorded trajectories.
        :param weights: w_p to evaluate at (default: the current weights).
        """
        w = self._weights if weights is None else self._check_weights(weights)
        return self._assimilation(self._fit_data(data), w, True)

    def fit(self, data: Trajectories, n_iter: int) -> OptimizationReport:
        """``n_iter`` ADAM iterations on w_p with adjoint gradients of J_p (eqs. 10–12).

        A step whose rollout diverges (or gives a non-finite gradient) is rejected: weights and moments
        stay, the step size of the rest of the call is halved, and ``n_rejected`` counts it. If the
        starting weights already diverge (or their gradient is not finite) they are halved towards 0
        (free fall, always finite) until cost and gradient are finite, each halving counted as a
        rejection. Never raises for a divergence. The ADAM moments persist across calls.

        :param data: recorded trajectories (the assimilation buffer).
        :param n_iter: n_G ≥ 0.
        """
        if int(n_iter) != n_iter or n_iter < 0:
            raise ValueError(f"n_iter must be an integer >= 0, got {n_iter!r}")
        self._observe_data(data)
        data = self._fit_data(data)
        w = self._weights
        cost, grad = self._assimilation(data, w, True)
        rejected = 0
        while grad is None and n_iter > 0 and rejected < 64:
            w = 0.5 * w
            rejected += 1
            cost, grad = self._assimilation(data, w, True)
        if grad is None:
            return OptimizationReport(np.array([cost]), rejected, True)
        w, costs, step_rejections = descend(
            self._adam, w, cost, grad, lambda x: self._assimilation(data, x, True), n_iter
        )
        self._weights = w
        return OptimizationReport(np.array(costs), rejected + step_rejections, False)

    def _observe_data(self, data: Trajectories) -> None:
        """What :meth:`fit` learns besides w_p: the start states of J_a and the reward model."""
        if self.start_states == "recorded":
            self._recorded_starts = np.ascontiguousarray(self.system.internal_state(data.states[:, 0].copy()))
        if self._reward_model is not None and data.rewards is not None:
            batches = data.by_length()  # the steps each episode has, not the padding
            y = np.concatenate([b.states[:, :-1].reshape(-1, self.state_dim) for b in batches])
            y_next = np.concatenate([b.states[:, 1:].reshape(-1, self.state_dim) for b in batches])
            actions = np.concatenate([b.actions.reshape(-1, self.action_dim) for b in batches])
            rewards = np.concatenate([b.rewards.ravel() for b in batches])
            self._reward = self._reward_model.fit(y, actions, y_next, rewards)

    @property
    def reward(self) -> SymbolicReward:
        """The reward J_a uses (with its current parameters)."""
        return self._reward

    # closed loop: J_a -----------------------------------------------------------------------------
    def _check_policy(self, policy: TwinPolicy) -> None:
        if isinstance(policy, LinearTanhPolicy):
            expected = (self.action_dim, self.state_dim)
            if policy.weight.shape != expected:
                raise ValueError(f"policy weight must be {expected}, got {policy.weight.shape}")
        elif isinstance(policy, SquashedMLP):
            if policy.sizes[0] != self.state_dim or policy.sizes[-1] != self.action_dim:
                raise ValueError(
                    f"an MLP policy for this twin maps {self.state_dim} inputs to {self.action_dim} actions, "
                    f"got sizes {policy.sizes}"
                )
        else:
            raise ValueError(
                f"the twin evaluates LinearTanhPolicy or SquashedMLP, got {type(policy).__name__}"
            )

    def _fast_path(self, policy: TwinPolicy) -> bool:
        """The drone's compiled eq.-(6) kernels apply: linear policy, tracking reward, one start state, no
        termination (those kernels run the whole horizon)."""
        return (
            isinstance(policy, LinearTanhPolicy)
            and self._tracking is not None
            and self.start_states == "initial"
            and self.termination is None
        )

    def _starts(self) -> np.ndarray:
        if self.start_states == "recorded" and self._recorded_starts is not None:
            return self._recorded_starts
        return self._initial_internal[None]

    @staticmethod
    def _as_mlp(policy: TwinPolicy) -> SquashedMLP:
        if isinstance(policy, SquashedMLP):
            return policy
        sizes = (policy.weight.shape[1], policy.weight.shape[0])
        return SquashedMLP(sizes, "Identity", policy.params, policy.low, policy.high)

    def _forward_mlp(
        self,
        policy: TwinPolicy,
        store: bool,
        starts: np.ndarray | None = None,
        length: int | None = None,
        discount: float = 1.0,
    ) -> tuple:
        """The general closed loop from ``starts`` (internal states; default :meth:`_starts`) for ``length``
        steps (default H), rewards discounted by ``discount``."""
        mlp = self._as_mlp(policy)
        starts = self._starts() if starts is None else starts
        length = self.horizon if length is None else length
        return mlp, self._kernels.forward_closed_mlp(
            starts,
            mlp.flat_params,
            np.array(mlp.sizes, dtype=np.int64),
            mlp.activation_code,
            mlp.low,
            mlp.high,
            self._target,
            length,
            self._weights,
            self._constants,
            self.substeps,
            self._substep,
            self._quadrature,
            self.max_abs_state,
            self._reward.params,
            float(discount),
            store,
        )

    def _objective_starts(self, objective: PolicyObjective) -> np.ndarray | None:
        """The objective's start states as internal states, or None (the twin's own)."""
        if objective.starts is None:
            return None
        starts = np.asarray(objective.starts, dtype=np.float64)
        if starts.shape[1] != self.state_dim:
            raise ValueError(f"objective starts must have {self.state_dim} entries, got {starts.shape[1]}")
        return np.ascontiguousarray(self.system.internal_state(starts.copy()))

    def _policy_gradient_mlp(self, policy: TwinPolicy, objective: PolicyObjective | None = None) -> tuple:
        """J and dJ/dw_a on the general path: the paper's J_a, or ``objective`` (its starts, horizon, γ and the
        terminal value V at each episode that reached the horizon: ∂V/∂ȳ seeds the adjoint there)."""
        objective = PolicyObjective() if objective is None else objective
        starts = self._objective_starts(objective)
        mlp, out = self._forward_mlp(policy, True, starts, objective.horizon, objective.discount)
        nodes, stages, ybar, actions, zs, hs, cost, status, lengths, ended = out
        if np.any(status) or not math.isfinite(cost):
            return math.inf, None
        end_bar = np.zeros((len(lengths), self.state_dim))
        terminal_grad = None
        if objective.terminal is not None:
            cost, end_bar, terminal_grad = self._terminal(objective, mlp, ybar, lengths, ended, cost)
            if not math.isfinite(cost):
                return math.inf, None
        grad = self._kernels.backward_closed_mlp(
            nodes,
            stages,
            ybar,
            actions,
            zs,
            hs,
            mlp.flat_params,
            np.array(mlp.sizes, dtype=np.int64),
            mlp.activation_code,
            mlp.low,
            mlp.high,
            self._target,
            self._weights,
            self._constants,
            self.substeps,
            self._substep,
            self._quadrature,
            self._reward.params,
            float(objective.discount),
            lengths,
            end_bar,
        )
        if terminal_grad is not None:
            grad = grad + terminal_grad
        if not np.all(np.isfinite(grad)):
            return math.inf, None
        return cost, grad

    def _terminal(
        self,
        objective: PolicyObjective,
        mlp: SquashedMLP,
        ybar: np.ndarray,
        lengths: np.ndarray,
        ended: np.ndarray,
        cost: float,
    ) -> tuple[float, np.ndarray, np.ndarray]:
        """J with −(1/B) Σ_b γ^{L_b} V_b added over the episodes that reached the horizon, ∂J/∂ȳ_{L_b} (B, d)
        and ∂J/∂w_a of that term."""
        assert objective.terminal is not None
        n_b = len(lengths)
        e = ybar[np.arange(n_b), lengths] - self._target
        weights = np.where(ended == 0, -(objective.discount ** lengths.astype(np.float64)) / n_b, 0.0)
        values, de, dparams = objective.terminal(e, mlp.flat_params, weights)
        total = cost + float(np.sum(weights * values))
        return total, np.ascontiguousarray(de, dtype=np.float64), np.asarray(dparams, dtype=np.float64)

    def _forward_closed(self, policy: LinearTanhPolicy) -> tuple:
        self._check_policy(policy)
        return self._kernels.forward_closed(
            self._initial_internal,
            policy.weight,
            policy.bias,
            policy.low,
            policy.high,
            self._target,
            self.horizon,
            self._weights,
            self._constants,
            self.substeps,
            self._substep,
            self._quadrature,
            self.max_abs_state,
            self._tracking.eta,
            self._tracking.inv_sigma2,
        )

    def policy_gradient(self, policy: TwinPolicy) -> tuple:
        """J_a (eq. 13) and dJ_a/dw_a (eq. 14, w_a = ``policy.params``).

        A diverging episode, or a gradient that is not finite, gives (inf, None).

        :param policy: the policy of eq. (6) or an MLP actor.
        """
        self._check_policy(policy)
        if not self._fast_path(policy):
            return self._policy_gradient_mlp(policy)
        nodes, stages, ybar, actions, tanh, cost, status = self._forward_closed(policy)
        if status or not math.isfinite(cost):
            return math.inf, None
        ybar_bar = np.zeros_like(ybar)
        ybar_bar[1:] = -self._tracking.gradient(ybar[1:] - self._target)
        w_bar, b_bar = self._kernels.backward_closed(
            nodes,
            stages,
            actions,
            tanh,
            ybar,
            policy.weight,
            policy.low,
            policy.high,
            self._target,
            self._weights,
            self._constants,
            self.substeps,
            self._substep,
            self._quadrature,
            ybar_bar,
        )
        grad = np.concatenate([w_bar.ravel(), b_bar])
        if not np.all(np.isfinite(grad)):  # finite cost, but the backward pass overflowed
            return math.inf, None
        return cost, grad

    def policy_cost(self, policy: TwinPolicy) -> float:
        """J_a = −Σ_k r_k of the closed-loop twin episode(s) (inf if one diverges).

        On the fast path one compiled call that keeps no trajectory and evaluates r (eqs. 2–3) with the
        compiled copy of the env's :class:`TrackingReward`; otherwise the general path without storing.

        :param policy: the policy of eq. (6) or an MLP actor.
        """
        self._check_policy(policy)
        if not self._fast_path(policy):
            cost = self._forward_mlp(policy, False)[1][6]
            return cost if math.isfinite(cost) else math.inf
        cost = self._kernels.closed_loop_cost(
            self._initial_internal,
            policy.weight,
            policy.bias,
            policy.low,
            policy.high,
            self._target,
            self.horizon,
            self._weights,
            self._constants,
            self.substeps,
            self._substep,
            self._quadrature,
            self.max_abs_state,
            self._tracking.eta,
            self._tracking.inv_sigma2,
        )
        return cost if math.isfinite(cost) else math.inf

    def predict_episode_cost(self, policy: TwinPolicy, episode: Trajectories) -> float:
        """The twin's J_a of the real episode(s) ``policy`` flew, the paired cost of RVET (eq. 15).

        With ``start_states="initial"`` the twin's episodes are the real ones (:meth:`policy_cost`). With
        ``"recorded"`` the real episodes start at random states and may be longer than H: ``policy`` flies
        the twin from ``episode``'s start state(s) for ``episode``'s length, J_a = −Σ_k r_k (mean over the
        episodes); inf if one diverges.

        :param policy: the policy of eq. (6) or an MLP actor.
        :param episode: the recorded real episode(s), states in the reported order.
        """
        if self.start_states == "initial":
            return self.policy_cost(policy)
        self._check_policy(policy)
        self._check_data(episode)
        starts = np.ascontiguousarray(self.system.internal_state(episode.states[:, 0].copy()))
        cost = self._forward_mlp(policy, False, starts, episode.actions.shape[1])[1][6]
        return cost if math.isfinite(cost) else math.inf

    def optimize_policy(self, policy: TwinPolicy, n_iter: int) -> tuple[TwinPolicy, OptimizationReport]:
        """``n_iter`` ADAM iterations on w_a with adjoint gradients of J_a (eqs. 13–14), fresh moments.

        Diverging steps (or non-finite gradients) are rejected like in :meth:`fit`; if the starting
        policy already diverges, the report says so and the policy is returned unchanged. Never raises
        for a divergence. Returns the last accepted policy.

        :param policy: the starting policy (not modified).
        :param n_iter: n_mb ≥ 0.
        """
        return self._descend_policy(policy, n_iter, self.policy_gradient)

    def _descend_policy(
        self, policy: TwinPolicy, n_iter: int, gradient: Callable[[TwinPolicy], tuple]
    ) -> tuple[TwinPolicy, OptimizationReport]:
        """``n_iter`` ADAM iterations (rate ``policy_lr``, fresh moments) on ``gradient``'s cost, diverging
        steps rejected; the policy unchanged if it diverges from the start."""
        if int(n_iter) != n_iter or n_iter < 0:
            raise ValueError(f"n_iter must be an integer >= 0, got {n_iter!r}")
        params = policy.params
        cost, grad = gradient(policy)
        if grad is None:
            return policy.with_params(params), OptimizationReport(np.array([cost]), 0, True)
        adam = Adam(params.size, self.policy_lr)
        params, costs, rejected = descend(
            adam, params, cost, grad, lambda x: gradient(policy.with_params(x)), n_iter
        )
        return policy.with_params(params), OptimizationReport(np.array(costs), rejected, False)

    supports_objectives = True

    def observation_states(self, observations: np.ndarray) -> np.ndarray:
        """ȳ = e + s̃: the policy's input is the tracking error e = ȳ − s̃ (eq. 6), and an RT env's observation
        is that input (the drone's e; a box twin's observation itself, s̃ = 0).

        :param observations: (B, d).
        """
        observations = np.asarray(observations, dtype=np.float64)
        if observations.ndim != 2 or observations.shape[1] != self.state_dim:
            raise ValueError(f"observations must be (B, {self.state_dim}), got shape {observations.shape}")
        return observations + self._target

    def objective_cost(self, policy: TwinPolicy, objective: PolicyObjective) -> float:
        """The value of ``objective`` (:class:`~sb3_twinning.common.twin.PolicyObjective`) for ``policy`` on the
        general path; inf if an episode diverges.

        :param policy: the policy of eq. (6) or an MLP actor.
        :param objective: starts, horizon, γ and terminal value.
        """
        self._check_policy(policy)
        starts = self._objective_starts(objective)
        mlp, out = self._forward_mlp(policy, False, starts, objective.horizon, objective.discount)
        _, _, ybar, _, _, _, cost, status, lengths, ended = out
        if np.any(status) or not math.isfinite(cost):
            return math.inf
        if objective.terminal is not None:  # its value only: no adjoint pass
            cost = self._terminal(objective, mlp, ybar, lengths, ended, cost)[0]
        return cost if math.isfinite(cost) else math.inf

    def objective_gradient(self, policy: TwinPolicy, objective: PolicyObjective) -> tuple:
        """``objective`` and its gradient in w_a (adjoint of the twin, the MLP's reverse pass, the terminal
        value's gradient); (inf, None) if an episode diverges or the gradient is not finite.

        :param policy: the policy of eq. (6) or an MLP actor.
        :param objective: starts, horizon, γ and terminal value.
        """
        self._check_policy(policy)
        return self._policy_gradient_mlp(policy, objective)

    def optimize_objective(
        self, policy: TwinPolicy, n_iter: int, objective: PolicyObjective
    ) -> tuple[TwinPolicy, OptimizationReport]:
        """:meth:`optimize_policy` on ``objective``: ``n_iter`` ADAM iterations (rate ``policy_lr``, fresh
        moments), diverging steps rejected; the policy is returned unchanged if it diverges from the start.

        :param policy: the starting policy (not modified).
        :param n_iter: ADAM iterations ≥ 0.
        :param objective: starts, horizon, γ and terminal value.
        """
        return self._descend_policy(policy, n_iter, lambda p: self.objective_gradient(p, objective))

    def rollout(self, policy: TwinPolicy) -> Trajectories:
        """The closed-loop twin episode(s) of ``policy`` in the real environment's reporting convention
        (one per start state).

        Raises on divergence like :meth:`simulate`; :meth:`policy_cost` is the non-raising alternative
        (inf for a diverging episode).

        :param policy: the policy of eq. (6) or an MLP actor.
        :raises TwinDivergenceError: if an episode diverges (the message names the step).
        """
        self._check_policy(policy)
        if not self._fast_path(policy):
            _, (_, _, ybar, actions, _, _, _, status, lengths, _) = self._forward_mlp(policy, False)
            if np.any(status):
                raise TwinDivergenceError(f"closed-loop twin episodes diverged in steps {status.tolist()}")
            for b, steps in enumerate(lengths):  # after a termination: the padding of Trajectories
                ybar[b, steps + 1 :], actions[b, steps:] = ybar[b, steps], actions[b, steps - 1]
            return Trajectories(ybar, actions, lengths=lengths)
        _, _, ybar, actions, _, _, status = self._forward_closed(policy)
        if status:
            raise TwinDivergenceError(f"closed-loop twin episode diverged in cycle {status}")
        return Trajectories(ybar, actions)
