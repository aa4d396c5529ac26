"""The reward a twin's policy cost J_a = −Σ_k r_k (eq. 13) is computed with, as a differentiable expression.

A :class:`SymbolicReward` is r_k = r(y_k, a_k, y_{k+1}; p, c): a function of the reported state before
the step, the action, the reported state after it, a parameter vector p (fitted or given numbers; never
literals in generated code) and the twin's constants c. Its expression is built once with sympy and
compiled with the twin's kernels (``reward_value``, ``reward_vjp``), so the policy gradient stays exact.

- :func:`tracking_reward`: eqs. (2)–(3) on e_{k+1} = y_{k+1} − s̃ (the drone's; p = [η, 1/σ², s̃]);
- :class:`PolynomialReward`: the default for an env without a known reward, r ≈ Σ_j p_j ψ_j with the
  monomials ψ_j (degree ≤ D, constant included) of the scaled (y_k, a_k, y_{k+1}), fitted by least squares
  to the observed rewards;
- any user function ``f(y, a, y_next) -> sympy expression`` (e.g. :func:`pendulum_reward`, Pendulum-v1's
  exact reward) via :func:`user_reward`.
"""

from __future__ import annotations

import inspect
import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sb3_twinning.common.validation import is_real

#: ``(y, a, y_next, p, c) -> sympy expression``: entries are indexable sympy objects.
RewardBuilder = Callable[[Any, Any, Any, Any, Any], Any]


@dataclass(frozen=True)
class SymbolicReward:
    """A reward expression and its parameter vector.

    :param name: identifier (part of the kernel cache key).
    :param builder: ``(y, a, y_next, p, c) -> expr``.
    :param params: p, the numbers the expression reads (length fixed by the builder).
    :param identity: text that identifies the builder (its source; part of the kernel cache key).
    """

    name: str
    builder: RewardBuilder
    params: np.ndarray = field(default_factory=lambda: np.zeros(0))
    identity: str = ""

    def __post_init__(self) -> None:
        params = np.array(self.params, dtype=np.float64).reshape(-1)
        if not np.all(np.isfinite(params)):
            raise ValueError(f"reward {self.name!r} parameters must be finite, got {params}")
        object.__setattr__(self, "params", params)
        if not self.identity:
            try:
                text = inspect.getsource(self.builder)
            except (OSError, TypeError):
                text = repr(self.builder)
            object.__setattr__(self, "identity", text)

    def __hash__(self) -> int:
        return hash((self.name, self.identity, self.params.size))

    def __eq__(self, other: object) -> bool:
        return isinstance(other, SymbolicReward) and (self.name, self.identity, self.params.size) == (
            other.name,
            other.identity,
            other.params.size,
        )

    @property
    def key(self) -> tuple[str, str, int]:
        """What the generated code depends on (not the parameter values)."""
        return (self.name, self.identity, int(self.params.size))


def _tracking(y: Any, a: Any, y_next: Any, p: Any, c: Any) -> Any:
    """−‖e_pos‖² − η ‖e_vel ∘ h(e_pos)‖², h = exp(−e_pos²/σ²), e = y_next − s̃ (eqs. 2–3); p = [η, 1/σ² (q), s̃ (2q)]."""
    import sympy as sp

    q = (len(p) - 1) // 3
    e = [y_next[i] - p[1 + q + i] for i in range(2 * q)]
    total = 0
    for j in range(q):
        pos, vel = e[q + j], e[j]
        total += -(pos**2) - p[0] * (vel * sp.exp(-(pos**2) * p[1 + j])) ** 2
    return total


def tracking_reward(eta: float, inv_sigma2: Sequence[float], target: Sequence[float]) -> SymbolicReward:
    """The tracking reward of eqs. (2)–(3) on e = y_{k+1} − s̃, with y = [velocities (q), positions (q)].

    :param eta: η ≥ 0.
    :param inv_sigma2: 1/σ², q positive numbers (``TrackingReward.inv_sigma2``).
    :param target: s̃, 2q entries.
    """
    inv_sigma2, target = np.asarray(inv_sigma2, dtype=np.float64), np.asarray(target, dtype=np.float64)
    if target.shape != (2 * inv_sigma2.size,):
        raise ValueError(f"target must have 2 x {inv_sigma2.size} entries, got {target.shape}")
    params = np.concatenate([[float(eta)], inv_sigma2, target])
    return SymbolicReward("tracking", _tracking, params, identity="tracking-v1")


