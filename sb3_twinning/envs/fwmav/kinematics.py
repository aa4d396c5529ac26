"""Wing kinematics within one flapping cycle (paper eqs. 4–5) and the wing-attached directions.

Geometry (right wing; the left wing is its mirror image through the x_b–z_b plane):

- Stroke plane: the body x_b–y_b plane rotated about y_b so that β > 0 tilts the mean lift
  forward: x_s = (cos β, 0, sin β), z_s = (−sin β, 0, cos β) in body axes (z_s points "down"
  out of the stroke plane, the hover lift is along −z_s).
- Flapping: φ rotates the span about z_s; φ > 0 sweeps the wing forward (towards x_s), so
  A_off > 0 moves the mean stroke, and the centre of pressure, ahead of the body centre.
  Span direction e_r = cos φ y_s + sin φ x_s, sweep direction e_φ = ∂e_r/∂φ.
- Pitching: at α = 0 the chord is normal to the stroke plane (the wing is broadside to its
  sweep at stroke reversal); the chord normal is n = cos α e_φ − sin α z_s. With
  φ = A_φ cos ωt (so φ̇ = −A_φ ω sin ωt) and α = A_α sin ωt this sign makes both half-strokes
  lift the drone (tests/test_env_physics.py checks it against the opposite sign).
"""

from __future__ import annotations

import math

from numba.extending import register_jitable


@register_jitable
def flapping_angles(
    t: float, omega: float, amp_phi: float, offset: float, amp_alpha: float
) -> tuple[float, float, float]:
    """φ(t), φ̇(t) and α(t) of eqs. (4)–(5), t measured from the start of the cycle.

    :param t: time since the cycle started [s].
    :param omega: 2π f_c [rad/s].
    :param amp_phi: A_φ [rad].
    :param offset: A_off [rad].
    :param amp_alpha: A_α [rad].
    :return: (φ, φ̇, α).
    """
    s, c = math.sin(omega * t), math.cos(omega * t)
    return amp_phi * c + offset, -amp_phi * omega * s, amp_alpha * s


@register_jitable
def wing_axes(phi: float, alpha: float, beta: float) -> tuple[float, ...]:
    """Body-frame unit vectors of the right wing: span e_r, chord normal n and chord ĉ = e_r × n.

    They carry the blade-element velocity (eq. 19) and project the element loads onto the body frame
    (eq. 22); φ, α are those of eqs. (4)–(5). The sweep direction e_φ = −sin φ y_s + cos φ x_s is only
    an intermediate (n is built from it).

    :param phi: flapping angle φ [rad].
    :param alpha: pitching angle α [rad].
    :param beta: stroke-plane angle β [rad].
    :return: (e_r, e_φ, n, ĉ) flattened as 12 numbers (x, y, z of each).
    """
    sb, cb = math.sin(beta), math.cos(beta)
    sp, cp = math.sin(phi), math.cos(phi)
    sa, ca = math.sin(alpha), math.cos(alpha)
    # x_s = (cos β, 0, sin β), y_s = (0, 1, 0), z_s = (−sin β, 0, cos β)
    rx, ry, rz = sp * cb, cp, sp * sb
    sweep_x, sweep_y, sweep_z = cp * cb, -sp, cp * sb
    nx, ny, nz = ca * sweep_x + sa * sb, ca * sweep_y, ca * sweep_z - sa * cb
    chx, chy, chz = ry * nz - rz * ny, rz * nx - rx * nz, rx * ny - ry * nx
    return rx, ry, rz, sweep_x, sweep_y, sweep_z, nx, ny, nz, chx, chy, chz
