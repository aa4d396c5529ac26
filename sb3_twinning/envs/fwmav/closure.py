"""The drone's closure library, its model sets M1–M5 (paper eq. 25, §4.2; ``docs/twin.md``) and scaling.

The closure ḡ1 (eq. 25) adds cycle-averaged aerodynamic accelerations to the first three rows
(u̇, ẇ, q̇) of the body-frame state equation:

    ḡ1_i(s̄, a; w_p) = o_i Σ_j W_ij φ_j(â, v̂),   i = 0, 1, 2,

with monomial features φ_j of the **scaled** variables â = a / a_ref (actions) and
v̂ = [u/U, w/U, q/Q] (body velocities). The scaling is a pure multiplication (no shift), so every
model set spans exactly the same functions as the authors' unscaled library; it only conditions the
fit (all features are O(1) on the admissible action box). The weights are stored row-major:
``w_p[i * n_features + j] = W_ij`` (:class:`~sb3_twinning.twins.library.ClosureModel`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sb3_twinning.envs.fwmav.config import FWMAVConfig
from sb3_twinning.twins.library import ClosureModel

#: Names of the closure variables, in the order of a monomial's exponent tuple.
VARIABLES = ("A_phi", "beta", "A_off", "u", "w", "q")
#: Rows of the body-frame state equation the closure accelerates: u̇, ẇ, q̇.
OUTPUTS = ("udot", "wdot", "qdot")


def _monomial(**powers: int) -> tuple[int, ...]:
    """Exponent tuple over :data:`VARIABLES` of the monomial with these powers (the others 0)."""
    return tuple(powers.get(name, 0) for name in VARIABLES)


#: Control monomials of the closure (eq. 25), 10 of them: M1 is these alone (30 weights, ``docs/twin.md``).
CONTROL = (
    _monomial(A_phi=1),
    _monomial(beta=1),
    _monomial(A_off=1),
    _monomial(A_phi=2),
    _monomial(beta=2),
    _monomial(A_off=2),
    _monomial(A_phi=1, A_off=1),
    _monomial(A_phi=1, beta=1),
    _monomial(A_off=1, beta=1),
    _monomial(A_phi=1, beta=1, A_off=1),
)
#: Linear state monomials u, w, q.
STATE_LINEAR = (_monomial(u=1), _monomial(w=1), _monomial(q=1))
#: Quadratic state monomials u², w², q², uw, uq, qw.
STATE_QUADRATIC = (
    _monomial(u=2),
    _monomial(w=2),
    _monomial(q=2),
    _monomial(u=1, w=1),
    _monomial(u=1, q=1),
    _monomial(q=1, w=1),
)
#: State–control cross monomials A_φ·(u, w, q), β·(u, w, q), A_off·(u, w, q).
CROSS = tuple(_monomial(**{act: 1, vel: 1}) for act in ("A_phi", "beta", "A_off") for vel in ("u", "w", "q"))

#: The five model sets of paper §4.2/§5.1 as tuples of monomials (parameter counts in ``docs/twin.md``).
MODEL_SETS: dict[str, tuple[tuple[int, ...], ...]] = {
    "M1": CONTROL,
    "M2": CONTROL[:3] + STATE_LINEAR,
    "M3": CONTROL + STATE_LINEAR,
    "M4": CONTROL + STATE_LINEAR + STATE_QUADRATIC,
    "M5": CONTROL + STATE_LINEAR + STATE_QUADRATIC + CROSS,
}


def drone_model(name: str, monomials: tuple[tuple[int, ...], ...]) -> ClosureModel:
    """A closure model over the drone's :data:`VARIABLES` with the three :data:`OUTPUTS`.

    :param name: the model's name.
    :param monomials: exponent tuples over :data:`VARIABLES`.
    """
    return ClosureModel(name, monomials, VARIABLES, len(OUTPUTS))


def get_model(name: str | ClosureModel) -> ClosureModel:
    """The closure model set called ``name`` (M1–M5), or ``name`` itself if it is already a drone model.

    :param name: ``"M1"`` … ``"M5"`` or a :class:`ClosureModel` over :data:`VARIABLES`.
    """
    if isinstance(name, ClosureModel):
        if name.variables != VARIABLES or name.n_outputs != len(OUTPUTS):
            raise ValueError(
                f"a drone closure needs variables {VARIABLES} and {len(OUTPUTS)} outputs, "
                f"got {name.variables} and {name.n_outputs}"
            )
        return name
    if name not in MODEL_SETS:
        raise ValueError(f"unknown closure model {name!r}; allowed: {sorted(MODEL_SETS)}")
    return drone_model(name, MODEL_SETS[name])


@dataclass(frozen=True)
class FeatureScaling:
    """Constant (shift-free) scales of the closure variables and outputs.

    :param action: a_ref = [A_φ, β, A_off] reference magnitudes [rad]; â = a / a_ref.
    :param velocity: [U, U, Q] for û = u/U, ŵ = w/U [m/s] and q̂ = q/Q [rad/s].
    :param output: o = [o_u, o_w, o_q], the acceleration of one unit of W φ [m/s², m/s², rad/s²].
    """

    action: tuple[float, float, float]
    velocity: tuple[float, float, float]
    output: tuple[float, float, float]

    def __post_init__(self) -> None:
        for name in ("action", "velocity", "output"):
            values = tuple(float(v) for v in getattr(self, name))
            if len(values) != 3 or not all(math.isfinite(v) and v > 0 for v in values):
                raise ValueError(f"FeatureScaling.{name} must be 3 finite positive numbers, got {values!r}")
            object.__setattr__(self, name, values)

    @classmethod
    def from_config(cls, config: FWMAVConfig) -> FeatureScaling:
        """Defaults: a_ref = max(|a_min|, |a_max|) per channel (so â ∈ [−1, 1]); U = 2 m/s and Q = 2 rad/s
        (velocity features O(1) on GP flights of up to ~8 m/s); o = [g, g, m g R₂ / I], the pitch
        acceleration of the weight acting at the wings' centre of pressure R₂ (≈ 112 rad/s² by default).

        :param config: the drone whose bounds and gravity set the scales.
        """
        a_ref = tuple(
            max(abs(lo), abs(hi)) for lo, hi in zip(config.action_low, config.action_high, strict=True)
        )
        g = config.gravity if config.gravity > 0 else 9.81
        return cls(a_ref, (2.0, 2.0, 2.0), (g, g, config.mass * g * config.r2 / config.pitch_inertia))

    def kernel_constants(self, gravity: float) -> np.ndarray:
        """c = [g, 1/a_ref (3), 1/U, 1/U, 1/Q, o (3)], the constants vector of the compiled kernels.

        :param gravity: g [m/s²].
        """
        inverse = [1.0 / v for v in self.action + self.velocity]
        return np.array([gravity, *inverse, *self.output], dtype=np.float64)
