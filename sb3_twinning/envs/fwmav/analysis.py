"""Trim and authority analysis of the drone: cycle-averaged loads (eqs. 18–22) with the body at rest."""

from __future__ import annotations

import itertools
import math

import numpy as np
from scipy.optimize import brentq

from sb3_twinning.envs.fwmav.aerodynamics import wing_loads
from sb3_twinning.envs.fwmav.config import FWMAVConfig
from sb3_twinning.envs.fwmav.dynamics import PhysicsParams
from sb3_twinning.envs.fwmav.kinematics import flapping_angles


def mean_loads_at_rest(config: FWMAVConfig, action: np.ndarray, n: int = 400) -> np.ndarray:
    """Cycle-mean (F_x^b, F_z^b, T_y^b) of eqs. (18)–(22) with u = w = q = 0 (midpoint rule in time).

    :param config: drone constants.
    :param action: [A_φ, β, A_off] [rad].
    :param n: time samples per cycle.
    """
    amp, beta, offset = (float(v) for v in action)
    p = PhysicsParams(config)
    omega = 2 * math.pi * config.flap_frequency
    total = np.zeros(3)
    for t in (np.arange(n) + 0.5) / n * config.dt:
        phi, phi_dot, alpha = flapping_angles(t, omega, amp, offset, config.pitch_amplitude)
        total += wing_loads(
            0.0,
            0.0,
            0.0,
            phi,
            phi_dot,
            alpha,
            beta,
            p.radii,
            p.weights,
            0.5 * config.air_density,
            config.lift_slope,
            config.drag_base,
            config.drag_slope,
            config.r2,
            config.cop_shift,
            config.cop_shift_body,
        )
    return total / n


def hover_amplitude(config: FWMAVConfig, tol: float = 1e-6) -> float:
    """A_φ at which the at-rest mean lift equals the weight with β = A_off = 0 (bisection in the bounds).

    This is the trim of the ẇ row of eq. (16) at θ = 0 with the cycle-mean F_z^b of eqs. (18)–(22).

    :param config: drone constants.
    :param tol: bracket width [rad].
    :raises ValueError: if the weight cannot be balanced within the A_φ bounds.
    """
    lo, hi = config.action_low[0], config.action_high[0]
    weight = config.mass * config.gravity

    def lift(amp: float) -> float:
        return -mean_loads_at_rest(config, np.array([amp, 0.0, 0.0]))[1]

    if not lift(lo) <= weight <= lift(hi):
        raise ValueError(
            f"the weight {weight:.4g} N cannot be balanced with A_phi in [{lo:.3f}, {hi:.3f}] rad"
        )
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if lift(mid) > weight else (mid, hi)
    return 0.5 * (lo + hi)


def pitch_authority(config: FWMAVConfig, n: int = 200) -> float:
    """Largest |cycle-mean pitch moment T_y^b| (eqs. 18–22) the actions produce at rest (over the corners
    of the action box, and β = A_off = 0), for a drone without centre-of-pressure shift [N m].

    :param config: drone constants (``cop_shift`` and ``cop_shift_body`` are ignored).
    :param n: time samples per cycle.
    """
    base = config.replace(cop_shift=0.0, cop_shift_body=0.0)
    corners = itertools.product(*zip(base.action_low, base.action_high, strict=True))
    return max(abs(mean_loads_at_rest(base, np.array(c), n)[2]) for c in corners)


def cop_moment_at_hover(config: FWMAVConfig) -> float:
    """Cycle-mean pitch moment T_y^b (eqs. 18–22) of the centre-of-pressure shifts at the hover amplitude
    (β = A_off = 0, body at rest) [N m].

    The chord-normal shift δ = ``cop_shift`` (x_c^w = [δ, R₂, 0]) only adds δ (n × F)_y, whose cycle mean
    is small (≈ +1.9e-6 N m at δ = 3 mm); a body-x shift ``cop_shift_body`` adds ≈ its length × weight.

    :param config: drone constants.
    """
    amp = hover_amplitude(config)
    action = np.array([amp, 0.0, 0.0])
    base = config.replace(cop_shift=0.0, cop_shift_body=0.0)
    return float(mean_loads_at_rest(config, action)[2] - mean_loads_at_rest(base, action)[2])


def pitch_trim_offset(config: FWMAVConfig, tol: float = 1e-10) -> float:
    """A_off (eq. 4) that zeroes the cycle-mean pitch moment T_y^b (eqs. 18–22) at rest, at β = 0 and the
    A_φ of :func:`hover_amplitude`: the trim of the q̇ row of eq. (16) at θ = 0 (Brent's method).

    :param config: drone constants.
    :param tol: absolute tolerance on A_off [rad].
    :raises ValueError: if no A_off within the bounds trims the moment.
    """
    amp = hover_amplitude(config)
    lo, hi = config.action_low[2], config.action_high[2]

    def moment(offset: float) -> float:
        return float(mean_loads_at_rest(config, np.array([amp, 0.0, offset]))[2])

    if moment(lo) * moment(hi) > 0:
        raise ValueError(
            f"the pitch moment cannot be trimmed with A_off in [{lo:.4f}, {hi:.4f}] rad "
            f"(T_y = {moment(lo):.3g} / {moment(hi):.3g} N m at the bounds)"
        )
    return float(brentq(moment, lo, hi, xtol=tol))
