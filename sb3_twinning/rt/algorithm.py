"""RTAlgorithm: reinforcement twinning (paper §3, Algorithm 1) around SB3's DDPG or TD3, implemented once.

:class:`RTAlgorithm` is an ``OffPolicyAlgorithm`` subclass meant to come first in the bases of an RT
algorithm, before the SB3 algorithm it extends: ``RTDDPG(RTAlgorithm, DDPG)``,
``RTTD3(RTAlgorithm, TD3)``. Everything RT-specific lives here (acting with the bootstrap sequences,
recording episodes, the RT callbacks, the gating of ``train()``, save/load of the RT state); the model-free
update (step 2) is the SB3 algorithm's ``train()``, unchanged.

One iteration of Algorithm 1 is one real episode. With ``train_freq=(1, "episode")`` SB3's off-policy
loop gives the order below; the RT steps live in callbacks (``sb3_twinning.callbacks``) that
:meth:`RTAlgorithm.learn` puts in front of the user's callbacks (see ``docs/rtddpg.md``):

1. ``collect_rollouts``: ``on_rollout_start`` → [referee, step 7, of the previous episode] → N_c steps of
   the live actor (or of the GP bootstrap sequence) with ``on_step`` after each; every transition goes
   into the replay buffer D_R and into the episode recorder (step 1) → ``on_rollout_end`` →
   [twin assimilation, steps 3–4] → [model-based policy update, steps 5–6].
2. ``train()``: the model-free updates of critic and actor (step 2; DDPG: n_a = n_q updates of both, eq. 9).
3. The next ``on_rollout_start`` (or ``on_training_end`` after the last episode) runs the referee (step 7):
   both policies are evaluated in the twin after both updates, switch/clone are applied to
   :class:`~sb3_twinning.rt.policies.RTPolicy`, and one TensorBoard row is written for the episode.

Steps 2 and 3–6 are independent (different weights), so running 3–6 before 2 is the same algorithm.
"""

from __future__ import annotations

import functools
import io
import pickle
import time
import warnings
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar, TypeVar

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.base_class import maybe_make_env
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, ConvertCallback
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, Schedule
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper, VecMonitor

from sb3_twinning.callbacks import ModelBasedUpdateCallback, RefereeCallback, TwinAssimilationCallback
from sb3_twinning.common import defaults
from sb3_twinning.common.assimilation_buffer import AssimilationBuffer
from sb3_twinning.common.bootstrap import BootstrapFn, bootstrap_sequences
from sb3_twinning.common.critic_q import MeanQMonitor
from sb3_twinning.common.episode import EpisodeRecorder, PendingEpisode, non_finite_entries
from sb3_twinning.common.health import ModelBasedHealth
from sb3_twinning.common.model_based import CriticTerminalValue, ModelBasedConfig, replay_observations
from sb3_twinning.common.noise import resolve_action_noise
from sb3_twinning.common.policy_types import MODEL_BASED, POLICY_TYPES
from sb3_twinning.common.referee import Referee, RefereeConfig
from sb3_twinning.common.rt_env import check_rt_env, check_rt_spaces, time_limit
from sb3_twinning.common.seeding import guard_rng, rt_rngs, starts_rng
from sb3_twinning.common.settings import default_settings, unwrapped_env
from sb3_twinning.common.twin import DigitalTwin, PolicyObjective, safe_predicted_cost
from sb3_twinning.common.twin_start import DefaultTwinProvider, resolve_twin
from sb3_twinning.common.validation import check_count, check_ddpg_settings
from sb3_twinning.rt.policies import MlpPolicy, RTPolicy
from sb3_twinning.rt.save_file import RTState, check_save_file
from sb3_twinning.twins.box import box_twin_factory

SelfRTAlgorithm = TypeVar("SelfRTAlgorithm", bound="RTAlgorithm")

#: ``mode`` values: full reinforcement twinning, or the model-based branch alone (Alg. 1 steps 1, 3–6).
MODES = ("rt", "model_based")
#: Bootstrap actions drawn per episode for an env whose episode length is unknown (no TimeLimit, no twin
#: of its own): its episodes end when the env says so.
UNKNOWN_LENGTH_BOOTSTRAP_STEPS = 1000
#: Key of ``info`` holding the state the twin is fitted to (``FWMAV-v0``: the cycle-averaged state);
#: environments without it contribute their observations.
STATE_INFO_KEY = "state"
#: The info key of a step whose data stand in for a state the system lost (``FWMAV-v0`` sets it when the
#: drone leaves its valid range): such an episode is not assimilated.
DIVERGED_INFO_KEY = "diverged"
#: RT's counts and their minima (:func:`~sb3_twinning.common.validation.check_count`: an int, 5.0 is refused).
COUNT_SETTINGS = (
    ("n_bootstrap_episodes", 0),
    ("assimilation_size", 1),
    ("n_twin_iterations", 0),
    ("n_mb_iterations", 0),
)
#: ``non_finite`` values: what a transition with a non-finite observation or reward does (see RTAlgorithm).
NON_FINITE = ("raise", "skip")


def check_non_finite(value: Any) -> str:
    """``value`` if it is one of :data:`NON_FINITE`, else a ValueError naming it.

    :param value: the ``non_finite`` option.
    """
    if not isinstance(value, str) or value not in NON_FINITE:
        raise ValueError(f"non_finite must be one of {NON_FINITE}, got {value!r}")
    return value


