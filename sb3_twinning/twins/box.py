"""A polynomial twin for any environment with ``Box`` observation and action spaces (SINDy-style).

The observation y is the twin's state; it evolves by the ODE dy/dt = known(y; c) + o ∘ (W φ(ŷ, â)) with
φ all monomials of the scaled variables ŷ = y / y_ref, â = a / a_ref up to a chosen degree, integrated with
RK4 between env steps (Δt = the env's step duration) and reported at the end of each step. The weights W
are fitted online from the recorded episodes by the same J_p (eq. 10) and ADAM as the drone's twin, with
the same divergence guards; :func:`least_squares_weights` gives a regression start from the data.

The reward of J_a is the env's own if the user gives it (a :class:`~sb3_twinning.twins.reward.SymbolicReward`,
e.g. :func:`~sb3_twinning.twins.reward.pendulum_reward`), else a polynomial model fitted to the observed
rewards. Policy episodes start from the recorded start states and last ``horizon`` steps.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sb3_twinning.common.trajectories import Trajectories
from sb3_twinning.common.twin import OptimizationReport
from sb3_twinning.twins.library import ClosureModel
from sb3_twinning.twins.polynomial import PolynomialTwin
from sb3_twinning.twins.reward import (
    PolynomialReward,
    SymbolicReward,
    SymbolicTermination,
    inverted_pendulum_terminated,
    monomial_features,
    monomials,
    pendulum_reward,
    user_reward,
)
from sb3_twinning.twins.system import PolynomialSystem
from sb3_twinning.twins.termination import LEARNED

#: ``(s, c) -> [known_0, …]``: known terms of dy/dt in sympy (e.g. a gravity term); default none.
KnownTerms = Callable[[Any, Any], Sequence[Any]]


def _identity(states: np.ndarray) -> np.ndarray:
    """Y = identity: the recorded state is the integrated one."""
    return np.array(states, dtype=np.float64)


def _variables(d: int, m: int, s: Any, a: Any, c: Any) -> list[Any]:
    """ŷ = y ∘ (1/y_ref), â = a ∘ (1/a_ref)."""
    return [s[i] * c[i] for i in range(d)] + [a[k] * c[d + k] for k in range(m)]


def _output_scale(d: int, m: int, c: Any, i: int) -> Any:
    """o_i."""
    return c[d + m + i]


def _observation(d: int, s: Any) -> list[Any]:
    """Y(s) = s."""
    return [s[i] for i in range(d)]


@functools.cache
def box_system(state_dim: int, action_dim: int, known_terms: KnownTerms | None = None) -> PolynomialSystem:
    """The structure of a Box twin: closure on every row, Y = identity, c = [1/y_ref, 1/a_ref, o]; the
    generic kernels evaluate it (no code is generated but for the known terms).

    Cached, so equal arguments give the same (picklable) object.

    :param state_dim: observation dimension d.
    :param action_dim: action dimension m.
    :param known_terms: known part of dy/dt (sympy), or None.
    """
    d, m = int(state_dim), int(action_dim)
    return PolynomialSystem(
        name=f"box{d}x{m}",
        state_dim=d,
        action_dim=m,
        n_constants=2 * d + m,
        closure_rows=tuple(range(d)),
        variables=functools.partial(_variables, d, m),
        output_scale=functools.partial(_output_scale, d, m),
        known_terms=known_terms,
        observation=functools.partial(_observation, d),
        internal_state=_identity,
        source_modules=("sb3_twinning.twins.box",),
        generic=True,
    )


def box_model(state_dim: int, action_dim: int, degree: int = 2) -> ClosureModel:
    """All monomials of (ŷ, â) with total degree 1..``degree`` (d outputs).

    :param state_dim: d.
    :param action_dim: m.
    :param degree: highest total degree.
    """
    names = tuple(f"y{i}" for i in range(state_dim)) + tuple(f"a{k}" for k in range(action_dim))
    return ClosureModel(f"degree{degree}", monomials(state_dim + action_dim, degree), names, state_dim)


def space_scale(space: spaces.Box, fallback: float = 1.0) -> np.ndarray:
    """Per-entry reference magnitudes of a Box: max(|low|, |high|) where finite and > 0, else ``fallback``.

    :param space: the Box.
    :param fallback: the scale of unbounded entries.
    """
    bound = np.maximum(np.abs(space.low.astype(np.float64)), np.abs(space.high.astype(np.float64)))
    return np.where(np.isfinite(bound) & (bound > 0), bound, fallback)


class BoxTwin(PolynomialTwin):
    """:class:`PolynomialTwin` on a :func:`box_system`, whose first :meth:`fit` starts from the least-squares
    regression of the data (:func:`least_squares_weights`) when ``warm_start`` is set and no weights were
    set since construction.

    :param warm_start: replace the initial weights by the regression on the first fit's data.
    :param args: :class:`PolynomialTwin` arguments.
    :param kwargs: :class:`PolynomialTwin` keyword arguments.
    """

    def __init__(self, *args: Any, warm_start: bool = True, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.warm_start_pending = bool(warm_start)

    def fit(self, data: Trajectories, n_iter: int) -> OptimizationReport:
        """:meth:`PolynomialTwin.fit`, after the least-squares start on the first call (if pending).

        :param data: recorded trajectories.
        :param n_iter: ADAM iterations.
        """
        if self.warm_start_pending and len(data) > 0:
            self.warm_start_pending = False
            start = least_squares_weights(self, data)
            if np.all(np.isfinite(start)):
                self.set_weights(start)
        return super().fit(data, n_iter)

    def set_weights(self, weights: np.ndarray) -> None:
        """Replace w_p (weights set by the user also cancel a pending warm start).

        :param weights: flat vector of length ``model.n_weights``, finite.
        """
        super().set_weights(weights)
        self.warm_start_pending = False

    def get_state(self) -> dict:
        """:meth:`PolynomialTwin.get_state` and whether the warm start is still pending."""
        return {**super().get_state(), "warm_start_pending": self.warm_start_pending}

    def set_state(self, state: dict) -> None:
        """Restore :meth:`get_state`.

        :param state: a dict from :meth:`get_state`.
        """
        super().set_state(state)
        self.warm_start_pending = bool(state.get("warm_start_pending", False))


def box_twin(
    observation_space: spaces.Box,
    action_space: spaces.Box,
    *,
    dt: float = 1.0,
    horizon: int = 50,
    degree: int = 2,
    reward: SymbolicReward | None = None,
    reward_ridge: float = 1e-10,
    known_terms: KnownTerms | None = None,
    state_scale: Sequence[float] | None = None,
    rate_scale: Sequence[float] | None = None,
    max_abs_state: float = 1e3,
    warm_start: bool = True,
    clipped: Sequence[int] = (),
    termination: SymbolicTermination | str | None = None,
    **kwargs: Any,
) -> BoxTwin:
    """A :class:`PolynomialTwin` for an env with these spaces (see the module docstring).

    :param observation_space: 1-D Box of the observation (the twin's state).
    :param action_space: 1-D Box of the action.
    :param dt: Δt, the env's step duration (the ODE's time unit).
    :param horizon: H, steps of a policy episode in the twin (from the recorded start states).
    :param degree: highest monomial degree of the closure (and of the fitted reward model).
    :param reward: the env's reward as a differentiable expression; None fits a polynomial model.
    :param reward_ridge: the fitted model's Tikhonov weight (:class:`PolynomialReward` ``ridge``).
    :param known_terms: known part of dy/dt, or None.
    :param state_scale: y_ref (default: the observation bounds, 1 where unbounded).
    :param rate_scale: o, the closure's output scale per state entry (default y_ref per unit time).
    :param max_abs_state: a state entry beyond this marks a rollout as diverged.
    :param warm_start: start the first fit from the least-squares regression of its data.
    :param clipped: observation entries the env clips at the Box bounds (Pendulum-v1: ``(2,)``, θ̇ at ±8):
        trajectory windows in which they reach the bound are left out of the fit
        (:class:`PolynomialTwin` ``clip_bounds``).
    :param termination: the env's termination condition on the observation, or ``"learned"``: the box of the
        states real episodes survived (:mod:`~sb3_twinning.twins.termination`); None: the twin's episodes
        last the horizon (an env whose episodes end on a state condition then looks better in the twin than
        it is).
    :param kwargs: further :class:`PolynomialTwin` options (``substeps``, ``lr``, ``policy_lr``, ``alpha_p``,
        ``weights``, ``init_scale``, ``seed``, ``state_weights``).
    """
    for name, space in (("observation", observation_space), ("action", action_space)):
        if not isinstance(space, spaces.Box) or len(space.shape) != 1:
            raise ValueError(f"a Box twin needs a 1-D Box {name} space, got {space}")
    d, m = observation_space.shape[0], action_space.shape[0]
    y_ref = (
        space_scale(observation_space) if state_scale is None else np.asarray(state_scale, dtype=np.float64)
    )
    a_ref = space_scale(action_space)
    rate = y_ref if rate_scale is None else np.asarray(rate_scale, dtype=np.float64)
    bounds = np.full(d, np.inf)
    for j in clipped:
        if int(j) != j or not 0 <= j < d:
            raise ValueError(f"clipped entries must be observation indices in [0, {d}), got {j!r}")
        bounds[int(j)] = max(abs(float(observation_space.low[j])), abs(float(observation_space.high[j])))
        if not np.isfinite(bounds[int(j)]):
            raise ValueError(f"observation entry {j} is unbounded, so the env cannot clip it at a bound")
    if y_ref.shape != (d,) or rate.shape != (d,) or np.any(y_ref <= 0) or np.any(rate <= 0):
        raise ValueError(f"state_scale and rate_scale must be {d} positive numbers")
    constants = np.concatenate([1.0 / y_ref, 1.0 / a_ref, rate])
    twin_reward = reward if reward is not None else PolynomialReward(y_ref, a_ref, degree, ridge=reward_ridge)
    kwargs.setdefault("substeps", 2)
    return BoxTwin(
        box_system(d, m, known_terms),
        box_model(d, m, degree),
        constants,
        dt=dt,
        horizon=horizon,
        target=np.zeros(d),
        reward=twin_reward,
        max_abs_state=max_abs_state,
        reported="end",
        start_states="recorded",
        warm_start=warm_start,
        clip_bounds=bounds,
        termination=termination,
        **kwargs,
    )


def least_squares_weights(twin: PolynomialTwin, data: Trajectories, ridge: float = 1e-6) -> np.ndarray:
    """Closure weights from a regression of the finite-difference rates on the features (SINDy's step):
    (y_{k+1} − y_k)/Δt − known(ȳ) ≈ o ∘ W φ(ȳ, a_k) at the step midpoints ȳ = (y_k + y_{k+1})/2.

    A start for the adjoint fit (``twin.set_weights``), not a replacement of it: the finite difference is
    first-order accurate, J_p then fits the integrated trajectories. Steps in which a clipped entry
    (``twin.clip_bounds``) is at its bound are left out, unless all are.

    :param twin: a twin from :func:`box_twin` (its system's known terms must be zero).
    :param data: recorded trajectories.
    :param ridge: Tikhonov weight (relative to the mean squared feature).
    """
    d, m = twin.state_dim, twin.action_dim
    c = twin.system_constants
    batches = data.by_length()  # the steps each episode has, not its padding
    y0 = np.concatenate([b.states[:, :-1].reshape(-1, d) for b in batches])
    y1 = np.concatenate([b.states[:, 1:].reshape(-1, d) for b in batches])
    a = np.concatenate([b.actions.reshape(-1, m) for b in batches])
    free = ~np.any(twin.clipped(y0) | twin.clipped(y1), axis=1)  # clipped steps are not the ODE's
    if np.any(free):
        y0, y1, a = y0[free], y1[free], a[free]
    rates = (y1 - y0) / twin.dt
    mid = 0.5 * (y0 + y1)
    z = np.concatenate([mid * c[:d], a * c[d : d + m]], axis=1)
    phi = monomial_features(z, np.array(twin.model.monomials, dtype=np.int64))
    gram = phi.T @ phi
    lam = ridge * max(float(np.trace(gram)) / len(gram), 1e-12)
    coef = np.linalg.solve(gram + lam * np.eye(len(gram)), phi.T @ (rates / c[d + m :]))
    return coef.T.ravel()


#: Pendulum-v1's ODE in y = (cos θ, sin θ, θ̇) and u, (state entry i, monomial) → coefficient of dy_i/dt in
#: physical units: d cos θ/dt = −sin θ θ̇, d sin θ/dt = cos θ θ̇, dθ̇/dt = 3g/(2l) sin θ + 3/(m l²) u (g = 10,
#: l = m = 1; up to the env's clip of θ̇ and its semi-implicit Euler step). The physics check's reference.
PENDULUM_ODE: dict[tuple[int, str], float] = {
    (0, "y1*y2"): -1.0,
    (1, "y0*y2"): 1.0,
    (2, "y1"): 15.0,
    (2, "a0"): 3.0,
}


def closure_weights(twin: PolynomialTwin, terms: dict[tuple[int, str], float]) -> np.ndarray:
    """w_p of a :func:`box_twin` whose closure is the right-hand side ``terms`` given in physical units: the
    inverse of :func:`box_system`'s scaling f_i = o_i Σ_j W_ij Π_v (x_v / x_ref,v)^p_vj, i.e.
    W_ij = coefficient · Π_v x_ref,v^p_vj / o_i; zero for the monomials not in ``terms``.

    :param twin: a twin from :func:`box_twin`.
    :param terms: (state entry i, monomial name as in ``twin.model.feature_names``) → coefficient.
    """
    d, m = twin.state_dim, twin.action_dim
    reference, rate = 1.0 / twin.system_constants[: d + m], twin.system_constants[d + m :]
    index = {name: j for j, name in enumerate(twin.model.feature_names)}
    weights = np.zeros((d, twin.model.n_features))
    for (i, monomial), value in terms.items():
        j = index[monomial]
        weights[i, j] = value * np.prod(reference ** np.array(twin.model.monomials[j])) / rate[i]
    return weights.ravel()


#: The model-based update's ADAM rate on the weights of an MLP actor (the generic default, from the ablation of
#: ``docs/any-env.md`` with 100 iterations per episode from replay-buffer starts: 1e-3 and 3e-3 learn slower,
#: 1e-2 does not learn; the drone's 0.02 is for its linear eq.-6 actor).
GENERIC_POLICY_LR = 5e-3
#: The fitted reward's Tikhonov weight in the generic defaults (:class:`PolynomialReward` ``ridge``, relative to
#: the mean squared feature). Its features of y_k and y_{k+1} are nearly collinear (y_{k+1} ≈ y_k + Δt f), so
#: the least-squares fit with a negligible weight (1e-10) has coefficients of several hundred that cancel on
#: the data and not off it: on Pendulum-v1 it predicted up to +15 per step at the upright state the bootstrap
#: episodes had not reached (the true reward is ≤ 0). Measured on Pendulum-v1 (``docs/any-env.md``): 1e-3 and
#: 1e-2 leave dips and a seed at −373, 0.1 and 1 none, 1 the steadiest (the ablation: −110.2 ± 0.5 after
#: 4 000 steps against −117.6 ± 7.5 at 0.1; its model's own error is twice 0.1's, which the policy does not feel).
GENERIC_REWARD_RIDGE = 1.0
#: Exact rewards shipped with the package, by name (what a YAML file's ``twin_kwargs.reward`` may select).
KNOWN_REWARDS: dict[str, Callable[[Any, Any, Any], Any]] = {"pendulum": pendulum_reward}
#: Termination conditions shipped with the package, by name (``twin_kwargs.termination``).
KNOWN_TERMINATIONS: dict[str, Callable[[Any], Any]] = {"inverted_pendulum": inverted_pendulum_terminated}


def box_twin_factory(
    env: gym.Env,
    seed: int | None = None,
    episode_length: int | None = None,
    reward: str | SymbolicReward | None = None,
    termination: str | SymbolicTermination | None = None,
    observation_space: spaces.Box | None = None,
    action_space: spaces.Box | None = None,
    clipped: Sequence[int] | str = "auto",
    **kwargs: Any,
) -> Callable[[], PolynomialTwin]:
    """A picklable factory of the default twin of an env that has no twin of its own: :func:`box_twin` on the
    spaces the agent sees, Δt = ``env.unwrapped.dt`` (else 1), horizon H = min(50, episode length), degree 2,
    windows of 10 steps for J_p, the model-based ADAM rate :data:`GENERIC_POLICY_LR`, the fitted polynomial
    reward (Tikhonov weight :data:`GENERIC_REWARD_RIDGE`) unless ``reward`` names one of
    :data:`KNOWN_REWARDS` or is a :class:`SymbolicReward`, and no termination unless ``termination`` is
    ``"learned"`` (:mod:`~sb3_twinning.twins.termination`), names one of :data:`KNOWN_TERMINATIONS` or is a
    :class:`SymbolicTermination`; every observation entry with finite Box bounds is treated as one the env
    may clip there (``clipped="auto"``).

    :param env: the (unwrapped or wrapped) gymnasium env.
    :param seed: seed of the near-zero initial weights.
    :param episode_length: steps of the env's episodes (the default horizon is at most this), if known.
    :param reward: None, a name in :data:`KNOWN_REWARDS`, or a reward expression.
    :param termination: None (the twin's episodes last the horizon), ``"learned"`` (the box of the states
        real episodes survived), a name in :data:`KNOWN_TERMINATIONS`, or a termination condition. Not the
        default: on InvertedPendulum-v5 the learned one made RTDDPG's seed 0 end on 205 instead of 1000
        (docs/any-env.md, "Termination").
    :param observation_space: the observation space the agent sees (default ``env.observation_space``: give
        the wrapped one when wrappers such as ``FlattenObservation`` change it).
    :param action_space: the action space the agent sees (default ``env.action_space``).
    :param clipped: observation entries the env clips at their bounds (:func:`box_twin`), or ``"auto"``: every
        entry with finite bounds (a window in which one sits at its bound is left out of the fit; an entry
        that only approaches its bound costs nothing). On Pendulum-v1 (θ̇ clipped at ±8) the twin fitted
        with the clipped windows had spurious closure terms up to 0.95 (scaled) in d cos θ/dt, and the
        model-based actor optimised in it swung up in the twin but not in reality (real −1 341 after 600
        iterations); with them left out, −108.
    :param kwargs: :func:`box_twin` overrides (``horizon``, ``degree``, ``dt``, ``fit_window``, ``lr``, ...).
    """
    if isinstance(reward, str):
        if reward not in KNOWN_REWARDS:
            raise ValueError(f"unknown twin reward {reward!r}; known: {sorted(KNOWN_REWARDS)}")
        reward = user_reward(reward, KNOWN_REWARDS[reward])
    if isinstance(termination, str) and termination != LEARNED:
        if termination not in KNOWN_TERMINATIONS:
            raise ValueError(
                f"unknown twin termination {termination!r}; known: {sorted(KNOWN_TERMINATIONS)} or {LEARNED!r}"
            )
        termination = SymbolicTermination(termination, KNOWN_TERMINATIONS[termination])
    space = env.observation_space if observation_space is None else observation_space
    if isinstance(clipped, str):
        if clipped != "auto":
            raise ValueError(f"clipped must be a list of observation entries or 'auto', got {clipped!r}")
        bounded = np.isfinite(space.low) & np.isfinite(space.high) if isinstance(space, spaces.Box) else []
        clipped = tuple(int(j) for j in np.flatnonzero(bounded))
    options: dict[str, Any] = {
        "dt": float(getattr(env.unwrapped, "dt", 1.0)),
        "clipped": clipped,
        "horizon": min(50, episode_length) if episode_length else 50,
        "fit_window": 10,
        "policy_lr": GENERIC_POLICY_LR,
        "reward_ridge": GENERIC_REWARD_RIDGE,
        "seed": seed,
        **kwargs,
    }
    return functools.partial(
        box_twin,
        space,
        env.action_space if action_space is None else action_space,
        reward=reward,
        termination=termination,
        **options,
    )