@dataclass(frozen=True)
class _WithoutParameters:
    """``(y, a, y_next, p, c) -> fn(y, a, y_next)`` (picklable when ``fn`` is a module-level function)."""

    fn: Callable[[Any, Any, Any], Any]

    def __call__(self, y: Any, a: Any, y_next: Any, p: Any, c: Any) -> Any:
        return self.fn(y, a, y_next)


def user_reward(name: str, fn: Callable[[Any, Any, Any], Any]) -> SymbolicReward:
    """A user's exact reward ``fn(y, a, y_next) -> sympy expression`` (no parameters).

    :param name: identifier.
    :param fn: the reward in sympy terms (``sympy`` functions such as ``sympy.atan2`` allowed).
    """
    try:
        identity = inspect.getsource(fn)
    except (OSError, TypeError):
        identity = repr(fn)
    return SymbolicReward(name, _WithoutParameters(fn), identity=identity)


def pendulum_reward(y: Any, a: Any, y_next: Any) -> Any:
    """Pendulum-v1's reward −(θ² + 0.1 θ̇² + 0.001 u²) on the state before the step, θ = atan2(sin θ, cos θ).

    :param y: [cos θ, sin θ, θ̇] before the step.
    :param a: [u] (within the env's bounds, so the env's clip does nothing).
    :param y_next: unused.
    """
    import sympy as sp

    return -(sp.atan2(y[1], y[0]) ** 2 + 0.1 * y[2] ** 2 + 0.001 * a[0] ** 2)


@dataclass(frozen=True)
class SymbolicTermination:
    """A condition on the reported state that ends an episode, as the env's ``terminated`` does: the twin's
    episodes stop after the step whose state meets it, so the cost J_a sums the rewards before it.

    :param name: identifier.
    :param fn: ``fn(y) -> sympy boolean`` of the state entries ``y[i]`` (e.g. ``sympy.Abs(y[1]) > 0.2``);
        relational operators, ``sympy.Or``/``And`` and ``sympy`` functions allowed.
    """

    name: str
    fn: Callable[[Any], Any]

    def expression(self) -> Any:
        """The condition as a sympy boolean of the state ``y`` (an ``IndexedBase``)."""
        import sympy as sp

        return sp.sympify(self.fn(sp.IndexedBase("y")))


def inverted_pendulum_terminated(y: Any) -> Any:
    """InvertedPendulum-v5's termination: the pole's angle beyond 0.2 rad (observation [x, θ, ẋ, θ̇]).

    :param y: the reported state.
    """
    import sympy as sp

    return sp.Abs(y[1]) > 0.2


def monomials(n_vars: int, degree: int, constant: bool = False) -> tuple[tuple[int, ...], ...]:
    """All monomials of ``n_vars`` variables with total degree 1..``degree`` (and the constant if asked),
    graded and in lexicographic order within a degree.

    :param n_vars: number of variables.
    :param degree: highest total degree (≥ 1).
    :param constant: include the constant monomial (all exponents 0) first.
    """
    if int(degree) != degree or degree < 1 or n_vars < 1:
        raise ValueError(f"need n_vars >= 1 and an integer degree >= 1, got {n_vars}, {degree}")
    out: list[tuple[int, ...]] = [(0,) * n_vars] if constant else []
    for total in range(1, int(degree) + 1):
        for combo in itertools.combinations_with_replacement(range(n_vars), total):
            mono = [0] * n_vars
            for var in combo:
                mono[var] += 1
            out.append(tuple(mono))
    return tuple(sorted(set(out), key=lambda m: (sum(m), [-p for p in m])))


def monomial_features(z: np.ndarray, exponents: np.ndarray) -> np.ndarray:
    """ψ_j(z) = Π_v z_v^{p_jv} for rows of samples: (n, n_vars) and (n_features, n_vars) → (n, n_features).

    :param z: the (scaled) variables, one row per sample.
    :param exponents: one row of powers per monomial.
    """
    return np.prod(z[:, None, :] ** np.asarray(exponents)[None, :, :], axis=2)


