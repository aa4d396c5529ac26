"""The model-free baseline: plain SB3 ``DDPG`` with RT's policy architecture and DDPG settings.

The paper's stand-alone DDPG (§5.2, Algorithm 1 steps 1–2) also starts from the N_e GP bootstrap episodes.
:func:`make_ddpg_baseline` builds the ``DDPG`` and plays those episodes (the same sequences RTDDPG draws
for the same ``seed``) into its replay buffer, so that ``model.learn((N_ep − N_e) · N_c)`` afterwards is
the fair comparison with ``RTDDPG(...).learn(N_ep · N_c)``: identical first N_e episodes (they are in the
env's ``Monitor``), identical actor/critic initialisation and DDPG updates from episode N_e + 1 on.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3 import DDPG
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.type_aliases import GymEnv

from sb3_twinning.common import defaults
from sb3_twinning.common.defaults import BootstrapFn, bootstrap_rng
from sb3_twinning.common.rt_env import time_limit


def episode_length(model: DDPG) -> int:
    """N_c of the model's env: its ``spec.max_episode_steps`` (TimeLimit) or the env config's ``n_cycles``.

    :param model: a model with an env.
    """
    assert model.env is not None
    steps = time_limit(model.env)
    if steps:
        return steps
    unwrapped = model.env.get_attr("unwrapped")[0]
    config = getattr(unwrapped, "config", None)
    if config is not None and hasattr(config, "n_cycles"):
        return int(config.n_cycles)
    raise ValueError(f"cannot infer the episode length of {type(unwrapped).__name__}; pass episode_steps=")


def baseline_timesteps(episodes: int, n_steps: int, n_bootstrap_episodes: int = defaults.N_BOOTSTRAP) -> int:
    """Steps the baseline still learns for so that, with its pre-filled bootstrap, it flies ``episodes``.

    ``make_ddpg_baseline`` already played the N_e bootstrap episodes, so the comparison with an RT run of
    ``episodes · N_c`` steps is ``learn((episodes − N_e) · N_c)``.

    :param episodes: total real episodes, bootstrap included (> N_e).
    :param n_steps: N_c, steps per episode.
    :param n_bootstrap_episodes: N_e.
    """
    if episodes <= n_bootstrap_episodes:
        raise ValueError(
            f"episodes must exceed the {n_bootstrap_episodes} bootstrap episodes, got {episodes!r}"
        )
    return (int(episodes) - int(n_bootstrap_episodes)) * int(n_steps)


def make_ddpg_baseline(
    env: GymEnv | str,
    seed: int | None = None,
    n_bootstrap_episodes: int = defaults.N_BOOTSTRAP,
    bootstrap_actions: BootstrapFn | None = None,
    action_noise: ActionNoise | str | None = "default",
    episode_steps: int | None = None,
    **kwargs: Any,
) -> DDPG:
    """Plain ``DDPG`` with RT's settings whose replay buffer holds the N_e GP bootstrap episodes.

    :param env: env id or instance (as for SB3).
    :param seed: seed (the bootstrap sequences are the ones ``RTDDPG(seed=seed)`` uses).
    :param n_bootstrap_episodes: N_e.
    :param bootstrap_actions: as in RTDDPG; default GP sequences.
    :param action_noise: ``"default"`` (N(0, 0.1²) on the scaled action, as RTDDPG), None or an ActionNoise.
    :param episode_steps: N_c; inferred from the env when None.
    :param kwargs: overrides of the shared DDPG settings or further ``DDPG`` arguments.
    """
    settings = {**defaults.DDPG_KWARGS, "policy_kwargs": defaults.policy_kwargs(), **kwargs}
    defaults.check_ddpg_settings(*(settings[k] for k in ("learning_rate", "buffer_size", "batch_size", "tau",
                                                         "gamma", "gradient_steps")))  # fmt: skip
    model = DDPG("MlpPolicy", env, seed=seed, **settings)
    model.action_noise = defaults.resolve_action_noise(action_noise, int(model.action_space.shape[0]))
    if n_bootstrap_episodes > 0:
        n_steps = episode_length(model) if episode_steps is None else int(episode_steps)
        sequences = defaults.bootstrap_sequences(
            bootstrap_actions, bootstrap_rng(seed), n_bootstrap_episodes, n_steps, model.action_space
        )
        prefill_replay_buffer(model, sequences)
    return model


def prefill_replay_buffer(model: DDPG, sequences: np.ndarray) -> None:
    """Play open-loop action sequences in ``model.env`` and store the transitions like SB3's rollout does.

    :param model: the DDPG model (its env is reset first).
    :param sequences: physical actions, shape (n_episodes, N_c, action_dim); each must last one episode.
    """
    assert model.env is not None and model.replay_buffer is not None
    venv = model.env
    obs = venv.reset()
    for index, sequence in enumerate(sequences):
        done = False
        for action in sequence:
            action = action[None].astype(model.action_space.dtype)
            new_obs, reward, dones, infos = venv.step(action)
            done = bool(dones[0])
            next_obs = infos[0]["terminal_observation"][None] if done else new_obs
            model.replay_buffer.add(obs, next_obs, model.policy.scale_action(action), reward, dones, infos)
            obs = new_obs
            if done:
                break
        if not done:
            raise ValueError(
                f"bootstrap sequence {index} ({len(sequence)} actions) did not finish an episode"
            )
