"""All physical and task constants of the flapping-wing drone (paper §2, §4.1, Table 1).

One frozen dataclass holds every number; ``gym.make("FWMAV-v0", **overrides)`` replaces any of them
(see :meth:`FWMAVConfig.replace`). Paper symbols and code names are mapped in ``docs/notation.md``.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass, field

import numpy as np

DEG = math.pi / 180.0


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
            object.__setattr__(self, name, _floats(*np.ravel(getattr(self, name))))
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
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"FWMAVConfig.{name} must be a finite positive number, got {value!r}")
        for name in ("gravity", "air_density", "root_offset", "lift_slope", "drag_base", "drag_slope"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"FWMAVConfig.{name} must be finite and >= 0, got {value!r}")
        for name in ("cop_shift", "cop_shift_body", "reward_eta"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"FWMAVConfig.{name} must be finite, got {getattr(self, name)!r}")
        if not (math.isfinite(self.pitch_amplitude) and abs(self.pitch_amplitude) < math.pi / 2):
            raise ValueError(
                "FWMAVConfig.pitch_amplitude must be in (-π/2, π/2) rad (negative flips the pitch sign), "
                f"got {self.pitch_amplitude!r}"
            )
        if not self.reward_eta >= 0:
            raise ValueError(f"FWMAVConfig.reward_eta must be >= 0, got {self.reward_eta!r}")
        for name, minimum in (("n_cycles", 1), ("substeps", 1), ("n_blade", 1)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
                raise ValueError(
                    f"FWMAVConfig.{name} must be an integer >= {minimum}, got {value!r} ({type(value).__name__})"
                )
            object.__setattr__(self, name, int(value))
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
