"""All physical and task constants of the flapping-wing drone (paper §2, §4.1, Table 1).

One frozen dataclass holds every number; ``gym.make("FWMAV-v0", **overrides)`` replaces any of them
(see :meth:`FWMAVConfig.replace`). Paper symbols and code names are mapped in ``docs/notation.md``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from sb3_twinning.common.validation import check_count, is_real, real_array

DEG = math.pi / 180.0
#: The largest float32: the action and observation spaces are float32, and so are SB3's stored rewards.
FLOAT32_MAX = float(np.finfo(np.float32).max)


def _floats(*values: float) -> tuple[float, ...]:
    """The values as a tuple of Python floats (hashable, so the frozen config can key a cache)."""
    return tuple(float(v) for v in values)


@dataclass(frozen=True)
class FWMAVConfig:
    """Constants of ``FWMAV-v0``.

    Units are SI (m, kg, s, rad). Defaults are the paper's (§2, §4.1, Table 1); ``docs/env.md`` gives the
    conventions and what the defaults imply.

    :param body_mass: m_b, body mass [kg] (3 g).
    :param body_radius: R_b, body sphere radius [m] (1 cm, drawing only).
    :param pitch_inertia: I_b, pitch moment of inertia [kg m^2].
    :param mass_scale: multiplies ``body_mass`` (paper case 3 "mass bias": 1.33).
    :param gravity: g [m/s^2].
    :param air_density: rho [kg/m^3]; 0 switches the aerodynamics off (free fall).
    :param mean_chord: c̄, mean chord of one wing [m].
    :param wing_span: R, span of one wing [m].
    :param root_offset: ΔR, distance from the body centre to the wing root along the span [m].
    :param cop_shift: δ, shift of each wing's centre of pressure along its chord normal x^w, in the wing
        frame: x_c^w = [δ, R₂, 0] (§4.1 after eq. 22; paper case 3 "cop bias": 0.003) [m].
    :param cop_shift_body: shift of each wing's centre of pressure along the body x axis [m]; positive is
        forward (towards the nose). Not a paper case (a body-x shift of 3 mm cannot be trimmed).
    :param lift_slope: a in C_L = a sin(2 α_e) (eq. 20).
    :param drag_base: b in C_D = b + c (1 - cos 2 α_e) (eq. 21).
    :param drag_slope: c in C_D (eq. 21).
    :param flap_frequency: f_c, flapping frequency [Hz]; one action per cycle, Δt = 1 / f_c.
    :param pitch_amplitude: A_α, wing pitching amplitude (eq. 5) [rad].
    :param action_low: a_min = [A_φ, β, A_off] lower bounds [rad].
    :param action_high: a_max upper bounds [rad].
    :param n_cycles: N_c, cycles (actions) per episode; T0 = N_c / f_c.
    :param substeps: fixed RK4 steps per flapping cycle.
    :param n_blade: blade elements per wing (Gauss–Legendre nodes along the span).
    :param target: s̃, target state [ẋ, ż, θ̇, x, z, θ] (z up).
    :param reward_eta: η, weight of the velocity term in the reward (eq. 2).
    :param reward_sigma: σ = [σ_x, σ_z, σ_θ] of the Gaussian gate h (eq. 3) [m, m, rad].
    :param max_abs_state: a state component beyond this magnitude ends the episode as diverged.
    """

    body_mass: float = 3.0e-3
    body_radius: float = 1.0e-2
    pitch_inertia: float = 1.2e-5
    mass_scale: float = 1.0
    gravity: float = 9.81
    air_density: float = 1.225
    mean_chord: float = 1.0e-2
    wing_span: float = 5.0e-2
    root_offset: float = 2.25e-2
    cop_shift: float = 0.0
    cop_shift_body: float = 0.0
    lift_slope: float = 2.570
    drag_base: float = 0.071
    drag_slope: float = 2.425
    flap_frequency: float = 20.0
    pitch_amplitude: float = 45.0 * DEG
    action_low: tuple[float, ...] = field(default_factory=lambda: _floats(50 * DEG, -30 * DEG, -0.5 * DEG))
    action_high: tuple[float, ...] = field(default_factory=lambda: _floats(88 * DEG, 30 * DEG, 0.5 * DEG))
    n_cycles: int = 30
    substeps: int = 24
    n_blade: int = 8
    target: tuple[float, ...] = field(default_factory=lambda: _floats(0, 0, 0, 0, 1.0, 0))
    reward_eta: float = 0.1
    reward_sigma: tuple[float, ...] = field(default_factory=lambda: _floats(0.2, 0.2, 0.2))
    max_abs_state: float = 1.0e3

    def __post_init__(self) -> None:
        for name in ("action_low", "action_high", "target", "reward_sigma"):
            values = real_array(getattr(self, name), f"FWMAVConfig.{name}")
            object.__setattr__(self, name, _floats(*values.ravel()))
        for item in dataclasses.fields(self):
            value = getattr(self, item.name)
            if item.type == "float" and not is_real(value):
                raise ValueError(f"FWMAVConfig.{item.name} must be a finite number, got {value!r}")
        for name in ("action_low", "action_high", "target", "reward_sigma"):
            values = getattr(self, name)
            if not all(math.isfinite(v) for v in values):
                raise ValueError(f"FWMAVConfig.{name} must be finite numbers, got {values}")
        positive = (
            "body_mass",
            "pitch_inertia",
            "mass_scale",
            "mean_chord",
            "wing_span",
            "flap_frequency",
            "max_abs_state",
        )
        for name in positive:
            value = getattr(self, name)
            if not value > 0:
                raise ValueError(f"FWMAVConfig.{name} must be a finite positive number, got {value!r}")
        for name in ("gravity", "air_density", "root_offset", "lift_slope", "drag_base", "drag_slope"):
            value = getattr(self, name)
            if not value >= 0:
                raise ValueError(f"FWMAVConfig.{name} must be finite and >= 0, got {value!r}")
        if not abs(self.pitch_amplitude) < math.pi / 2:
            raise ValueError(
                "FWMAVConfig.pitch_amplitude must be in (-π/2, π/2) rad (negative flips the pitch sign), "
                f"got {self.pitch_amplitude!r}"
            )
        if not self.reward_eta >= 0:
            raise ValueError(f"FWMAVConfig.reward_eta must be >= 0, got {self.reward_eta!r}")
        for name in ("n_cycles", "substeps", "n_blade"):
            object.__setattr__(self, name, check_count(f"FWMAVConfig.{name}", getattr(self, name), 1))
        if len(self.action_low) != 3 or len(self.action_high) != 3:
            raise ValueError(
                "action bounds must have 3 entries [A_phi, beta, A_off], "
                f"got {self.action_low} / {self.action_high}"
            )
        if not all(lo < hi for lo, hi in zip(self.action_low, self.action_high, strict=True)):
            raise ValueError(f"action_low must be < action_high, got {self.action_low} / {self.action_high}")
        if len(self.target) != 6:
            raise ValueError(f"target must have 6 entries [xd, zd, thd, x, z, th], got {self.target}")
        if len(self.reward_sigma) != 3 or min(self.reward_sigma) <= 0:
            raise ValueError(f"reward_sigma must be 3 positive numbers, got {self.reward_sigma}")
        self._check_action_space()
        self._check_observations_and_rewards()

    def _check_action_space(self) -> None:
        """The action bounds are float32 numbers (the action space's dtype), in order once rounded."""
        for name in ("action_low", "action_high"):
            values = getattr(self, name)
            if any(abs(v) > FLOAT32_MAX for v in values):
                raise ValueError(
                    f"FWMAVConfig.{name} = {values} is not allowed: the action space is float32, so every "
                    f"bound must lie within ±{FLOAT32_MAX:.8g}"
                )
        low, high = np.float32(self.action_low), np.float32(self.action_high)
        if not np.all(low < high):
            raise ValueError(
                f"action_low must be < action_high also in float32 (the action space's dtype), got "
                f"{self.action_low} / {self.action_high}, i.e. {low.tolist()} / {high.tolist()}"
            )

    def _check_observations_and_rewards(self) -> None:
        """Every observation and reward of a step is finite in float32 (the observation space's dtype, and
        SB3's replay buffer's for rewards): |e_i| <= max_abs_state + |s̃_i| (a state beyond ends the episode),
        so the error is bounded and the reward r(e) >= -(3 B_pos² + η 3 B_vel²), eqs. (2)–(3)."""
        velocity = self.max_abs_state + max(abs(v) for v in self.target[:3])
        position = self.max_abs_state + max(abs(v) for v in self.target[3:])
        if max(velocity, position) > FLOAT32_MAX:
            raise ValueError(
                f"FWMAVConfig.max_abs_state = {self.max_abs_state!r} with target {self.target} is not allowed: "
                f"the tracking error can reach {max(velocity, position):.3g}, beyond float32 (the observation "
                f"space's dtype); max_abs_state + max|target| must be <= {FLOAT32_MAX:.8g}"
            )
        position_cost = 3.0 * position * position
        if position_cost > FLOAT32_MAX:
            raise ValueError(
                f"FWMAVConfig.max_abs_state = {self.max_abs_state!r} is not allowed: the reward can reach "
                f"-{position_cost:.3g}, beyond float32 (SB3's replay buffer); max_abs_state must be <= "
                f"{math.sqrt(FLOAT32_MAX / 3.0) - max(abs(v) for v in self.target[3:]):.6g}"
            )
        if position_cost + self.reward_eta * 3.0 * velocity * velocity > FLOAT32_MAX:
            allowed = (FLOAT32_MAX - position_cost) / (3.0 * velocity * velocity)
            raise ValueError(
                f"FWMAVConfig.reward_eta = {self.reward_eta!r} is not allowed: with max_abs_state = "
                f"{self.max_abs_state!r} a reward can be beyond float32 (SB3's replay buffer) or -inf; "
                f"reward_eta must be in [0, {allowed:.6g}]"
            )

    # Derived quantities -------------------------------------------------------------------------
    @property
    def mass(self) -> float:
        """Effective body mass m_b · mass_scale [kg]."""
        return self.body_mass * self.mass_scale

    @property
    def dt(self) -> float:
        """Δt = 1 / f_c, the duration of one flapping cycle (one action) [s]."""
        return 1.0 / self.flap_frequency

    @property
    def episode_duration(self) -> float:
        """T0 = N_c Δt [s]."""
        return self.n_cycles * self.dt

    @property
    def r2(self) -> float:
        """R₂, radius of gyration of the planform about the body centre (centre of pressure) [m].

        R₂² = ∫ r² c(r) dr / S with r = ΔR + r' and c(r') = (4 c̄ / π) √(1 − (r'/R)²), which gives
        R₂² = ΔR² + 8 ΔR R / (3π) + R² / 4 (≈ 4.57 cm at the paper's geometry).
        """
        dr, span = self.root_offset, self.wing_span
        return math.sqrt(dr * dr + 8.0 * dr * span / (3.0 * math.pi) + span * span / 4.0)

    def replace(self, **overrides: object) -> FWMAVConfig:
        """Return a copy with some fields replaced; unknown names raise ``TypeError`` listing the valid ones.

        :param overrides: field names and their new values.
        """
        valid = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(overrides) - valid)
        if unknown:
            raise TypeError(f"unknown FWMAV-v0 parameter(s) {unknown}; valid names: {sorted(valid)}")
        return dataclasses.replace(self, **overrides)
