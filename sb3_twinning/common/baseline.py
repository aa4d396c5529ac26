"""The model-free baselines: plain SB3 off-policy algorithms started from the same N_e GP bootstrap episodes.

The paper's stand-alone DDPG (§5.2, Algorithm 1 steps 1–2) also starts from the N_e GP bootstrap episodes.
:func:`make_baseline` builds the algorithm and plays those episodes (the same sequences RTDDPG draws for
the same ``seed``) into its replay buffer, so that ``model.learn((N_ep − N_e) · N_c)`` afterwards
(:func:`baseline_timesteps`) is the fair comparison with ``RTDDPG(...).learn(N_ep · N_c)``: identical
first N_e episodes (they are in the env's ``Monitor``) and updates from episode N_e + 1 on.

- ``DDPG`` (:func:`make_ddpg_baseline`, the paper's baseline) has RT's policy architecture and DDPG settings
  on the same env (:func:`baseline_settings`: ``FWMAV-v0``'s Table 1, else the generic defaults): identical
  actor/critic initialisation and DDPG updates.
- Any other algorithm (the experiments use SB3's ``TD3`` and ``SAC``, not in the paper) has SB3's defaults
  except the update schedule it shares with the DDPG baseline (:data:`SCHEDULE_KEYS`: on the drone 30
  gradient steps after every episode, no warm-up of random actions — the bootstrap episodes are the
  warm-up) and the
  exploration noise: the DDPG baseline's N(0, 0.1²) on the scaled action for a deterministic actor (TD3,
  whose SB3 default is no noise: it would then explore only through the bootstrap episodes), none for the
  algorithms of :data:`NOISE_FREE` (SAC, SB3's default: its stochastic policy explores).
"""

from __future__ import annotations

import inspect
from typing import Any

import numpy as np
from stable_baselines3 import DDPG, SAC
from stable_baselines3.common.base_class import maybe_make_env
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.type_aliases import GymEnv

from sb3_twinning.common import defaults
from sb3_twinning.common.bootstrap import BootstrapFn, bootstrap_sequences
from sb3_twinning.common.noise import resolve_action_noise
from sb3_twinning.common.rt_env import time_limit
from sb3_twinning.common.seeding import bootstrap_rng
from sb3_twinning.common.settings import default_settings, unwrapped_env
from sb3_twinning.common.validation import check_count, check_ddpg_settings

#: The settings of the update schedule every baseline shares with RT on the same env: learning from the
#: first step of ``learn`` (SB3's ``learning_starts=100`` would fly random actions first; the bootstrap
#: replaces that warm-up), updates after every episode, ``gradient_steps`` of them (the paper's drone: n_a =
#: n_q = 30; any other env: one per env step).
SCHEDULE_KEYS: tuple[str, ...] = ("learning_starts", "train_freq", "gradient_steps")
#: Algorithms whose ``action_noise="default"`` is no noise (SB3's default): SAC explores with its
#: stochastic policy.
NOISE_FREE: tuple[type[OffPolicyAlgorithm], ...] = (SAC,)


def episode_length(model: OffPolicyAlgorithm) -> int:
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


def baseline_timesteps(
    episodes: int, episode_length: int, n_bootstrap_episodes: int = defaults.N_BOOTSTRAP
) -> int:
    """Steps the baseline still learns for so that, with its pre-filled bootstrap, it flies ``episodes``.

    :func:`make_baseline` already played the N_e bootstrap episodes, so the comparison with an RT run of
    ``episodes · N_c`` steps is ``learn((episodes − N_e) · N_c)``.

    :param episodes: total real episodes, bootstrap included (> N_e).
    :param episode_length: N_c, steps per episode.
    :param n_bootstrap_episodes: N_e.
    """
    if episodes <= n_bootstrap_episodes:
        raise ValueError(
            f"episodes must exceed the {n_bootstrap_episodes} bootstrap episodes, got {episodes!r}"
        )
    return (int(episodes) - int(n_bootstrap_episodes)) * int(episode_length)


def baseline_settings(algorithm: type[OffPolicyAlgorithm], env: GymEnv | None = None) -> dict[str, Any]:
    """The constructor settings of a baseline on ``env``, before the caller's overrides: RT's on that env
    (:func:`~sb3_twinning.common.settings.default_settings`: the env's recommendation, e.g. ``FWMAV-v0``'s
    Table 1, else the generic defaults).

    :param algorithm: ``DDPG`` (or a subclass): RT's DDPG settings and policy architecture; any other SB3
        off-policy algorithm: its own defaults with RT's update schedule (:data:`SCHEDULE_KEYS`).
    :param env: the env (a gymnasium env or a VecEnv), or None: the generic defaults.
    """
    settings, _ = default_settings(unwrapped_env(env))
    if issubclass(algorithm, DDPG):
        ddpg = {key: settings[key] for key in defaults.DDPG_KWARGS}
        net_arch = {key: list(value) for key, value in settings["net_arch"].items()}
        return {**ddpg, "policy_kwargs": {"net_arch": net_arch, "n_critics": defaults.DDPG_N_CRITICS}}
    return {key: settings[key] for key in SCHEDULE_KEYS}


def _checked_value(algorithm: type[OffPolicyAlgorithm], settings: dict[str, Any], name: str) -> Any:
    """A setting as the algorithm will use it: given, or the algorithm's constructor default."""
    if name in settings:
        return settings[name]
    return inspect.signature(algorithm.__init__).parameters[name].default


