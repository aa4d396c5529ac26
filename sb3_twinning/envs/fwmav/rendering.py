"""``render_mode="rgb_array"`` drawing of FWMAV-v0: the path so far and a close-up of the drone."""

from __future__ import annotations

import math

import numpy as np

from sb3_twinning.envs.fwmav.config import FWMAVConfig
from sb3_twinning.envs.fwmav.frames import inertial_velocity
from sb3_twinning.envs.fwmav.kinematics import wing_axes


def render_drone(
    config: FWMAVConfig, body_state: np.ndarray, action: np.ndarray, path: np.ndarray
) -> np.ndarray:
    """Draw the side view.

    :param config: drone constants (geometry).
    :param body_state: s^b = [u, w, q, x, z, θ] at the end of the current cycle.
    :param action: the last applied [A_φ, β, A_off] (sets the stroke plane and the wing phase).
    :param path: (n, 3) cycle-averaged [x, z, θ] visited so far.
    :return: an RGB image, uint8, shape (H, W, 3).
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 4), dpi=80)
    canvas = FigureCanvasAgg(fig)
    ax_path, ax_drone = fig.subplots(1, 2)
    x, z, theta = float(body_state[3]), float(body_state[4]), float(body_state[5])
    # inertial_velocity rotates body-frame points (x_b forward, z_b down) into the side view (z up).
    sin_th, cos_th = math.sin(theta), math.cos(theta)
    target = config.target
    ax_path.plot(path[:, 0], path[:, 1], "-o", ms=2, color="tab:blue", label="path (cycle-averaged)")
    ax_path.plot([target[3]], [target[4]], "r*", ms=12, label="target")
    hx, hz = inertial_velocity(np.array([0.1]), np.array([0.0]), sin_th, cos_th)
    ax_path.annotate("", xy=(x + hx[0], z + hz[0]), xytext=(x, z), arrowprops={"arrowstyle": "->"})
    ax_path.set(xlabel="x [m]", ylabel="z [m]", title="FWMAV-v0", aspect="equal")
    ax_path.set_xlim(min(-0.6, path[:, 0].min() - 0.1), max(0.6, path[:, 0].max() + 0.1))
    ax_path.set_ylim(min(-0.2, path[:, 1].min() - 0.1), max(1.3, path[:, 1].max() + 0.1))
    ax_path.legend(loc="lower right", fontsize=7)

    # Close-up in centimetres, centred on the body.
    amp_phi, beta, offset = (float(v) for v in action)
    phi = amp_phi + offset  # wing position at the cycle boundary (stroke reversal)
    rx, ry, rz, *_ = wing_axes(phi, 0.0, beta)
    ang = np.linspace(0, 2 * np.pi, 60)
    ax_drone.fill(100 * config.body_radius * np.cos(ang), 100 * config.body_radius * np.sin(ang), color="0.6")
    span = config.root_offset + config.wing_span
    plane_x, plane_z = inertial_velocity(
        np.array([-span, span]) * math.cos(beta), np.array([-span, span]) * math.sin(beta), sin_th, cos_th
    )
    ax_drone.plot(100 * plane_x, 100 * plane_z, "--", color="0.4", label="stroke plane")
    radii = np.array([config.root_offset, span])
    wx, wz = inertial_velocity(radii * rx, radii * rz, sin_th, cos_th)
    ax_drone.plot(100 * wx, 100 * wz, "-", lw=4, color="tab:orange", label="wing (projected)")
    nose_x, nose_z = inertial_velocity(np.array([0.0, 1.5 * config.body_radius]), np.zeros(2), sin_th, cos_th)
    ax_drone.plot(100 * nose_x, 100 * nose_z, "k-", lw=2, label="x_b (nose)")
    lim = 100 * span * 1.1
    ax_drone.set(
        xlim=(-lim, lim),
        ylim=(-lim, lim),
        aspect="equal",
        xlabel="[cm]",
        title=f"θ = {math.degrees(theta):.1f}°",
    )
    ax_drone.legend(loc="lower right", fontsize=7)
    fig.tight_layout()
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()
