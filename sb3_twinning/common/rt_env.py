"""What reinforcement twinning needs from the training environment, checked at construction.

RT records whole episodes of one environment and evaluates its policies in the twin on the very
observation the real policy sees (e_k, eq. 1). So the VecEnv must hold one environment, and no wrapper
may change the observations or rewards between the env and the policy (``VecNormalize`` rescales them,
``VecFrameStack`` stacks them): the twin would then optimise and judge a different function from the one
that flies. Wrappers that only watch (``VecMonitor``, ``VecCheckNan``, ``VecVideoRecorder``) are fine.
"""

from __future__ import annotations

import gymnasium as gym
from gymnasium import spaces
from gymnasium.wrappers import TimeLimit
from stable_baselines3.common.vec_env import VecCheckNan, VecEnv, VecEnvWrapper, VecMonitor, VecVideoRecorder

#: VecEnv wrappers that leave observations, actions and rewards as the env gives them.
TRANSPARENT_WRAPPERS: tuple[type[VecEnvWrapper], ...] = (VecMonitor, VecCheckNan, VecVideoRecorder)


def time_limit(env: VecEnv) -> int | None:
    """The episode length gymnasium keeps for the (first) env: a ``TimeLimit`` wrapper around it (made by
    ``gym.make`` from the spec's ``max_episode_steps``, or applied by hand, whose spec is then None), else
    the spec's ``max_episode_steps``; None if neither says.

    :param env: a VecEnv.
    """
    for wrapped in getattr(env, "envs", ())[:1]:
        while isinstance(wrapped, gym.Wrapper):
            if isinstance(wrapped, TimeLimit):
                return int(wrapped._max_episode_steps)
            wrapped = wrapped.env
    spec = env.get_attr("spec")[0]
    return int(spec.max_episode_steps) if spec is not None and spec.max_episode_steps else None


def check_rt_spaces(env: object, algorithm: str) -> None:
    """ValueError in one line unless ``env`` (a gymnasium env or a VecEnv) has 1-D Box observation and action
    spaces (before SB3's own checks, whose message is an assertion's traceback).

    :param env: the env.
    :param algorithm: the algorithm's name, for the message.
    """
    for name in ("observation", "action"):
        space = getattr(env, f"{name}_space", None)
        if not isinstance(space, spaces.Box) or len(space.shape) != 1:
            spec = getattr(env, "spec", None)
            label = f" {spec.id}" if spec is not None else ""
            raise ValueError(
                f"{algorithm} needs 1-D Box observation and action spaces; the env{label} has {name} space {space}"
            )


def check_rt_env(env: VecEnv) -> None:
    """Raise ValueError if RT cannot train on ``env`` (see the module docstring).

    :param env: the training VecEnv.
    """
    if env.num_envs != 1:
        raise ValueError(
            f"RT needs a single environment (it learns from whole real episodes), got n_envs={env.num_envs}"
        )
    wrapper: VecEnv = env
    while isinstance(wrapper, VecEnvWrapper):
        if not isinstance(wrapper, TRANSPARENT_WRAPPERS):
            raise ValueError(
                f"RT cannot train through {type(wrapper).__name__}: the twin evaluates the policy on the "
                "env's own observations and rewards, which this wrapper changes; allowed VecEnv wrappers: "
                f"{[w.__name__ for w in TRANSPARENT_WRAPPERS]} (normalise inside the env instead)"
            )
        wrapper = wrapper.venv
    check_rt_spaces(env, "RT")
