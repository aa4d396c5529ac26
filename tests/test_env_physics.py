"""Physics invariants of FWMAV-v0 (paper eqs. 16–22; conventions and measured values in docs/env.md)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.integrate

from sb3_twinning.envs.fwmav.aerodynamics import element_force, wing_loads
from sb3_twinning.envs.fwmav.analysis import (
    cop_moment_at_hover,
    hover_amplitude,
    mean_loads_at_rest,
    pitch_authority,
    pitch_trim_offset,
)
from sb3_twinning.envs.fwmav.config import DEG, FWMAVConfig
from sb3_twinning.envs.fwmav.database import generate_database
from sb3_twinning.envs.fwmav.dynamics import PhysicsParams, integrate_cycle, integrate_open_loop
from sb3_twinning.envs.fwmav.env import FWMAVEnv
from sb3_twinning.envs.fwmav.kinematics import flapping_angles

CFG = FWMAVConfig()


def open_loop(cfg: FWMAVConfig, action, n_cycles: int | None = None):
    """Cycle averages and end-of-cycle body states for a constant action."""
    p = PhysicsParams(cfg)
    actions = np.tile(np.asarray(action, dtype=float), (1, n_cycles or cfg.n_cycles, 1))
    averages, ends = integrate_open_loop(actions, p.vector, p.radii, p.weights, cfg.substeps)
    return averages[0], ends[0]


def test_free_fall_matches_parabola():
    cfg = CFG.replace(air_density=0.0)
    env = FWMAVEnv(config=cfg, record_trajectory=True)
    env.reset(seed=0)
    g, dt = cfg.gravity, cfg.dt
    for k in range(1, cfg.n_cycles + 1):
        _, _, _, _, info = env.step(np.array([70 * DEG, 0.2, 0.0]))
        t = info["trajectory_time"]
        np.testing.assert_allclose(info["trajectory"][:, 4], -0.5 * g * t**2, atol=1e-10)
        np.testing.assert_allclose(info["trajectory"][:, 1], -g * t, atol=1e-10)
        np.testing.assert_allclose(info["trajectory"][:, [0, 2, 3, 5]], 0.0, atol=1e-12)
        # Cycle average of −g t²/2 over [t_{k-1}, t_k] (eq. 1).
        expected = -g * (k**3 - (k - 1) ** 3) * dt**3 / (6 * dt)
        assert info["state"][4] == pytest.approx(expected, abs=1e-10)


def test_lift_upward_and_grows_with_amplitude():
    lifts = [-mean_loads_at_rest(CFG, [a * DEG, 0.0, 0.0])[1] for a in (50, 60, 70, 80, 88)]
    assert lifts[0] > 0
    assert np.all(np.diff(lifts) > 0)


def test_opposite_pitch_sign_pushes_down():
    # The sign convention of α matters: with the opposite sign both half-strokes push the drone down.
    assert -mean_loads_at_rest(CFG.replace(pitch_amplitude=-45 * DEG), [70 * DEG, 0.0, 0.0])[1] < 0


def test_hover_amplitude_is_63_degrees():
    assert hover_amplitude(CFG) / DEG == pytest.approx(63.0, abs=2.0)


def test_climb_at_full_amplitude():
    averages, ends = open_loop(CFG, [88 * DEG, 0.0, 0.0])
    # Mean vertical acceleration over the first cycle from rest ≈ 0.91 g (docs/env.md, Measured consequences).
    zdot_end = ends[1, 0] * math.sin(ends[1, 5]) - ends[1, 1] * math.cos(ends[1, 5])
    assert zdot_end / CFG.dt / CFG.gravity == pytest.approx(0.91, abs=0.05)
    first_above = int(np.argmax(averages[:, 4] > 1.0))
    assert 0 < first_above <= CFG.n_cycles // 2  # passes 1 m well inside the episode
    assert ends[-1, 4] == pytest.approx(5.0, abs=0.5)  # ≈ 5 m after 1.5 s


def test_symmetric_kinematics_drift_is_bounded():
    """β = A_off = 0 at the hover amplitude: drift only from the start-up transient.

    Starting at rest at stroke reversal, the first half-stroke's horizontal drag is not cancelled
    by a preceding one, so the body keeps a horizontal velocity of at most â_x / ω, where â_x is the
    peak horizontal acceleration over the cycle; hence |x(T0)| ≤ T0 · â_x / ω. The pitch moment of a
    symmetric stroke averages to zero; its within-cycle peak T̂ gives |θ(T0)| ≤ T0² T̂ / (2 I ω T0)
    = T0 T̂ / (2 I ω) by the same argument.
    """
    cfg = CFG
    amp = hover_amplitude(cfg)
    p = PhysicsParams(cfg)
    omega = 2 * math.pi * cfg.flap_frequency
    peak = np.zeros(3)
    for t in np.linspace(0, cfg.dt, 201):
        phi, phi_dot, alpha = flapping_angles(t, omega, amp, 0.0, cfg.pitch_amplitude)
        loads = wing_loads(
            0.0,
            0.0,
            0.0,
            phi,
            phi_dot,
            alpha,
            0.0,
            p.radii,
            p.weights,
            0.5 * cfg.air_density,
            cfg.lift_slope,
            cfg.drag_base,
            cfg.drag_slope,
            cfg.r2,
            0.0,
        )
        peak = np.maximum(peak, np.abs(loads))
    t0 = cfg.episode_duration
    x_bound = t0 * peak[0] / cfg.mass / omega
    averages, _ = open_loop(cfg, [amp, 0.0, 0.0])
    assert np.max(np.abs(averages[:, 3])) < x_bound
    assert np.max(np.abs(averages[:, 4])) < 0.05  # hovering: stays within 5 cm of the start height
    assert np.max(np.abs(averages[:, 5])) < 2 * DEG  # and within 2° of level flight
    assert x_bound < 0.5  # the bound itself is meaningful at this scale


def test_drag_never_does_positive_work_and_lift_is_perpendicular():
    rng = np.random.default_rng(0)
    for vn, vc in rng.normal(size=(200, 2)) * 5:
        drag = np.array(element_force(vn, vc, 0.0, CFG.drag_base, CFG.drag_slope))
        lift = np.array(element_force(vn, vc, CFG.lift_slope, 0.0, 0.0))
        v = np.array([vn, vc])
        speed = np.linalg.norm(v)
        alpha_e = math.asin(abs(vn) / speed)
        assert drag @ v <= 0
        assert drag @ v == pytest.approx(-np.linalg.norm(drag) * speed)
        assert abs(lift @ v) < 1e-9 * speed**3
        # Magnitudes are U² C_D(α_e) and U² C_L(α_e) (eqs. 20–21).
        cd = CFG.drag_base + CFG.drag_slope * (1 - math.cos(2 * alpha_e))
        assert np.linalg.norm(drag) == pytest.approx(speed**2 * cd, rel=1e-12)
        assert np.linalg.norm(lift) == pytest.approx(
            speed**2 * CFG.lift_slope * math.sin(2 * alpha_e), rel=1e-9
        )
        # Lift is on the side of the chord normal opposing the motion: ≥ 0 along −sign(v_n) n.
        assert -np.sign(vn) * lift[0] >= 0


def test_stroke_plane_tilt_gives_forward_force():
    assert mean_loads_at_rest(CFG, [70 * DEG, 20 * DEG, 0.0])[0] > 0
    assert mean_loads_at_rest(CFG, [70 * DEG, -20 * DEG, 0.0])[0] < 0
    assert abs(mean_loads_at_rest(CFG, [70 * DEG, 0.0, 0.0])[0]) < 1e-12


def rot_y(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_cop_shift_is_a_wing_frame_point():
    """Each wing's force acts at x_c^b = R^b_y(−β) R^p_z(−φ) R^w_y(−α) [δ, R₂, 0] (§4.1 after eq. 22).

    Written with active rotation matrices and the signs of kinematics.py (φ > 0 forward; α signed so
    that n = cos α e_φ − sin α z_s) this is Ry(−β) Rz(−φ) Ry(α); all angles zero give x^w = x_b. The
    mirrored left wing has the same x and z, so T_y = x_c,z F_x − x_c,x F_z with both wings' forces.
    """
    p = PhysicsParams(CFG)
    delta = 0.003
    rng = np.random.default_rng(1)
    scale = np.array([2, 2, 20, 1.5, 100, 0.8, 0.5])  # u, w [m/s], q [rad/s], φ [rad], φ̇ [rad/s], α, β [rad]
    for u, w, q, phi, phi_dot, alpha, beta in rng.uniform(-1, 1, size=(50, 7)) * scale:
        args = (
            u,
            w,
            q,
            phi,
            phi_dot,
            alpha,
            beta,
            p.radii,
            p.weights,
            0.5 * CFG.air_density,
            CFG.lift_slope,
            CFG.drag_base,
            CFG.drag_slope,
            CFG.r2,
        )
        fx, fz, moment = wing_loads(*args, 0.0)
        shifted = wing_loads(*args, delta)
        point = rot_y(-beta) @ rot_z(-phi) @ rot_y(alpha) @ np.array([delta, CFG.r2, 0.0])
        assert shifted[:2] == (fx, fz)
        assert shifted[2] == pytest.approx(point[2] * fx - point[0] * fz, rel=1e-9, abs=1e-15)
        # The body-x option adds the plain lever arm along x_b.
        assert wing_loads(*args, 0.0, delta)[2] == pytest.approx(moment - delta * fz, rel=1e-9, abs=1e-15)


def test_cop_shift_gives_small_nose_up_moment():
    """δ = 3 mm along the chord normal: +1.9e-6 N m at the hover trim (docs/env.md), not δ × weight.

    Only the chordwise force acts on the δ arm, (δ n × F)_y = δ f_c cos φ, and it is small because the
    force is mostly normal to the wing; a body-x shift of 3 mm gives the full δ × weight (8.8e-5 N m).
    """
    assert abs(mean_loads_at_rest(CFG, [63 * DEG, 0.0, 0.0])[2]) < 1e-12
    weight = CFG.mass * CFG.gravity
    bias = cop_moment_at_hover(CFG.replace(cop_shift=0.003))
    assert bias > 0
    assert bias == pytest.approx(1.9e-6, rel=0.2)
    assert bias < 0.05 * 0.003 * weight
    assert cop_moment_at_hover(CFG.replace(cop_shift=-0.003)) == pytest.approx(-bias, rel=1e-9)
    assert cop_moment_at_hover(CFG.replace(cop_shift_body=0.003)) == pytest.approx(0.003 * weight, rel=0.02)


def test_cop_bias_is_trimmed_by_a_small_negative_offset():
    """The cop-bias drone is trimmed at θ = 0 by A_off ≈ −0.09° (the nominal one by A_off = 0); flown with
    that trim it follows the nominal drone, the body-x shift cannot be trimmed within |A_off| ≤ 0.5°."""
    assert abs(pitch_trim_offset(CFG)) < 1e-9
    cfg = CFG.replace(cop_shift=0.003)
    offset = pitch_trim_offset(cfg)
    assert offset < 0
    assert offset / DEG == pytest.approx(-0.09, rel=0.2)
    amp = hover_amplitude(cfg)
    assert abs(mean_loads_at_rest(cfg, [amp, 0.0, offset])[2]) < 1e-12
    nominal, _ = open_loop(CFG, [amp, 0.0, 0.0])
    trimmed, _ = open_loop(cfg, [amp, 0.0, offset])
    assert np.max(np.abs(trimmed[:, 5] - nominal[:, 5])) < 0.1 * DEG
    with pytest.raises(ValueError, match="cannot be trimmed"):
        pitch_trim_offset(CFG.replace(cop_shift_body=0.003))


def test_cop_bias_drifts_nose_up_and_backwards_open_loop():
    """30 cycles at the nominal hover action: relative to the nominal drone the cop-bias one pitches
    ≈ +10° (θ ≈ T t²/(2 I)) and, its lift tilted back, drifts ≈ −0.15 m in x (cycle averages, eq. 1)."""
    action = [hover_amplitude(CFG), 0.0, 0.0]
    nominal, _ = open_loop(CFG, action, n_cycles=30)
    biased, _ = open_loop(CFG.replace(cop_shift=0.003), action, n_cycles=30)
    pitch, x = biased[-1, 5] - nominal[-1, 5], biased[-1, 3] - nominal[-1, 3]
    assert pitch > 0 and pitch / DEG == pytest.approx(10.0, rel=0.2)
    assert x < 0 and x == pytest.approx(-0.15, rel=0.2)


def test_positive_offset_gives_nose_up_moment():
    assert mean_loads_at_rest(CFG, [63 * DEG, 0.0, 0.5 * DEG])[2] > 0
    assert mean_loads_at_rest(CFG, [63 * DEG, 0.0, -0.5 * DEG])[2] < 0


def test_heavier_drone_climbs_less():
    action = [80 * DEG, 0.0, 0.0]
    _, ends = open_loop(CFG, action)
    _, ends_heavy = open_loop(CFG.replace(mass_scale=1.33), action)
    assert ends_heavy[-1, 4] < ends[-1, 4] - 0.5


def test_substep_convergence():
    """The default sub-steps agree with a 4× finer RK4 integration to 1 mm (mm/s, mrad) on GP episodes.

    Those episodes travel up to ~6 m at several m/s; the error is ~3e-4 at the default of 24 sub-steps.
    """
    data = generate_database(8, seed=3)
    fine = CFG.replace(substeps=4 * CFG.substeps)
    p = PhysicsParams(fine)
    states_fine, _ = integrate_open_loop(data.actions, p.vector, p.radii, p.weights, fine.substeps)
    err = np.max(np.abs(states_fine - data.states))
    assert err < 1e-3
    coarse = CFG.replace(substeps=CFG.substeps // 4)
    pc = PhysicsParams(coarse)
    states_coarse, _ = integrate_open_loop(data.actions, pc.vector, pc.radii, pc.weights, coarse.substeps)
    assert np.max(np.abs(states_coarse - states_fine)) > err  # the check can see a coarser grid


def test_batched_matches_env_stepping():
    data = generate_database(3, seed=11)
    env = FWMAVEnv()
    for j in range(3):
        env.reset()
        for k in range(CFG.n_cycles):
            _, _, _, _, info = env.step(data.actions[j, k])
            np.testing.assert_allclose(info["state"], data.states[j, k + 1], rtol=0, atol=1e-12)


def test_cycle_average_is_time_average_of_trajectory():
    env = FWMAVEnv(record_trajectory=True)
    env.reset()
    for _ in range(5):
        _, _, _, _, info = env.step(np.array([80 * DEG, 0.1, 0.002]))
    traj, t = info["trajectory"], info["trajectory_time"]
    trapezoid = scipy.integrate.trapezoid(traj, t, axis=0) / CFG.dt
    tolerance = 2e-3 * np.max(np.abs(traj), axis=0) + 1e-9
    assert np.all(np.abs(info["state"] - trapezoid) <= tolerance)


def test_single_cycle_kernel_records_trace():
    p = PhysicsParams(CFG)
    trace = np.zeros((CFG.substeps + 1, 6))
    end, avg = integrate_cycle(
        np.zeros(6), np.array([70 * DEG, 0.0, 0.0]), p.vector, p.radii, p.weights, CFG.substeps, trace
    )
    assert np.all(trace[0] == 0) and trace[-1, 4] == pytest.approx(end[4])
    assert np.all(np.isfinite(avg))


def test_pitch_authority_trims_the_chord_normal_cop_bias_only():
    """The actions' mean pitch moment (A_off ≤ 0.5° moves the stroke ≤ R₂ sin 0.5° ≈ 0.4 mm) is about five
    times the 3 mm chord-normal cop bias, so the paper's case 3 can be trimmed, and about a fifth of a 3 mm
    body-x shift (≈ 3 mm × weight), which could not."""
    weight = CFG.mass * CFG.gravity
    authority = pitch_authority(CFG.replace(cop_shift=0.003))
    assert authority == pitch_authority(CFG)
    # Upper bound: maximal lift (∝ A_φ², weight at 63°) at the arm R₂ sin(A_off) (the arm is R₂ sin φ cos-weighted).
    assert (
        0.5 * weight * CFG.r2 * math.sin(0.5 * DEG)
        < authority
        <= weight * CFG.r2 * math.sin(0.5 * DEG) * (88 / 63) ** 2
    )
    assert cop_moment_at_hover(CFG.replace(cop_shift=0.003)) < 0.25 * authority
    assert authority < 0.25 * cop_moment_at_hover(CFG.replace(cop_shift_body=0.003))


def test_hover_amplitude_outside_bounds_raises():
    with pytest.raises(ValueError, match="cannot be balanced"):
        hover_amplitude(CFG.replace(mass_scale=3.0))
