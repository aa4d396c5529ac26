"""The drone's NLTI digital twin (paper §4.2): the polynomial twin configured with M1–M5 and g2.

State equation (eq. 23): ds̄^b/dt = ḡ1(s̄^b, a; w_p) + g2(s̄^b) on s^b = [u, w, q, x, z, θ]. The known
terms are the env's own g2 (:func:`~sb3_twinning.envs.fwmav.frames.g2`, one implementation for env and
twin), the closure ḡ1 (eq. 25) accelerates u̇, ẇ, q̇ with the monomials of a model set
(:mod:`~sb3_twinning.envs.fwmav.closure`) in the scaled variables â = a / a_ref, v̂ = [u/U, w/U, q/Q],
and the twin reports Y(s^b) = [ẋ, ż, q, x, z, θ] (z up) like ``FWMAV-v0``, cycle-averaged.

The kernel constants are c = [g, 1/a_ref (3), 1/U, 1/U, 1/Q, o (3)]
(:meth:`~sb3_twinning.envs.fwmav.closure.FeatureScaling.kernel_constants`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sb3_twinning.common.reward import TrackingReward
from sb3_twinning.envs.fwmav.closure import ClosureModel, FeatureScaling, get_model
from sb3_twinning.envs.fwmav.config import FWMAVConfig
from sb3_twinning.envs.fwmav.frames import body_velocity, g2, inertial_velocity
from sb3_twinning.twins.polynomial import PolynomialTwin
from sb3_twinning.twins.system import PolynomialSystem


def _closure_variables(s: Any, a: Any, c: Any) -> list[Any]:
    """The scaled variables of eq. (25), â = a ∘ (1/a_ref), v̂ = [u/U, w/U, q/Q] (``closure.VARIABLES``)."""
    return [a[k] * c[1 + k] for k in range(3)] + [s[k] * c[4 + k] for k in range(3)]


def _output_scale(c: Any, i: int) -> Any:
    """o_i of eq. (25), the acceleration of one unit of Σ_j W_ij φ_j (u̇, ẇ: g; q̇: m g R₂ / I)."""
    return c[7 + i]


def _known_terms(s: Any, c: Any) -> tuple[Any, ...]:
    """g2(s^b) of eqs. (17) and (23) with g = c[0]."""
    import sympy as sp

    return g2(s[0], s[1], s[2], sp.sin(s[5]), sp.cos(s[5]), c[0])


def _observation(s: Any) -> tuple[Any, ...]:
    """Y(s^b) = [ẋ, ż, q, x, z, θ] with z up, the state whose cycle average (eq. 1) the twin reports."""
    import sympy as sp

    xdot, zdot = inertial_velocity(s[0], s[1], sp.sin(s[5]), sp.cos(s[5]))
    return (xdot, zdot, s[2], s[3], s[4], s[5])


def body_states(reported: np.ndarray) -> np.ndarray:
    """Reported states [ẋ, ż, θ̇, x, z, θ] (n, 6) to s^b = [u, w, q, x, z, θ] (the inverse of Y).

    :param reported: states in the reported order, shape (n, 6).
    """
    out = np.array(reported, dtype=np.float64, order="C")
    sin_th, cos_th = np.sin(out[:, 5]), np.cos(out[:, 5])
    out[:, 0], out[:, 1] = body_velocity(out[:, 0].copy(), out[:, 1].copy(), sin_th, cos_th)
    return out


#: The drone's structure: known g2, closure on rows u̇, ẇ, q̇, observation Y.
FWMAV_SYSTEM = PolynomialSystem(
    name="fwmav",
    state_dim=6,
    action_dim=3,
    n_constants=10,
    closure_rows=(0, 1, 2),
    variables=_closure_variables,
    output_scale=_output_scale,
    known_terms=_known_terms,
    observation=_observation,
    internal_state=body_states,
    source_modules=("sb3_twinning.envs.fwmav.twin", "sb3_twinning.envs.fwmav.frames"),
)


class FWMAVTwin(PolynomialTwin):
    """NLTI surrogate of the drone (paper §4.2): :class:`PolynomialTwin` on :data:`FWMAV_SYSTEM`.

    :param model: closure model set ``"M1"`` … ``"M5"`` (default M3, the paper's choice) or a ClosureModel.
    :param config: the drone's constants (gravity, Δt, N_c, bounds, target, reward); default FWMAVConfig().
    :param scaling: feature scaling; default :meth:`FeatureScaling.from_config`.
    :param max_abs_state: a state entry beyond this magnitude marks a rollout as diverged
        (default ``config.max_abs_state``).
    :param kwargs: :class:`~sb3_twinning.twins.polynomial.PolynomialTwin` options (``weights``,
        ``init_scale``, ``seed``, ``substeps``, ``alpha_p``, ``lr``, ``policy_lr``, ``initial_state``,
        ``state_weights``).
    """

    def __init__(
        self,
        model: str | ClosureModel = "M3",
        config: FWMAVConfig | None = None,
        *,
        scaling: FeatureScaling | None = None,
        max_abs_state: float | None = None,
        **kwargs: Any,
    ) -> None:
        self.config = config if config is not None else FWMAVConfig()
        self.scaling = scaling if scaling is not None else FeatureScaling.from_config(self.config)
        super().__init__(
            FWMAV_SYSTEM,
            get_model(model),
            self.scaling.kernel_constants(self.config.gravity),
            dt=self.config.dt,
            horizon=self.config.n_cycles,
            target=np.array(self.config.target, dtype=np.float64),
            reward=TrackingReward(self.config.reward_eta, self.config.reward_sigma),
            max_abs_state=self.config.max_abs_state if max_abs_state is None else max_abs_state,
            **kwargs,
        )