def _is_policy_spec(policy: Any, aliases: dict[str, type[BasePolicy]]) -> bool:
    return (isinstance(policy, str) and policy in aliases) or (
        isinstance(policy, type) and issubclass(policy, BasePolicy)
    )


def _observed(observation: np.ndarray, info: dict[str, Any]) -> dict[str, Any]:
    """What a step gives RT: the observation, and the twin's state when ``info`` has it (by name)."""
    state = {f"info[{STATE_INFO_KEY!r}]": info[STATE_INFO_KEY]} if STATE_INFO_KEY in info else {}
    return {"observation": observation, **state}


def _close_monitored_episode(venv: VecEnv, info: dict[str, Any]) -> None:
    """Close the running episode in the monitors of ``venv`` as their step closes one the env ends (SB3's
    ``Monitor.step`` and ``VecMonitor.step_wait``): its return, length and time are recorded (and written to
    their file) and ``info["episode"]`` is set to the summary SB3 reads (the outermost monitor's, as after a
    step). Reachable: the gym ``Monitor`` wrappers of a ``DummyVecEnv``'s env and the ``VecMonitor`` wrappers
    (a ``Monitor`` inside a ``SubprocVecEnv`` is not: it drops the episode at the reset).

    :param venv: the training VecEnv (one env).
    :param info: the info of the episode's last step (updated in place).
    """
    vec_monitors: list[VecMonitor] = []
    while isinstance(venv, VecEnvWrapper):
        if isinstance(venv, VecMonitor):
            vec_monitors.append(venv)
        venv = venv.venv
    monitors: list[Monitor] = []
    for env in getattr(venv, "envs", ())[:1]:
        while isinstance(env, gym.Wrapper):
            if isinstance(env, Monitor):
                monitors.append(env)
            env = env.env
    for monitor in reversed(monitors):  # the innermost first, as a step returns through them
        episode_return, length = sum(monitor.rewards), len(monitor.rewards)
        elapsed = time.time() - monitor.t_start
        summary: dict[str, Any] = {"r": round(episode_return, 6), "l": length, "t": round(elapsed, 6)}
        summary.update({key: info[key] for key in monitor.info_keywords})
        monitor.episode_returns.append(episode_return)
        monitor.episode_lengths.append(length)
        monitor.episode_times.append(elapsed)
        summary.update(monitor.current_reset_info)
        if monitor.results_writer:
            monitor.results_writer.write_row(summary)
        monitor.needs_reset = True
        info["episode"] = summary
    for vec_monitor in reversed(vec_monitors):
        summary = {
            "r": vec_monitor.episode_returns[0],
            "l": vec_monitor.episode_lengths[0],
            "t": round(time.time() - vec_monitor.t_start, 6),
        }
        summary.update({key: info[key] for key in vec_monitor.info_keywords})
        vec_monitor.episode_count += 1
        vec_monitor.episode_returns[0] = 0
        vec_monitor.episode_lengths[0] = 0
        if vec_monitor.results_writer:
            vec_monitor.results_writer.write_row(summary)
        info["episode"] = summary


