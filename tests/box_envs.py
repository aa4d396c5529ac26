"""Small Box envs for RT on "any env": any dimension, early termination, no spec time limit, Dict spaces."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces


class LinearBoxEnv(gym.Env):
    """x_{k+1} = 0.95 x_k + 0.1 B a_k, reward −‖x‖² − 0.01 ‖a‖²; x_0 ~ U(−0.5, 0.5)^d.

    :param d: state (observation) dimension.
    :param m: action dimension.
    :param length: steps after which the env truncates itself (no TimeLimit wrapper, no spec).
    :param bound: the episode terminates when any |x_i| exceeds it (None: never).
    """

    metadata: dict = {"render_modes": []}

    def __init__(self, d: int = 3, m: int = 1, length: int = 20, bound: float | None = None) -> None:
        self.d, self.m, self.length, self.bound = d, m, length, bound
        self.observation_space = spaces.Box(-5.0, 5.0, (d,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (m,), dtype=np.float32)
        self.dt = 0.1
        self.B = np.ones((d, m)) / np.sqrt(m)
        self._x = np.zeros(d)
        self._k = 0

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self._x = self.np_random.uniform(-0.5, 0.5, self.d)
        self._k = 0
        return self._x.astype(np.float32), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        self._x = 0.95 * self._x + 0.1 * self.B @ a
        self._k += 1
        reward = -float(self._x @ self._x) - 0.01 * float(a @ a)
        terminated = self.bound is not None and bool(np.any(np.abs(self._x) > self.bound))
        return self._x.astype(np.float32), reward, terminated, self._k >= self.length, {}


class DriftingEnv(LinearBoxEnv):
    """A 2-D env that (almost) always ends early: x_{k+1} = 1.5 x_k + 0.1 B a_k leaves |x| ≤ 0.6 within a few
    steps (the 50-step limit is reached only from a start within 1e-4 of the origin)."""

    def __init__(self) -> None:
        super().__init__(d=2, m=1, length=50, bound=0.6)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        self._x = self._x * (1.5 / 0.95)  # LinearBoxEnv.step applies 0.95 x + 0.1 B a
        return super().step(action)


class DictObservationEnv(LinearBoxEnv):
    """The linear env with a Dict observation {"position": x[:2], "rest": x[2:]} (flatten it for RT)."""

    def __init__(self) -> None:
        super().__init__(d=3, m=1, length=20)
        self.observation_space = spaces.Dict(
            {
                "position": spaces.Box(-5.0, 5.0, (2,), dtype=np.float32),
                "rest": spaces.Box(-5.0, 5.0, (1,), dtype=np.float32),
            }
        )

    def _split(self, x: np.ndarray) -> dict:
        return {"position": x[:2].astype(np.float32), "rest": x[2:].astype(np.float32)}

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        x, info = super().reset(seed=seed)
        return self._split(x), info

    def step(self, action: np.ndarray) -> tuple[dict, float, bool, bool, dict]:
        x, reward, terminated, truncated, info = super().step(action)
        return self._split(x), reward, terminated, truncated, info


class FlaggedDivergenceEnv(LinearBoxEnv):
    """The linear env (3-D, 10 steps) whose every second episode ends at step 3 with ``info["diverged"]``,
    as ``FWMAV-v0`` flags a step whose data stand in for a state it lost."""

    def __init__(self) -> None:
        super().__init__(d=3, m=1, length=10)
        self.episodes = 0

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        self.episodes += 1
        return super().reset(seed=seed)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        x, reward, terminated, truncated, info = super().step(action)
        if self.episodes % 2 == 0 and self._k == 3:
            return x, reward, True, truncated, {"diverged": True}
        return x, reward, terminated, truncated, info


class NonFiniteAt(gym.Wrapper):
    """Injects one fault into an env: at its ``at``-th step (counted over all episodes) the observation's entry
    ``entry`` or the reward becomes ``value``, or the ``at``-th reset returns that observation entry. Records
    every action the env receives.

    :param env: the env.
    :param at: 1-based step (or reset) count of the fault.
    :param where: ``"observation"``, ``"reward"`` or ``"reset"``.
    :param value: the non-finite value (nan, inf, -inf).
    :param entry: the observation entry that is replaced.
    """

    def __init__(self, env: gym.Env, at: int, where: str, value: float = np.nan, entry: int = 1) -> None:
        super().__init__(env)
        self.at, self.where, self.value, self.entry = at, where, value, entry
        self.steps, self.resets = 0, 0
        self.actions: list[np.ndarray] = []

    def reset(self, **kwargs) -> tuple[np.ndarray, dict]:
        obs, info = self.env.reset(**kwargs)
        self.resets += 1
        if self.where == "reset" and self.resets == self.at:
            obs = obs.copy()
            obs[self.entry] = self.value
        return obs, info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        self.actions.append(np.array(action))
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.steps += 1
        if self.steps == self.at and self.where == "observation":
            obs = obs.copy()
            obs[self.entry] = self.value
        if self.steps == self.at and self.where == "reward":
            reward = self.value
        return obs, reward, terminated, truncated, info