def make_baseline(
    algorithm: type[OffPolicyAlgorithm],
    env: GymEnv | str,
    seed: int | None = None,
    n_bootstrap_episodes: int | None = None,
    bootstrap_actions: BootstrapFn | None = None,
    action_noise: ActionNoise | str | None = "default",
    episode_steps: int | None = None,
    **kwargs: Any,
) -> OffPolicyAlgorithm:
    """A plain SB3 off-policy algorithm whose replay buffer holds the N_e GP bootstrap episodes.

    :param algorithm: the SB3 class (``DDPG``, ``TD3``, ``SAC``, ...); its settings: :func:`baseline_settings`.
    :param env: env id or instance (as for SB3).
    :param seed: seed (the bootstrap sequences are the ones ``RTDDPG(seed=seed)`` uses).
    :param n_bootstrap_episodes: N_e; None: RT's on this env (5, Table 1 and the generic default alike).
    :param bootstrap_actions: as in RTDDPG; default GP sequences.
    :param action_noise: ``"default"`` (N(0, 0.1²) on the scaled action, as RTDDPG; no noise for the
        algorithms of :data:`NOISE_FREE`), None or an ActionNoise.
    :param episode_steps: N_c; inferred from the env when None.
    :param kwargs: overrides of the settings or further arguments of ``algorithm``.
    """
    env = maybe_make_env(env, 0)
    settings = {**baseline_settings(algorithm, env), **kwargs}
    if n_bootstrap_episodes is None:
        n_bootstrap_episodes = int(default_settings(unwrapped_env(env))[0]["n_bootstrap_episodes"])
    keys = ("learning_rate", "buffer_size", "batch_size", "tau", "gamma", "gradient_steps")
    check_ddpg_settings(*(_checked_value(algorithm, settings, k) for k in keys))
    model = algorithm("MlpPolicy", env, seed=seed, **settings)
    if isinstance(action_noise, str) and action_noise == "default" and issubclass(algorithm, NOISE_FREE):
        action_noise = None
    model.action_noise = resolve_action_noise(action_noise, int(model.action_space.shape[0]))
    play_bootstrap(model, seed, n_bootstrap_episodes, bootstrap_actions, episode_steps)
    return model


def play_bootstrap(
    model: OffPolicyAlgorithm,
    seed: int | None,
    n_bootstrap_episodes: int = defaults.N_BOOTSTRAP,
    bootstrap_actions: BootstrapFn | None = None,
    episode_steps: int | None = None,
) -> None:
    """Play the N_e bootstrap episodes RTDDPG(seed=seed) starts with into ``model``'s replay buffer.

    :param model: the off-policy model (its env is reset first).
    :param seed: the seed of the bootstrap sequences (:func:`~sb3_twinning.common.seeding.bootstrap_rng`).
    :param n_bootstrap_episodes: N_e (0: nothing is played).
    :param bootstrap_actions: as in RTDDPG; default GP sequences.
    :param episode_steps: N_c; inferred from the env when None.
    :raises ValueError: if ``n_bootstrap_episodes`` is not an integer >= 0.
    """
    if check_count("n_bootstrap_episodes", n_bootstrap_episodes, 0) == 0:
        return
    length = episode_length(model) if episode_steps is None else int(episode_steps)
    sequences = bootstrap_sequences(
        bootstrap_actions, bootstrap_rng(seed), int(n_bootstrap_episodes), length, model.action_space
    )
    prefill_replay_buffer(model, sequences)


class BootstrappedDDPG(DDPG):
    """SB3's ``DDPG`` that plays the N_e GP bootstrap episodes into its replay buffer when it is built: the
    paper's baseline as a class, for tools that build models from hyperparameters (rl-zoo3's ``train`` and
    ``-optimize``: ``python -m sb3_twinning.zoo train --algo ddpg_bootstrap``). The settings are the caller's
    (SB3's DDPG defaults otherwise; the shipped ``ddpg_bootstrap.yml`` holds RT's); the exploration noise is
    ``action_noise`` as in DDPG (None: no noise). ``learn((N_ep − N_e) · N_c)`` then flies N_ep episodes in
    all, as :func:`make_ddpg_baseline` followed by :func:`baseline_timesteps`.

    :param policy: as in DDPG.
    :param env: as in DDPG.
    :param n_bootstrap_episodes: N_e.
    :param bootstrap_actions: as in RTDDPG; default GP sequences.
    :param kwargs: DDPG's other arguments.
    """

    def __init__(
        self,
        policy: Any,
        env: GymEnv | str,
        n_bootstrap_episodes: int = defaults.N_BOOTSTRAP,
        bootstrap_actions: BootstrapFn | None = None,
        **kwargs: Any,
    ) -> None:
        super().__init__(policy, env, **kwargs)
        self.n_bootstrap_episodes = n_bootstrap_episodes
        if kwargs.get("_init_setup_model", True) and self.env is not None:  # not while load() rebuilds it
            play_bootstrap(self, self.seed, n_bootstrap_episodes, bootstrap_actions)


def make_ddpg_baseline(env: GymEnv | str, seed: int | None = None, **kwargs: Any) -> DDPG:
    """Plain ``DDPG`` with RT's settings whose replay buffer holds the N_e GP bootstrap episodes: the paper's
    baseline, :func:`make_baseline` with ``DDPG``.

    :param env: env id or instance (as for SB3).
    :param seed: seed (the bootstrap sequences are the ones ``RTDDPG(seed=seed)`` uses).
    :param kwargs: the other arguments of :func:`make_baseline` (``n_bootstrap_episodes``, ``action_noise``,
        ..., overrides of the DDPG settings).
    """
    model = make_baseline(DDPG, env, seed, **kwargs)
    assert isinstance(model, DDPG)
    return model


def prefill_replay_buffer(model: OffPolicyAlgorithm, sequences: np.ndarray) -> None:
    """Play open-loop action sequences in ``model.env`` and store the transitions like SB3's rollout does.

    :param model: the off-policy model (its env is reset first).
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