class RTAlgorithm(OffPolicyAlgorithm):
    """Reinforcement twinning: a model-free actor-critic (the SB3 base) + adjoint optimisation in a twin.

    ``RT<algo>("FWMAV-v0")`` (env first) and ``RT<algo>("RTPolicy", env)`` (SB3 order) both work. The
    off-policy arguments are SB3's; those left at None come from the env if it recommends settings
    (``FWMAV-v0``: the paper's Table 1, :data:`~sb3_twinning.common.defaults.PAPER_SETTINGS`), else from the
    generic defaults (:data:`~sb3_twinning.common.defaults.GENERIC_SETTINGS`: SB3-like, one update per env
    step); :attr:`settings_source` says which. ``gradient_steps=-1`` is SB3's "as many updates as env steps
    in the rollout", i.e. one update per step of the real episode. RT arguments (None: from the same
    source):

    :param twin: the digital twin (a :class:`~sb3_twinning.common.twin.DigitalTwin`) or a zero-argument factory
        returning one (a picklable factory lets ``save`` store only the twin's state). Default: the env's own
        (``env.unwrapped.default_twin``; for ``FWMAV-v0`` the M3 ``FWMAVTwin`` of its config); required
        for envs without one.
    :param twin_start: ``"as_given"`` (keep the twin's weights: for the default FWMAV twin its seeded
        near-zero start, paper case 2), ``"random"`` (w_p ~ N(0, 1e-3²) from ``seed``), ``"offline"`` (default
        FWMAV twin only: calibrated on the GP trajectory database, paper case 1), or the path of a file:
        a twin file from ``sb3_twinning.envs.fwmav.twin_io.save_twin`` (``.json``; for a user twin only its
        ``weights`` are read), a ``.npy`` weight array or a ``.npz`` with ``weights``.
    :param twin_kwargs: options of the env's default twin (``FWMAV-v0``: ``FWMAVTwin``'s, e.g. ``init_scale``,
        ``lr``, ``policy_lr``), or of the generic polynomial twin an env without a twin of its own gets
        (:func:`sb3_twinning.twins.box.box_twin_factory`: ``horizon``, ``degree``, ``reward`` (a name of
        ``KNOWN_REWARDS``, e.g. ``"pendulum"``, or None to fit a polynomial reward), ``termination`` (a
        :class:`~sb3_twinning.twins.reward.SymbolicTermination` or a name of ``KNOWN_TERMINATIONS``, e.g.
        ``"inverted_pendulum"``; None: the twin's episodes last the horizon), ``fit_window``, ``lr``,
        ``policy_lr``, ``dt``, ...); refused when ``twin`` is given.
    :param mode: ``"rt"`` (full Algorithm 1) or ``"model_based"`` (the model-based actor is always live and
        the model-free branch never updates; steps 1, 3–6). The model-free baseline is plain DDPG:
        :func:`~sb3_twinning.common.baseline.make_ddpg_baseline`.
    :param n_bootstrap_episodes: N_e, first episodes that act with GP action sequences (fill D_R and D_A).
    :param bootstrap_actions: ``f(rng, n, episode_length, low, high) -> (n, episode_length, action_dim)`` physical actions;
        default :func:`sb3_twinning.common.gp_actions.gp_action_sequences`.
    :param assimilation_size: N_e, trajectories in the assimilation buffer.
    :param assimilation_strategy: ``"max_variance"`` (eq. 7) or ``"min_error"``.
    :param n_twin_iterations: n_G, ADAM iterations of the twin fit per episode.
    :param n_mb_iterations: n_mb, ADAM iterations of the model-based policy per episode.
    :param referee: :class:`~sb3_twinning.common.referee.RefereeConfig` or a dict of its fields.
    :param model_based: the model-based branch's options beyond the paper's update
        (:class:`~sb3_twinning.common.model_based.ModelBasedConfig` or a dict of its fields: start states from
        the replay buffer, the critic's terminal value, the update's horizon, the referee's held-out starts);
        None: the env's recommendation (``FWMAV-v0``: the paper's update) or the generic default, which falls
        back to the paper's update for a twin without
        :attr:`~sb3_twinning.common.twin.DigitalTwin.supports_objectives`.
    :param action_noise: SB3 action noise; ``"default"`` is N(0, 0.1²) per action on the scaled action,
        None disables exploration noise. The GP bootstrap episodes are never noised.
    :param policy_kwargs: the policy's arguments; default the settings' ``net_arch`` (FWMAV-v0: the eq. 6
        actor and the §3.2 critic; generic: 64 × 64 and 400 × 300) with :attr:`default_n_critics` critics
        (any ``net_arch["pi"]`` is accepted, see :class:`~sb3_twinning.rt.policies.RTPolicy`).
    :param non_finite: what a transition whose observation, reward or ``info["state"]`` has a non-finite
        entry does: ``"raise"`` (default) refuses it with a ValueError naming the env step, the real episode
        and the entries; ``"skip"`` leaves it out of the replay buffer, keeps its episode from the twin (the
        episode is invalid: ``rt/real_episode_invalid``), warns and counts it (``rt/skipped_transitions``).
        After a non-finite reward or ``info["state"]`` the episode goes on; after a non-finite observation the
        policy has nothing to act on, so the episode ends at that step as SB3 ends a truncated one (the env's
        ``Monitor``, SB3's episode count and RT's count it) and the env is reset (``docs/rtddpg.md``, "Non-finite
        data"). Either way no non-finite value reaches the weights. Always refused, in both modes: a
        non-finite first observation (after a reset: there is no transition to skip) and a non-finite action
        (it never reaches the env). The model-free baselines are plain SB3, which checks nothing: wrap their
        env in SB3's ``VecCheckNan(venv, raise_exception=True)``.
    :param algorithm_kwargs: further arguments of the SB3 algorithm (``replay_buffer_class``,
        ``replay_buffer_kwargs``, ``optimize_memory_usage``, ``n_steps``; TD3's ``policy_delay``, ...).

    The model-free updates start after the first episode that follows the bootstrap (the same point as in
    the baseline, whose replay buffer is pre-filled with the same bootstrap episodes). ``save``/``load`` keep
    the whole RT state (both actors, critic(s) and targets, twin state, assimilation buffer, referee, live
    flag, pending episode and the global RNG states, which ``load`` restores); the replay buffer follows
    SB3's convention (``save_replay_buffer``/``load_replay_buffer``).
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"RTPolicy": RTPolicy, "MlpPolicy": MlpPolicy}
    policy: RTPolicy
    #: Critics of the default ``policy_kwargs`` (DDPG: one; TD3 overrides with two).
    default_n_critics: ClassVar[int] = defaults.DDPG_N_CRITICS

    def __init__(
        self,
        policy: str | type[RTPolicy] | GymEnv = "RTPolicy",
        env: GymEnv | str | None = None,
        learning_rate: float | Schedule | None = None,
        buffer_size: int | None = None,
        learning_starts: int | None = None,
        batch_size: int | None = None,
        tau: float | None = None,
        gamma: float | None = None,
        train_freq: int | tuple[int, str] | None = None,
        gradient_steps: int | None = None,
        action_noise: ActionNoise | str | None = "default",
        twin: DigitalTwin | Callable[[], DigitalTwin] | None = None,
        twin_start: str | Path = "as_given",
        twin_kwargs: dict[str, Any] | None = None,
        mode: str = "rt",
        n_bootstrap_episodes: int | None = None,
        bootstrap_actions: BootstrapFn | None = None,
        assimilation_size: int | None = None,
        assimilation_strategy: str = "max_variance",
        n_twin_iterations: int | None = None,
        n_mb_iterations: int | None = None,
        referee: RefereeConfig | dict[str, Any] | None = None,
        model_based: ModelBasedConfig | dict[str, Any] | None = None,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        non_finite: str = "raise",
        _init_setup_model: bool = True,
        **algorithm_kwargs: Any,
    ) -> None:
        name = type(self).__name__
        if env is None and not _is_policy_spec(policy, self.policy_aliases):
            policy, env = "RTPolicy", policy
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        check_non_finite(non_finite)
        env = maybe_make_env(env, verbose) if env is not None else None
        if env is not None and _init_setup_model:
            check_rt_spaces(env, name)
        given = {
            "learning_rate": learning_rate,
            "buffer_size": buffer_size,
            "learning_starts": learning_starts,
            "batch_size": batch_size,
            "tau": tau,
            "gamma": gamma,
            "train_freq": train_freq,
            "gradient_steps": gradient_steps,
            "n_bootstrap_episodes": n_bootstrap_episodes,
            "assimilation_size": assimilation_size,
            "n_twin_iterations": n_twin_iterations,
            "n_mb_iterations": n_mb_iterations,
        }
        settings, self.settings_source = default_settings(unwrapped_env(env))
        chosen = {key: settings[key] if value is None else value for key, value in given.items()}
        check_ddpg_settings(
            *(
                chosen[k]
                for k in ("learning_rate", "buffer_size", "batch_size", "tau", "gamma", "gradient_steps")
            )
        )
        for setting, minimum in COUNT_SETTINGS:
            check_count(setting, chosen[setting], minimum)
        train_freq = chosen["train_freq"]
        train_freq = tuple(train_freq) if isinstance(train_freq, list) else train_freq  # YAML lists
        if _init_setup_model and train_freq != (1, "episode"):
            raise ValueError(
                f"RT runs once per real episode: train_freq must be (1, 'episode'), got {train_freq!r}"
            )
        if policy_kwargs is None:
            policy_kwargs = {
                "net_arch": {k: list(v) for k, v in settings["net_arch"].items()},
                "n_critics": self.default_n_critics,
            }
        super().__init__(
            policy=policy,
            env=env,
            learning_rate=chosen["learning_rate"],
            buffer_size=chosen["buffer_size"],
            learning_starts=chosen["learning_starts"],
            batch_size=chosen["batch_size"],
            tau=chosen["tau"],
            gamma=chosen["gamma"],
            train_freq=train_freq,
            gradient_steps=chosen["gradient_steps"],
            action_noise=None,
            tensorboard_log=tensorboard_log,
            policy_kwargs=dict(policy_kwargs),
            verbose=verbose,
            seed=seed,
            device=device,
            _init_setup_model=False,
            **algorithm_kwargs,
        )
        expected = self.policy_aliases["RTPolicy"]
        if not issubclass(self.policy_class, expected):
            raise ValueError(
                f"{name} needs an {expected.__name__} (or 'RTPolicy'/'MlpPolicy'), got {self.policy_class!r}"
            )
        self.mode = mode
        self.non_finite = non_finite
        self.n_skipped_transitions = 0
        self.n_bootstrap_episodes = int(chosen["n_bootstrap_episodes"])
        self.n_twin_iterations = int(chosen["n_twin_iterations"])
        self.n_mb_iterations = int(chosen["n_mb_iterations"])
        self.referee_defaults: dict[str, Any] = dict(settings["referee"])
        self.referee = Referee(RefereeConfig.of(referee, self.referee_defaults))
        self.model_based = ModelBasedConfig.of(
            settings["model_based"] if model_based is None else model_based
        )
        self._model_based_given = model_based is not None
        self._starts_rng = starts_rng(seed)
        self._guard_rng = guard_rng(seed)
        self.assimilation_buffer = AssimilationBuffer(int(chosen["assimilation_size"]), assimilation_strategy)
        self.twin: DigitalTwin | None = None
        self.twin_factory: Callable[[], DigitalTwin] | None = None
        self.n_real_episodes = 0
        self.pending_episode: PendingEpisode | None = None
        self._recorder = EpisodeRecorder()
        self._episode_start_state: np.ndarray | None = None
        self._last_action: np.ndarray | None = None
        self._bootstrap_sequences: np.ndarray | None = None
        self.twin_kwargs = dict(twin_kwargs or {})
        self.episode_steps = 0
        self.log_interval: int | None = 1
        self.mb_health = ModelBasedHealth()
        if _init_setup_model:
            self._init_rt(action_noise, twin, twin_start, bootstrap_actions)
            self._setup_model()
            if self.mode == "model_based":
                self.policy.set_live(MODEL_BASED)

    # -- construction -----------------------------------------------------------------------------
    def _init_rt(
        self,
        action_noise: ActionNoise | str | None,
        twin: DigitalTwin | Callable[[], DigitalTwin] | None,
        twin_start: str | Path,
        bootstrap_actions: BootstrapFn | None,
    ) -> None:
        """Resolve the twin, its start, the exploration noise and the bootstrap sequences."""
        if self.env is None:
            raise ValueError(
                f"{type(self).__name__} needs an environment (an env id or a gymnasium/VecEnv instance)"
            )
        check_rt_env(self.env)
        action_dim = int(self.action_space.shape[0])
        self.action_noise = resolve_action_noise(action_noise, action_dim)

        rng_twin, rng_bootstrap = rt_rngs(self.seed)
        steps = time_limit(self.env)
        fallback = functools.partial(  # on the spaces the agent sees (after observation/action wrappers)
            box_twin_factory,
            episode_length=steps,
            observation_space=self.observation_space,
            action_space=self.action_space,
        )
        self.twin, self.twin_factory = resolve_twin(
            self.env, twin, twin_start, self.seed, rng_twin, fallback, self.twin_kwargs
        )
        if not (
            self.model_based.is_papers
            or self.twin.supports_objectives
            or getattr(self, "_model_based_given", True)
        ):
            # the defaults' options need what this twin does not have: the paper's update (docs/any-env.md)
            self.model_based = ModelBasedConfig()
        self._check_model_based(self.model_based)
        if self.twin.action_dim != action_dim:
            raise ValueError(f"twin.action_dim = {self.twin.action_dim} but the env has {action_dim} actions")
        own_twin = isinstance(self.env.get_attr("unwrapped")[0], DefaultTwinProvider)
        # the env's episode length: its TimeLimit, else (an env with its own twin) the twin's horizon, else unknown
        self.episode_steps = steps or (int(self.twin.horizon) if own_twin else 0)

        if self.n_bootstrap_episodes > 0:
            self._bootstrap_sequences = bootstrap_sequences(
                bootstrap_actions,
                rng_bootstrap,
                self.n_bootstrap_episodes,
                self.episode_steps or UNKNOWN_LENGTH_BOOTSTRAP_STEPS,
                self.action_space,
            )

    # -- step 1: acting and recording ---------------------------------------------------------------
    @property
    def in_bootstrap(self) -> bool:
        """The running episode acts with a GP bootstrap sequence."""
        return self.n_real_episodes < self.n_bootstrap_episodes

    def _sample_action(
        self, learning_starts: int, action_noise: ActionNoise | None = None, n_envs: int = 1
    ) -> tuple[np.ndarray, np.ndarray]:
        if self.in_bootstrap:
            assert self._bootstrap_sequences is not None
            sequence = self._bootstrap_sequences[self.n_real_episodes]
            k = len(self._recorder)
            if k >= len(sequence):
                known = (
                    f"its episode length {len(sequence)}"
                    if self.episode_steps
                    else (
                        f"the {len(sequence)} bootstrap actions drawn for an env whose episode length is unknown; wrap it "
                        "in gymnasium.wrappers.TimeLimit"
                    )
                )
                spec = self.env.get_attr("spec")[0]
                name = spec.id if spec is not None else type(self.env.get_attr("unwrapped")[0]).__name__
                raise ValueError(
                    f"bootstrap episode {self.n_real_episodes + 1} of {name} is longer than {known}"
                )
            action = sequence[k][None].astype(self.action_space.dtype)
            buffer_action = self.policy.scale_action(action)
        else:
            action, buffer_action = super()._sample_action(learning_starts, action_noise, n_envs)
        self._last_action = np.asarray(action[0], dtype=np.float64)
        self._check_action()
        return action, buffer_action

    def _step_label(self, step: int) -> str:
        """``"env step 25 (step 5 of real episode 3)"``: env step ``step``, the next one of the running episode.

        :param step: the env step count (SB3's ``num_timesteps`` once the step is taken).
        """
        return f"env step {step} (step {len(self._recorder) + 1} of real episode {self.n_real_episodes + 1})"

    def _check_action(self) -> None:
        """A ValueError, before the env sees it, for a non-finite action, naming the step and its cause."""
        bad = non_finite_entries({"action": self._last_action})
        if not bad:
            return
        assert self._last_obs is not None
        source = "the bootstrap sequence" if self.in_bootstrap else f"the {self.policy.live} actor"
        observation = non_finite_entries({"observation": self._last_obs[0]})  # type: ignore[index]
        weights = non_finite_entries({"weights": self.policy.flat_weights(self.policy.live)})
        cause = (
            f"it acted on {observation}" if observation else ("its weights are not finite" if weights else "")
        )
        where = self._step_label(self.num_timesteps + 1)
        raise ValueError(
            f"{type(self).__name__}: {source} chose a non-finite action at {where}: {bad}"
            f"{'; ' + cause if cause else ''}; it is not sent to the env"
        )

    def _store_transition(
        self,
        replay_buffer: Any,
        buffer_action: np.ndarray,
        new_obs: Any,
        reward: np.ndarray,
        dones: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        """SB3's ``_store_transition`` for a finite transition, and the step recorded for the twin (and counted
        for a twin that learns the env's termination, ``DigitalTwin.observe_step``); a transition
        with non-finite data raises or, with ``non_finite="skip"``, is left out of the replay buffer: after a
        non-finite reward or state the episode goes on, after a non-finite observation (the env did not end
        the episode) it ends there (:meth:`_end_episode_early`; ``dones`` is set, in place, so that SB3's
        rollout closes it).

        :param replay_buffer: D_R.
        :param buffer_action: the scaled action.
        :param new_obs: the next observation (the reset one when the episode ended).
        :param reward: the reward.
        :param dones: the episode ended.
        :param infos: the step's info.
        """
        info = infos[0]
        obs_after = info.get("terminal_observation", new_obs[0]) if dones[0] else new_obs[0]
        state_after = info.get(STATE_INFO_KEY, obs_after)
        if self._episode_start_state is None:
            self._episode_start_state = np.asarray(self._last_obs[0], dtype=np.float64)  # type: ignore[index]
        bad = non_finite_entries({**_observed(obs_after, info), "reward": reward[0]})
        if bad:
            self._refuse_transition(bad)
        diverged = bool(info.get(DIVERGED_INFO_KEY, False))
        self._recorder.add(
            self._episode_start_state, self._last_action, float(reward[0]), state_after, diverged
        )
        if bad:  # skipped: out of D_R, and the recorded episode is invalid (not finite)
            ended_by_env = bool(dones[0])
            if not ended_by_env and non_finite_entries({"observation": new_obs[0]}):
                self._end_episode_early(new_obs, dones, infos)
            self._skip_transition(new_obs, dones, ended_by_env=ended_by_env)
            return
        assert self.twin is not None
        self.twin.observe_step(state_after, bool(dones[0]) and not info.get("TimeLimit.truncated", False))
        super()._store_transition(replay_buffer, buffer_action, new_obs, reward, dones, infos)
        if dones[0]:
            self._finish_episode(new_obs)

    def _refuse_transition(self, bad: str) -> None:
        """Raise for a non-finite transition (``non_finite="raise"``), or warn and count it (``"skip"``).

        :param bad: its non-finite entries (:func:`~sb3_twinning.common.episode.non_finite_entries`).
        """
        step = self._step_label(self.num_timesteps)
        where = f"{type(self).__name__}: the env returned non-finite data at {step}"
        if self.non_finite == "raise":
            raise ValueError(
                f"{where}: {bad}; the transition is refused (non_finite='skip' leaves such transitions out of "
                "the replay buffer and their episodes out of the twin)"
            )
        self.n_skipped_transitions += 1
        self.logger.record("rt/skipped_transitions", self.n_skipped_transitions)
        warnings.warn(f"{where}: {bad}; skipped (non_finite='skip')", RuntimeWarning, stacklevel=2)

    def _end_episode_early(self, new_obs: np.ndarray, dones: np.ndarray, infos: list[dict[str, Any]]) -> None:
        """End the running episode at this step (its observation is not finite: the policy has nothing to act
        on) as SB3 ends one the env truncates: ``dones`` is set and the info gets ``terminal_observation`` and
        ``TimeLimit.truncated`` (in place), the env's monitors record the episode and SB3's ``ep_info_buffer``
        gets it; SB3's rollout then counts it (``_episode_num``) and resets the action noise, and
        :meth:`_skip_transition` resets the env.

        :param new_obs: the step's (non-finite) observation.
        :param dones: SB3's ``dones`` of the step.
        :param infos: the step's info.
        """
        assert self.env is not None
        dones[0] = True
        infos[0]["terminal_observation"] = new_obs[0]
        infos[0]["TimeLimit.truncated"] = True
        _close_monitored_episode(self.env, infos[0])
        self._update_info_buffer(infos, dones)  # SB3 read the step's info before: without the episode

    def _skip_transition(self, new_obs: np.ndarray, dones: np.ndarray, ended_by_env: bool) -> None:
        """Go on without storing the transition, from ``new_obs``; an episode :meth:`_end_episode_early` ended
        (``dones`` set, not by the env) goes on from a reset of the env. ``_last_obs`` and ``_last_original_obs``
        (the same: RT refuses ``VecNormalize``) become the observation the next step acts on.

        :param new_obs: the next observation (the reset one when the env ended the episode).
        :param dones: SB3's ``dones`` of the step.
        :param ended_by_env: the env ended the episode at this step.
        """
        assert self.env is not None
        if dones[0] and not ended_by_env:
            new_obs = self.env.reset()  # type: ignore[assignment]
        self._last_obs = self._last_original_obs = new_obs
        if dones[0]:
            self._finish_episode(new_obs)

    def _finish_episode(self, reset_obs: np.ndarray) -> None:
        """Close the real episode: snapshot both actors (weights before the updates), let the twin predict
        the episode it has not seen yet (RVET's pair) and queue steps 3–7."""
        record = self._recorder.finish(bootstrap=self.in_bootstrap, live=self.policy.live)
        self.n_real_episodes += 1
        before = {which: self.policy.flat_weights(which) for which in POLICY_TYPES}
        predicted = None
        if record is not None and not record.bootstrap:
            assert self.twin is not None
            flown = self.policy.get_twin_policy(self.policy.live)
            predicted = safe_predicted_cost(self.twin, flown, record.trajectory)
        self.pending_episode = PendingEpisode(record, before, predicted)
        self._episode_start_state = self._reset_state(reset_obs)

    def _reset_state(self, reset_obs: np.ndarray) -> np.ndarray:
        """The state the next episode starts from; a ValueError (whatever ``non_finite`` says: there is no
        transition to skip) if the reset gave a non-finite observation or state.

        :param reset_obs: the VecEnv's observation after the reset.
        """
        assert self.env is not None
        info = self.env.reset_infos[0] if getattr(self.env, "reset_infos", None) else {}
        state = info.get(STATE_INFO_KEY, reset_obs[0])
        bad = non_finite_entries(_observed(reset_obs[0], info))
        if bad:
            raise ValueError(
                f"{type(self).__name__}: the env's reset after env step {self.num_timesteps} gave real episode "
                f"{self.n_real_episodes + 1} a non-finite start: {bad}; RT cannot act on it"
            )
        return np.asarray(state, dtype=np.float64)

    # -- step 2: the model-free update --------------------------------------------------------------
    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        """Step 2: the SB3 algorithm's update, skipped in model-based mode and until the bootstrap is over.

        Also logs ``rt/mean_q``, the mean of q(e, a) over the critic's mini-batches
        (:class:`~sb3_twinning.common.critic_q.MeanQMonitor`: the critic-loss passes only, over all
        critics), so the update itself is SB3's. Nothing is logged when there was no gradient step.

        :param gradient_steps: updates of this call (SB3 resolves ``gradient_steps=-1`` to the episode's
            length before calling).
        :param batch_size: mini-batch size.
        """
        if self.mode == "model_based" or self.n_real_episodes <= self.n_bootstrap_episodes:
            return
        monitor = MeanQMonitor(self.policy.critic)
        try:
            super().train(gradient_steps, batch_size)
        finally:
            monitor.remove()
        if monitor.values:
            self.logger.record("rt/mean_q", monitor.pop_mean())

    # -- learn ---------------------------------------------------------------------------------------
    # -- steps 5-7: the model-based options ------------------------------------------------------------
    def model_based_objective(self, purpose: str) -> PolicyObjective | None:
        """What the model-based update (``purpose="update"``), the referee's twin costs (``"referee"``) or the
        update's guard (``"guard"``) evaluate under :attr:`model_based`
        (:class:`~sb3_twinning.common.model_based.ModelBasedConfig`); None for the paper's J_a from the twin's
        own start states.

        The update draws its start states from the replay buffer afresh each time (``starts="replay"``), adds
        the model-free critic's terminal value once the model-free branch has trained, and uses its
        ``horizon`` and ``discount``; the referee draws its own start states (``referee_starts="replay"``) and
        evaluates the undiscounted J_a over the twin's horizon, without a terminal value; the guard draws its
        own and evaluates the undiscounted cost over ``guard_horizon`` (None: the real episode's length).

        :param purpose: ``"update"``, ``"referee"`` or ``"guard"``.
        """
        if purpose not in ("update", "referee", "guard"):
            raise ValueError(f"purpose must be 'update', 'referee' or 'guard', got {purpose!r}")
        config, update = self.model_based, purpose == "update"
        assert self.twin is not None
        if purpose == "guard":
            return PolicyObjective(
                starts=self._replay_starts(self._guard_rng),
                horizon=config.guard_horizon or self.episode_steps or None,
            )
        terminal = update and config.terminal_value and self.n_real_episodes > self.n_bootstrap_episodes
        horizon = config.horizon if update else None
        discount = 1.0
        if update:
            discount = (
                config.discount if config.discount is not None else (float(self.gamma) if terminal else 1.0)
            )
        starts = None
        if (config.starts if update else config.referee_starts) == "replay":
            starts = self._replay_starts(self._starts_rng)
        if starts is None and not terminal and horizon is None and discount == 1.0:
            return None
        return PolicyObjective(
            starts=starts,
            horizon=horizon,
            discount=discount,
            terminal=CriticTerminalValue(self.critic, self.policy.mb_actor, self.policy._act)
            if terminal
            else None,
        )

    def _check_model_based(self, config: ModelBasedConfig) -> None:
        """ValueError unless the twin can run ``config``'s update (any but the paper's needs a PolicyObjective).

        :param config: a model-based configuration.
        """
        assert self.twin is not None
        if not config.is_papers and not self.twin.supports_objectives:
            raise ValueError(
                f"model_based={config} needs a twin that optimises a PolicyObjective "
                f"(DigitalTwin.supports_objectives; the polynomial twins do), got {type(self.twin).__name__}"
            )

    def replace_model_based(self, **fields: Any) -> None:
        """Replace fields of the model-based update's configuration (:attr:`model_based`: the given one, or the
        env's default), keeping the others; the tuning keys ``model_based_<field>`` (:mod:`sb3_twinning.tuning`).

        :param fields: fields of :class:`~sb3_twinning.common.model_based.ModelBasedConfig`.
        :raises ValueError: naming an unknown field, a bad value, or an option the twin cannot run.
        """
        known = ModelBasedConfig.__dataclass_fields__
        unknown = sorted(set(fields) - set(known))
        if unknown:
            raise ValueError(f"model_based has no option {unknown}; known: {sorted(known)}")
        config = self.model_based.with_(**fields)
        self._check_model_based(config)
        self.model_based = config
        self._model_based_given = True

    def _replay_starts(self, rng: np.random.Generator) -> np.ndarray | None:
        """``model_based.n_starts`` observations drawn from the replay buffer as the twin's reported states, or
        None while it is empty (or absent).

        :param rng: the generator that draws them (the update's and referee's, or the guard's).
        """
        assert self.twin is not None
        if self.replay_buffer is None:
            return None
        drawn = replay_observations(self.replay_buffer, self.model_based.n_starts, rng)
        return None if drawn is None else self.twin.observation_states(drawn)

    def rt_callbacks(self) -> list[BaseCallback]:
        """The RT steps as callbacks, in running order (the referee first: it closes the previous episode)."""
        return [RefereeCallback(), TwinAssimilationCallback(), ModelBasedUpdateCallback()]

    @classmethod
    def run_name(cls) -> str:
        """The default TensorBoard run name of :meth:`learn`: the class name (``"RTDDPG"``, ``"RTTD3"``)."""
        return cls.__name__

    def learn(
        self: SelfRTAlgorithm,
        total_timesteps: int | None = None,
        callback: MaybeCallback = None,
        log_interval: int = 1,
        tb_log_name: str | None = None,
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfRTAlgorithm:
        """Train with RT; the RT callbacks run before ``callback``.

        :param total_timesteps: environment steps; default N_ep = 250 episodes of ``episode_steps``.
        :param callback: SB3 callback(s) (a callback, a list, or a function ``f(locals, globals) -> bool``).
        :param log_interval: episodes between two log rows (SB3's ``dump_logs``: ``rollout/``, ``time/``,
            ``train/``, ``rt/``, ``twin/``), each written when its episode is closed (after the model-free
            update and the referee) at the step where the episode ended; None: no rows. The default is 1
            (SB3's off-policy default is 4) because the paper's signals (switch, clone, RVET) are per episode.
        :param tb_log_name: TensorBoard run name; default :meth:`run_name`.
        :param reset_num_timesteps: as in SB3 (the bootstrap and RT state are never reset).
        :param progress_bar: show a progress bar.
        """
        assert self.twin is not None
        if total_timesteps is None:
            if not self.episode_steps:
                raise ValueError(
                    "learn() without total_timesteps trains N_ep episodes, but this env's episode length is "
                    "unknown (no TimeLimit): pass total_timesteps"
                )
            total_timesteps = defaults.N_EPISODES * self.episode_steps
        user = callback if isinstance(callback, list) else ([] if callback is None else [callback])
        user = [c if isinstance(c, BaseCallback) else ConvertCallback(c) for c in user]
        if log_interval is not None:
            check_count("log_interval", log_interval, 1, "an integer >= 1 or None")
        self.log_interval = log_interval
        return super().learn(
            total_timesteps=total_timesteps,
            callback=CallbackList(self.rt_callbacks() + user),
            log_interval=None,  # the referee writes the rows (callbacks module docstring)
            tb_log_name=self.run_name() if tb_log_name is None else tb_log_name,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )

    def _setup_learn(
        self,
        total_timesteps: int,
        callback: MaybeCallback = None,
        reset_num_timesteps: bool = True,
        tb_log_name: str = "run",
        progress_bar: bool = False,
    ) -> tuple[int, BaseCallback]:
        """SB3's ``_setup_learn``; (re)starts the episode recorder whenever the env is reset.

        An episode left unfinished by the previous ``learn`` (a callback returned False on one of its steps,
        so SB3 skipped that step's ``_store_transition`` and the episode was never closed) is discarded: the
        env is reset and the next episode is recorded from its start.
        """
        if len(self._recorder) > 0:
            self._last_obs = None
        env_reset = reset_num_timesteps or self._last_obs is None
        result = super()._setup_learn(
            total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar
        )
        if env_reset:
            self._recorder.clear()
            self._episode_start_state = self._reset_state(self._last_obs)  # type: ignore[arg-type]
        return result

    # -- save / load ------------------------------------------------------------------------------------
    @property
    def rt_state(self) -> RTState:
        """The twin's state and the global RNG states as one state dict (saved in ``rt_state.pth``)."""
        return RTState(self)

    def _excluded_save_params(self) -> list[str]:
        """SB3's exclusions, and the twin when its factory rebuilds it at load (its state is in
        :attr:`rt_state`)."""
        return [*super()._excluded_save_params(), *(["twin"] if self.twin_factory is not None else [])]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        """SB3's state dicts (policy, optimisers) and :attr:`rt_state`."""
        state_dicts, variables = super()._get_torch_save_params()
        return [*state_dicts, "rt_state"], variables

    def set_env(self, env: GymEnv, force_reset: bool = True) -> None:
        """SB3's ``set_env``, refusing environments RT cannot train on (:func:`~sb3_twinning.common.rt_env.check_rt_env`).

        :param env: the new environment.
        :param force_reset: as in SB3.
        """
        check_rt_env(self._wrap_env(env, self.verbose))
        super().set_env(env, force_reset)

    @classmethod
    def load(  # type: ignore[override]
        cls: type[SelfRTAlgorithm],
        path: str | Path | io.BufferedIOBase,
        env: GymEnv | None = None,
        **kwargs: Any,
    ) -> SelfRTAlgorithm:
        """SB3's ``load``; a file that is not a whole save of this algorithm raises one ValueError naming it.

        :param path: the ``.zip`` written by :meth:`save` (the suffix may be omitted, as in SB3).
        :param env: the environment to continue on (checked like the constructor's).
        :param kwargs: SB3's ``load`` arguments (``device``, ``custom_objects``, ...) and attributes to change
            (SB3 sets them on the loaded model). ``referee`` (a RefereeConfig or a dict of its fields, as
            rl-zoo3's ``train -i`` passes the YAML's) keeps the saved referee if it has that configuration and
            starts a fresh referee with it otherwise. ``non_finite`` is checked (the saved model keeps its own
            otherwise), ``model_based`` (a ModelBasedConfig or a dict of its fields) replaces the saved options.
        """
        if isinstance(path, (str, Path)):
            check_save_file(path, cls.__name__)
        if "non_finite" in kwargs:  # SB3 sets it on the loaded model unchecked
            check_non_finite(kwargs["non_finite"])
        referee = kwargs.pop("referee", None)
        if "model_based" in kwargs:  # SB3 would set the dict as the attribute
            kwargs["model_based"] = ModelBasedConfig.of(kwargs["model_based"])
        try:
            model = super().load(path, env=env, **kwargs)
        except (zipfile.BadZipFile, EOFError, pickle.UnpicklingError) as exc:  # the bytes, not our code
            raise ValueError(
                f"{path!s} is not a readable {cls.__name__} save file ({type(exc).__name__}: {exc})"
            ) from exc
        if referee is not None:  # a save without referee_defaults is older than the env's referee settings
            config = RefereeConfig.of(referee, getattr(model, "referee_defaults", None))
            if config != model.referee.config:
                model.referee = Referee(config)
        return model

    def _setup_model(self) -> None:
        """SB3's set-up; when ``load`` rebuilds a model whose twin came from a factory, the twin is built again
        (its saved state arrives with :attr:`rt_state`)."""
        super()._setup_model()
        if self.env is not None:
            check_rt_env(self.env)
        if self.twin is None:
            if self.twin_factory is None:
                raise ValueError("the model has neither a twin nor a twin factory; pass twin=... to load()")
            self.twin = self.twin_factory()
