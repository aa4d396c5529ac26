"""Frames and the inertial/gravitational terms g2 shared by the real environment and the twin.

Body frame (paper eq. 16): x_b forward, y_b to the right wing, z_b down; pitch θ positive nose-up
(a positive rotation about y_b). Inertial frame: x_I forward, z_I **up** (so the target height is
+1 m). Body velocities are u (along x_b), w (along z_b, down) and q = θ̇.

Every function here is plain arithmetic on its arguments, so the same code runs on floats inside the
numba kernels of the environment (``register_jitable``), on numpy arrays in the twin, and on sympy
symbols when the twin derives its Jacobians: one implementation of g2 for env and twin.
"""

from __future__ import annotations

from typing import Any

from numba.extending import register_jitable

#: Order of the reported state and of the observation e_k: [ẋ, ż, θ̇, x, z, θ] (z up).
STATE_NAMES = ("xdot", "zdot", "thetadot", "x", "z", "theta")
#: Order of the integrated (body-velocity) state s^b: [u, w, q, x, z, θ].
BODY_STATE_NAMES = ("u", "w", "q", "x", "z", "theta")


@register_jitable
def inertial_velocity(u: Any, w: Any, sin_th: Any, cos_th: Any) -> tuple[Any, Any]:
    """Body velocities (u, w) to inertial velocities (ẋ, ż) with z up, the kinematic rows of g2 (eqs. 16–17).

    ẋ = u cos θ + w sin θ,  ż = u sin θ − w cos θ (frames as in ``docs/env.md``, Conventions). The same
    rotation maps any body-frame vector (x_b forward, z_b down) to the inertial side view.

    :param u: velocity along x_b.
    :param w: velocity along z_b (down).
    :param sin_th: sin θ.
    :param cos_th: cos θ.
    """
    return u * cos_th + w * sin_th, u * sin_th - w * cos_th


@register_jitable
def body_velocity(xdot: Any, zdot: Any, sin_th: Any, cos_th: Any) -> tuple[Any, Any]:
    """Inverse of :func:`inertial_velocity` (eqs. 16–17): (ẋ, ż) with z up to body velocities (u, w).

    :param xdot: inertial horizontal velocity.
    :param zdot: inertial vertical velocity (up).
    :param sin_th: sin θ.
    :param cos_th: cos θ.
    """
    return xdot * cos_th + zdot * sin_th, xdot * sin_th - zdot * cos_th


@register_jitable
def g2(u: Any, w: Any, q: Any, sin_th: Any, cos_th: Any, gravity: Any) -> tuple[Any, ...]:
    """Gravity, Coriolis and kinematic terms g2(s^b) of eq. (17) for s^b = [u, w, q, x, z, θ].

    From eq. (16): u̇ ∋ −g sin θ − q w, ẇ ∋ g cos θ + q u, q̇ ∋ 0; kinematics ẋ, ż (z up) from
    :func:`inertial_velocity` and θ̇ = q. The aerodynamic part g1 (or the twin's closure ḡ1) adds
    F_x/m, F_z/m and T_y/I to the first three rows.

    :param u: body velocity along x_b.
    :param w: body velocity along z_b (down).
    :param q: pitch rate θ̇.
    :param sin_th: sin θ.
    :param cos_th: cos θ.
    :param gravity: g.
    :return: the six rows of g2 as a tuple.
    """
    xdot, zdot = inertial_velocity(u, w, sin_th, cos_th)
    return (-gravity * sin_th - q * w, gravity * cos_th + q * u, 0.0 * q, xdot, zdot, q)
