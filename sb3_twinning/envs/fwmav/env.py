"""``FWMAV-v0``: the flapping-wing drone's nonlinear time-varying longitudinal flight (paper §2, §4.1).

One step is one flapping cycle (Δt = 1/f_c = 0.05 s) with the action a = [A_φ, β, A_off] held
constant; the observation is the cycle-averaged tracking error e_k = s_k − s̃ (eq. 1) in the order
[ẋ, ż, θ̇, x, z, θ] with z up; the reward is eq. (2)–(3). An episode lasts N_c = 30 cycles
(T0 = 1.5 s) from rest at the origin and ends by truncation.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sb3_twinning.common.reward import RewardParts, TrackingReward
from sb3_twinning.envs.fwmav.config import FWMAVConfig
from sb3_twinning.envs.fwmav.dynamics import PhysicsParams, integrate_cycle, reported_state

if TYPE_CHECKING:
    from sb3_twinning.common.twin import DigitalTwin


class FWMAVEnv(gym.Env):
    """The paper's "real environment".

    Any :class:`~sb3_twinning.envs.fwmav.config.FWMAVConfig` field can be passed as a keyword, e.g.
    ``gym.make("FWMAV-v0", mass_scale=1.33)`` or ``gym.make("FWMAV-v0", cop_shift=0.003, lift_slope=2.4)``;
    or pass a whole ``config``.

    ``info`` of every step holds:

    - ``state``: cycle-averaged state s_k [ẋ, ż, θ̇, x, z, θ];
    - ``end_state``: the same quantities at the end of the cycle; ``body_state``: s^b = [u, w, q, x, z, θ]
      at the end of the cycle;
    - ``action``: the applied action after clipping to the bounds;
    - ``reward_position`` / ``reward_velocity``: the two terms of eq. (2);
    - ``diverged``: True if the state became non-finite or exceeded ``max_abs_state``: the episode then
      terminates, and the observation, the reward and the states in ``info`` are those of the last finite
      cycle (never NaN);
    - ``trajectory`` / ``trajectory_time`` (only with ``record_trajectory=True``): the state at every
      RK4 sub-step of the cycle and the corresponding times, for plots of the wing-beat oscillations.

    :param render_mode: ``None`` or ``"rgb_array"``.
    :param record_trajectory: record the within-cycle trajectory in ``info``.
    :param config: all constants at once; keyword overrides are applied on top of it.
    :param overrides: individual :class:`FWMAVConfig` fields.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(
        self,
        render_mode: str | None = None,
        record_trajectory: bool = False,
        config: FWMAVConfig | None = None,
        **overrides: Any,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}"
            )
        self.config = (config or FWMAVConfig()).replace(**overrides)
        self.render_mode = render_mode
        self.record_trajectory = bool(record_trajectory)
        self._physics = PhysicsParams(self.config)
        self._reward = TrackingReward(self.config.reward_eta, self.config.reward_sigma)
        self._target = np.asarray(self.config.target, dtype=np.float64)
        self._low = np.asarray(self.config.action_low, dtype=np.float64)
        self._high = np.asarray(self.config.action_high, dtype=np.float64)
        self.action_space = spaces.Box(
            self._low.astype(np.float32), self._high.astype(np.float32), dtype=np.float32
        )
        # A state beyond max_abs_state ends the episode, so the error e_k stays within these bounds.
        bound = self.config.max_abs_state + float(np.max(np.abs(self._target)))
        self.observation_space = spaces.Box(-bound, bound, shape=(6,), dtype=np.float32)
        self._no_trace = np.zeros((0, 6))
        self._body = np.zeros(6)
        self._obs = np.zeros(6, dtype=np.float32)
        self._cycle = 0
        self._path: list[np.ndarray] = []
        self._last_action = 0.5 * (self._low + self._high)

    # gymnasium API ------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        """Start at rest at the origin (s_0 = 0, so e_0 = −s̃ by eq. 1); the dynamics are deterministic.

        :param seed: seed for ``self.np_random``.
        :param options: unused.
        """
        super().reset(seed=seed)
        self._body = np.zeros(6)
        self._cycle = 0
        state = reported_state(self._body)
        self._obs = (state - self._target).astype(np.float32)
        self._path = [state[3:6].copy()]
        self._last_action = 0.5 * (self._low + self._high)
        return self._obs.copy(), {"state": state, "end_state": state.copy(), "body_state": self._body.copy()}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        """Advance one flapping cycle: eqs. (16)–(22) over Δt, observation eq. (1), reward eqs. (2)–(3).

        :param action: [A_φ, β, A_off] in radians, shape (3,); clipped to the bounds.
        :raises ValueError: if the action is not finite or not of shape (3,).
        """
        applied = self._check_action(action)
        n_sub = self.config.substeps
        trace = np.zeros((n_sub + 1, 6)) if self.record_trajectory else self._no_trace
        p = self._physics
        body, mean_state = integrate_cycle(self._body, applied, p.vector, p.radii, p.weights, n_sub, trace)
        self._cycle += 1
        truncated = self._cycle >= self.config.n_cycles
        limit = self.config.max_abs_state
        diverged = not (np.all(np.isfinite(body)) and np.all(np.isfinite(mean_state))) or bool(
            np.max(np.abs(mean_state)) > limit or np.max(np.abs(body)) > limit
        )
        if diverged:
            # The last finite state stands in for the lost one (observation, reward and info alike).
            parts = self._reward.parts(self._obs.astype(np.float64))
            state = self._obs.astype(np.float64) + self._target
            info = self._step_info(state, self._body, applied, parts, diverged=True)
            return self._obs.copy(), float(parts.reward), True, truncated, info
        self._body = body
        self._last_action = applied
        error = mean_state - self._target
        self._obs = error.astype(np.float32)
        parts = self._reward.parts(error)
        self._path.append(mean_state[3:6].copy())
        info = self._step_info(mean_state, body, applied, parts, diverged=False)
        if self.record_trajectory:
            info["trajectory"] = trace
            info["trajectory_time"] = (self._cycle - 1 + np.arange(n_sub + 1) / n_sub) * self.config.dt
        return self._obs.copy(), float(parts.reward), False, truncated, info

    def render(self) -> np.ndarray | None:
        """An RGB image of the drone (body, stroke plane, wings at the current phase) and its path so far."""
        if self.render_mode != "rgb_array":
            return None
        from sb3_twinning.envs.fwmav.rendering import render_drone

        return render_drone(self.config, self._body, self._last_action, np.asarray(self._path))

    def recommended_settings(self) -> dict[str, Any]:
        """RT's settings on this env (``sb3_twinning.common.settings.SettingsProvider``): the paper's Table 1 and its documented choices."""
        from sb3_twinning.common.defaults import PAPER_SETTINGS

        return dict(PAPER_SETTINGS)

    def default_twin(
        self, start: str | Path, seed: int | None, **twin_kwargs: Any
    ) -> tuple[DigitalTwin, Callable[[], DigitalTwin], bool]:
        """The M3 twin RT uses for this drone (``sb3_twinning.common.twin_start.DefaultTwinProvider``).

        :param start: ``twin_start`` (``"offline"``, ``"offline_nominal"`` and ``*.json`` files are applied
            here; :func:`sb3_twinning.envs.fwmav.default_twin.default_twin`).
        :param seed: the RT model's seed.
        :param twin_kwargs: ``FWMAVTwin`` options (``init_scale``, ``lr``, ``policy_lr``, ``alpha_p``, ...).
        :return: the twin, a picklable factory of it, and whether ``start`` was applied.
        """
        from sb3_twinning.envs.fwmav.default_twin import default_twin

        return default_twin(self.config, start, seed, **twin_kwargs)

    # helpers -------------------------------------------------------------------------------------
    @staticmethod
    def _step_info(
        state: np.ndarray, body: np.ndarray, action: np.ndarray, parts: RewardParts, diverged: bool
    ) -> dict[str, Any]:
        return {
            "state": state,
            "end_state": reported_state(body),
            "body_state": body.copy(),
            "action": action,
            "reward_position": float(parts.position),
            "reward_velocity": float(parts.velocity),
            "diverged": diverged,
        }

    def _check_action(self, action: np.ndarray) -> np.ndarray:
        try:
            arr = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ValueError(
                f"action must be an array of 3 numbers [A_phi, beta, A_off], got {action!r}"
            ) from exc
        if arr.shape != (3,):
            raise ValueError(
                f"action must have shape (3,) [A_phi, beta, A_off], got shape {arr.shape}: {action!r}"
            )
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"action must be finite, got {arr.tolist()}")
        return np.clip(arr, self._low, self._high)
