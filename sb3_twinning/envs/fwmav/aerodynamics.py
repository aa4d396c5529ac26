"""Quasi-steady blade-element aerodynamics of the two wings (paper eqs. 18–22; choices in ``docs/env.md``).

Only the translational (leading-edge-vortex) quasi-steady term is kept. For every blade
element at distance r from the body centre, the velocity relative to (still) air is

    v = v_b + ω_b × (r e_r) + r φ̇ e_φ,      v_b = (u, 0, w), ω_b = (0, q, 0)    (eq. 19)

Its spanwise part is dropped; in the chord plane v⊥ = v_n n + v_c ĉ, U = ‖v⊥‖, and the effective
angle of attack α_e satisfies sin α_e = |v_n| / U. With C_L = a sin 2α_e and
C_D = b + c (1 − cos 2α_e) (eqs. 20–21), drag along −v⊥ and lift perpendicular to v⊥ on the side
of the chord normal that opposes the motion, the element force is the sign-free expression

    dF = −½ ρ c(r) dr [ (b U + 2c v_n²/U) v⊥ + 2a (v_n v_c / U) (v_c n − v_n ĉ) ],

which reduces to a pure normal force −ρ c dr c v_n U n when a = c and b = 0 (a flat plate). The
span integral (eq. 18) uses Gauss–Legendre nodes in ψ with r' = R sin ψ, which removes the square
root of the semi-elliptical chord c(r') = (4c̄/π)√(1 − (r'/R)²). Each wing's pitch moment is its
total force applied at its centre of pressure x_c^w = [δ, R₂, 0] of the wing frame (§4.1, after eq. 22),
i.e. R₂ e_r + δ n in body axes: δ = ``cop_shift`` moves it along the chord normal n = x^w and turns with
φ and α (paper case 3); ``cop_shift_body`` optionally adds a fixed shift along x_b.
"""

from __future__ import annotations

import math

import numpy as np
from numba.extending import register_jitable

from sb3_twinning.envs.fwmav.kinematics import wing_axes


def blade_elements(
    wing_span: float, root_offset: float, mean_chord: float, n: int
) -> tuple[np.ndarray, np.ndarray]:
    """Radii r and weights c(r') dr' of the span quadrature (eq. 18).

    :param wing_span: R [m].
    :param root_offset: ΔR [m].
    :param mean_chord: c̄ [m].
    :param n: number of Gauss–Legendre nodes.
    :return: (radii from the body centre [m], chord × length weights [m²]); the weights sum to c̄ R.
    """
    x, w = np.polynomial.legendre.leggauss(n)
    psi = 0.25 * np.pi * (x + 1.0)  # ψ ∈ [0, π/2]
    dpsi = 0.25 * np.pi * w
    r_prime = wing_span * np.sin(psi)
    chord = 4.0 * mean_chord / np.pi * np.cos(psi)
    weights = chord * wing_span * np.cos(psi) * dpsi
    return root_offset + r_prime, weights


@register_jitable
def element_force(
    vn: float, vc: float, lift_slope: float, drag_base: float, drag_slope: float
) -> tuple[float, float]:
    """Chord-plane force of one blade element divided by ½ ρ c dr, eqs. (18), (20), (21).

    :func:`wing_loads` projects it onto the body frame (eq. 22).

    :param vn: velocity component along the chord normal n [m/s].
    :param vc: velocity component along the chord ĉ [m/s].
    :param lift_slope: a.
    :param drag_base: b.
    :param drag_slope: c.
    :return: force components (along n, along ĉ); zero at zero speed.
    """
    speed = math.sqrt(vn * vn + vc * vc)
    if speed < 1e-12:
        return 0.0, 0.0
    drag = drag_base * speed + 2.0 * drag_slope * vn * vn / speed  # U C_D(α_e), drag along −v⊥
    lift = 2.0 * lift_slope * vn * vc / speed  # ±U C_L(α_e), lift ⟂ v⊥
    return -(drag * vn + lift * vc), -(drag * vc - lift * vn)


@register_jitable
def wing_loads(
    u: float,
    w: float,
    q: float,
    phi: float,
    phi_dot: float,
    alpha: float,
    beta: float,
    radii: np.ndarray,
    weights: np.ndarray,
    half_rho: float,
    lift_slope: float,
    drag_base: float,
    drag_slope: float,
    r2: float,
    cop_shift: float,
    cop_shift_body: float = 0.0,
) -> tuple[float, float, float]:
    """Longitudinal aerodynamic loads (F_x^b, F_z^b, T_y^b) of both wings (eqs. 18–22 and the moment).

    :param u: body velocity along x_b [m/s].
    :param w: body velocity along z_b (down) [m/s].
    :param q: pitch rate [rad/s].
    :param phi: flapping angle φ [rad].
    :param phi_dot: φ̇ [rad/s].
    :param alpha: wing pitching angle α [rad].
    :param beta: stroke-plane angle β [rad].
    :param radii: blade-element radii from the body centre [m].
    :param weights: c(r') dr' per element [m²].
    :param half_rho: ρ / 2 [kg/m³].
    :param lift_slope: a.
    :param drag_base: b.
    :param drag_slope: c.
    :param r2: R₂, spanwise position of the centre of pressure [m].
    :param cop_shift: δ, centre-of-pressure shift along the chord normal x^w (wing frame) [m].
    :param cop_shift_body: extra centre-of-pressure shift along x_b (body frame) [m].
    :return: forces [N] and pitch moment [N m] on the body, both wings together.
    """
    rx, ry, rz, sweep_x, sweep_y, sweep_z, nx, ny, nz, cx, cy, cz = wing_axes(phi, alpha, beta)
    force_x = 0.0
    force_z = 0.0
    for i in range(radii.shape[0]):
        r = radii[i]
        vx = u + q * r * rz + r * phi_dot * sweep_x  # eq. (19)
        vy = r * phi_dot * sweep_y
        vz = w - q * r * rx + r * phi_dot * sweep_z
        vn = vx * nx + vy * ny + vz * nz
        vc = vx * cx + vy * cy + vz * cz
        f_n, f_c = element_force(vn, vc, lift_slope, drag_base, drag_slope)
        scale = half_rho * weights[i]
        force_x += scale * (f_n * nx + f_c * cx)
        force_z += scale * (f_n * nz + f_c * cz)
    # x_c^b = R^b_y(−β) R^p_z(−φ) R^w_y(−α) [δ, R₂, 0] = R₂ e_r + δ n, plus the body shift along x_b;
    # T_y = (x_c × F)_y = x_c,z F_x − x_c,x F_z. The mirrored left wing (y → −y) gives the same T_y.
    moment = (r2 * rz + cop_shift * nz) * force_x - (r2 * rx + cop_shift * nx + cop_shift_body) * force_z
    return 2.0 * force_x, 2.0 * force_z, 2.0 * moment
