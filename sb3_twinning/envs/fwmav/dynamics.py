"""NLTV flight dynamics of the drone (paper eqs. 16–17) and their fixed-step RK4 integration.

The integrated state is s^b = [u, w, q, x, z, θ] (body velocities, inertial position with z up, pitch);
it is augmented with the running integrals of the reported state [ẋ, ż, θ̇, x, z, θ], so the
cycle average of eq. (1) is integrated to the same (fourth) order as the motion itself.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from sb3_twinning.envs.fwmav.aerodynamics import blade_elements, wing_loads
from sb3_twinning.envs.fwmav.config import FWMAVConfig
from sb3_twinning.envs.fwmav.frames import g2, inertial_velocity
from sb3_twinning.envs.fwmav.kinematics import flapping_angles

# Index of each entry of the packed parameter vector passed to the numba kernels (see PhysicsParams).
(
    P_MASS,  # m_b · mass_scale [kg]
    P_PITCH_INERTIA,  # I_b [kg m²]
    P_GRAVITY,  # g [m/s²]
    P_HALF_AIR_DENSITY,  # ρ / 2 [kg/m³]
    P_LIFT_SLOPE,  # a of C_L (eq. 20)
    P_DRAG_BASE,  # b of C_D (eq. 21)
    P_DRAG_SLOPE,  # c of C_D (eq. 21)
    P_R2,  # R₂, spanwise centre of pressure [m]
    P_COP_SHIFT,  # δ, centre-of-pressure shift along the chord normal x^w [m]
    P_COP_SHIFT_BODY,  # centre-of-pressure shift along x_b [m]
    P_OMEGA,  # ω = 2π f_c [rad/s] (eqs. 4–5)
    P_PITCH_AMPLITUDE,  # A_α [rad] (eq. 5)
    P_DT,  # Δt = 1 / f_c [s]
) = range(13)


class PhysicsParams:
    """A config packed for the numba kernels: parameter vector and blade-element quadrature.

    :param config: the drone's constants.
    """

    def __init__(self, config: FWMAVConfig) -> None:
        self.config = config
        self.vector = np.array(
            [
                config.mass,
                config.pitch_inertia,
                config.gravity,
                0.5 * config.air_density,
                config.lift_slope,
                config.drag_base,
                config.drag_slope,
                config.r2,
                config.cop_shift,
                config.cop_shift_body,
                2.0 * math.pi * config.flap_frequency,
                config.pitch_amplitude,
                config.dt,
            ]
        )
        self.radii, self.weights = blade_elements(
            config.wing_span, config.root_offset, config.mean_chord, config.n_blade
        )


@njit(cache=True)
def body_rhs(
    y: np.ndarray, t: float, action: np.ndarray, p: np.ndarray, radii: np.ndarray, weights: np.ndarray
) -> np.ndarray:
    """ds/dt = g1(s^b, a, t) + g2(s^b) (eqs. 16–17) with the augmented cycle integrals of eq. (1).

    g1 is F_x^b/m, F_z^b/m, T_y^b/I_b of the wing loads (eqs. 18–22) at the flapping angles of eqs. (4)–(5).

    :param y: [u, w, q, x, z, θ, ∫ẋ, ∫ż, ∫θ̇, ∫x, ∫z, ∫θ] (12 entries).
    :param t: time since the start of the cycle [s].
    :param action: [A_φ, β, A_off] [rad].
    :param p: packed parameters (see :class:`PhysicsParams`).
    :param radii: blade-element radii [m].
    :param weights: blade-element c dr [m²].
    """
    u, w, q, x, z, th = y[0], y[1], y[2], y[3], y[4], y[5]
    phi, phi_dot, alpha = flapping_angles(t, p[P_OMEGA], action[0], action[2], p[P_PITCH_AMPLITUDE])
    fx, fz, ty = wing_loads(
        u,
        w,
        q,
        phi,
        phi_dot,
        alpha,
        action[1],
        radii,
        weights,
        p[P_HALF_AIR_DENSITY],
        p[P_LIFT_SLOPE],
        p[P_DRAG_BASE],
        p[P_DRAG_SLOPE],
        p[P_R2],
        p[P_COP_SHIFT],
        p[P_COP_SHIFT_BODY],
    )
    sin_th, cos_th = math.sin(th), math.cos(th)
    du, dw, dq, dx, dz, dth = g2(u, w, q, sin_th, cos_th, p[P_GRAVITY])
    out = np.empty(12)
    out[0] = fx / p[P_MASS] + du
    out[1] = fz / p[P_MASS] + dw
    out[2] = ty / p[P_PITCH_INERTIA] + dq
    out[3] = dx
    out[4] = dz
    out[5] = dth
    out[6] = dx
    out[7] = dz
    out[8] = q
    out[9] = x
    out[10] = z
    out[11] = th
    return out


@njit(cache=True)
def reported_state(y: np.ndarray) -> np.ndarray:
    """The reported state s = [ẋ, ż, θ̇, x, z, θ] (z up) that eq. (1) averages, from s^b (eq. 16 kinematics).

    :param y: at least [u, w, q, x, z, θ].
    """
    out = np.empty(6)
    out[0], out[1] = inertial_velocity(y[0], y[1], math.sin(y[5]), math.cos(y[5]))
    out[2] = y[2]
    out[3], out[4], out[5] = y[3], y[4], y[5]
    return out


@njit(cache=True)
def integrate_cycle(
    state: np.ndarray,
    action: np.ndarray,
    p: np.ndarray,
    radii: np.ndarray,
    weights: np.ndarray,
    n_sub: int,
    trace: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """One flapping cycle with ``n_sub`` classical RK4 steps (eq. 17) and its cycle average (eq. 1).

    :param state: s^b at the start of the cycle [u, w, q, x, z, θ].
    :param action: [A_φ, β, A_off] held over the cycle [rad].
    :param p: packed parameters.
    :param radii: blade-element radii.
    :param weights: blade-element weights.
    :param n_sub: RK4 steps per cycle.
    :param trace: (n_sub + 1, 6) array filled with the reported state at every sub-step, or a (0, 6)
        array to skip recording.
    :return: (s^b at the end of the cycle, cycle-averaged reported state s_k).
    """
    y = np.zeros(12)
    y[:6] = state
    h = p[P_DT] / n_sub
    record = trace.shape[0] > 0
    if record:
        trace[0] = reported_state(y)
    for i in range(n_sub):
        t = i * h
        k1 = body_rhs(y, t, action, p, radii, weights)
        k2 = body_rhs(y + 0.5 * h * k1, t + 0.5 * h, action, p, radii, weights)
        k3 = body_rhs(y + 0.5 * h * k2, t + 0.5 * h, action, p, radii, weights)
        k4 = body_rhs(y + h * k3, t + h, action, p, radii, weights)
        y = y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        if record:
            trace[i + 1] = reported_state(y)
    return y[:6].copy(), y[6:] / p[P_DT]


@njit(cache=True, parallel=True)
def integrate_open_loop(
    actions: np.ndarray, p: np.ndarray, radii: np.ndarray, weights: np.ndarray, n_sub: int
) -> tuple[np.ndarray, np.ndarray]:
    """Batched open-loop episodes from rest at the origin (eqs. 17 and 1), parallel over trajectories.

    :param actions: (n, N_c, 3) physical actions.
    :param p: packed parameters.
    :param radii: blade-element radii.
    :param weights: blade-element weights.
    :param n_sub: RK4 steps per cycle.
    :return: (cycle-averaged reported states (n, N_c + 1, 6) with the initial state first,
        end-of-cycle s^b (n, N_c + 1, 6)).
    """
    n, n_cycles = actions.shape[0], actions.shape[1]
    averages = np.zeros((n, n_cycles + 1, 6))
    ends = np.zeros((n, n_cycles + 1, 6))
    no_trace = np.zeros((0, 6))
    for j in prange(n):
        state = np.zeros(6)
        for k in range(n_cycles):
            state, avg = integrate_cycle(state, actions[j, k], p, radii, weights, n_sub, no_trace)
            averages[j, k + 1] = avg
            ends[j, k + 1] = state
    return averages, ends