class PolynomialReward:
    """r ≈ Σ_j p_j ψ_j(ŷ_k, â_k, ŷ_{k+1}): a least-squares model of the observed rewards.

    The variables are scaled by the twin's state and action scales (ŷ = y / y_ref, â = a / a_ref) so that
    the fit is well conditioned; ψ_j are :func:`monomials` of degree ≤ ``degree`` with the constant.

    :param state_scale: y_ref, one positive number per state entry.
    :param action_scale: a_ref, one per action entry.
    :param degree: D.
    :param ridge: Tikhonov weight of the fit (relative to the mean squared feature) on every coefficient but
        the constant's: an intercept shrunk towards 0 would bias every prediction by a share of the mean
        reward (InvertedPendulum-v5's +1 per step, fitted with the generic ridge 1: 0.02 per step).
    """

    def __init__(
        self,
        state_scale: Sequence[float],
        action_scale: Sequence[float],
        degree: int = 2,
        ridge: float = 1e-10,
    ) -> None:
        self.state_scale = np.asarray(state_scale, dtype=np.float64)
        self.action_scale = np.asarray(action_scale, dtype=np.float64)
        if np.any(self.state_scale <= 0) or np.any(self.action_scale <= 0):
            raise ValueError("reward model scales must be positive")
        if not (is_real(ridge) and ridge >= 0):
            raise ValueError(f"the reward model's ridge must be a finite number >= 0, got {ridge!r}")
        self.degree, self.ridge = int(degree), float(ridge)
        n_s, n_a = self.state_scale.size, self.action_scale.size
        self.exponents = np.array(monomials(2 * n_s + n_a, self.degree, constant=True), dtype=np.int64)
        self.reward = SymbolicReward(
            f"polynomial_{n_s}_{n_a}_{self.degree}",
            self._builder,
            np.zeros(len(self.exponents)),
            identity=f"polynomial-v1 {n_s} {n_a} {self.degree}",
        )

    def _builder(self, y: Any, a: Any, y_next: Any, p: Any, c: Any) -> Any:
        n_s, n_a = self.state_scale.size, self.action_scale.size
        scaled = [y[i] * (1.0 / p[-(2 * n_s + n_a) + i]) for i in range(n_s)]
        scaled += [a[k] * (1.0 / p[-(n_s + n_a) + k]) for k in range(n_a)]
        scaled += [y_next[i] * (1.0 / p[-n_s + i]) for i in range(n_s)]
        total = 0
        for j, mono in enumerate(self.exponents):
            term = p[j]
            for var, power in zip(scaled, mono, strict=True):
                term = term * var ** int(power)
            total += term
        return total

    def features(self, y: np.ndarray, a: np.ndarray, y_next: np.ndarray) -> np.ndarray:
        """ψ(ŷ, â, ŷ') for rows of samples, shape (n, n_features).

        :param y: states before the steps (n, n_s).
        :param a: actions (n, n_a).
        :param y_next: states after the steps (n, n_s).
        """
        z = np.concatenate([y / self.state_scale, a / self.action_scale, y_next / self.state_scale], axis=1)
        return monomial_features(z, self.exponents)

    def fit(self, y: np.ndarray, a: np.ndarray, y_next: np.ndarray, rewards: np.ndarray) -> SymbolicReward:
        """Least-squares fit to observed rewards; returns the reward with the fitted parameters.

        :param y: states before the steps (n, n_s).
        :param a: actions (n, n_a).
        :param y_next: states after the steps (n, n_s).
        :param rewards: observed r (n,).
        """
        phi = self.features(y, a, y_next)
        gram = phi.T @ phi
        lam = self.ridge * max(float(np.trace(gram)) / max(len(gram), 1), 1e-12)
        penalty = np.ones(len(gram))
        penalty[0] = 0.0  # the constant monomial, first (monomials(constant=True)): an unpenalised intercept
        coef = np.linalg.solve(gram + lam * np.diag(penalty), phi.T @ np.asarray(rewards, dtype=np.float64))
        return self.with_coefficients(coef)

    def with_coefficients(self, coef: np.ndarray) -> SymbolicReward:
        """The reward with these coefficients (and the scales appended to its parameter vector).

        :param coef: one coefficient per feature.
        """
        params = np.concatenate([coef, self.state_scale, self.action_scale, self.state_scale])
        return SymbolicReward(self.reward.name, self._builder, params, identity=self.reward.identity)

    def initial(self) -> SymbolicReward:
        """The unfitted reward (all coefficients 0)."""
        return self.with_coefficients(np.zeros(len(self.exponents)))
