"""The paper's three scenarios (§5.2–5.4) as :class:`~sb3_twinning.experiments.case.Case` objects, and the
job that trains one seed of one method (``docs/experiments.md``).

- ``case1`` (offline twin): RT from the offline-calibrated M3 twin vs the plain-DDPG baseline.
- ``case2`` (online twin from scratch): model-free (DDPG), model-based only, RT with the maximum-variance
  and with the minimum-error assimilation buffer, all from the near-zero M3 twin. Its ablation (run unless
  ``reproduce --no-side-studies``): model-based only without the GP bootstrap, and from a twin start 100×
  wider (:data:`WIDE_TWIN_INIT_SCALE`).
- Cases 1 and 2 also have two model-free baselines the paper does not have, SB3's TD3 and SAC
  (:data:`TD3_BASELINE`, :data:`SAC_BASELINE`): the DDPG baseline's bootstrap and update schedule, SB3's
  defaults otherwise; and a side study (run unless ``reproduce --no-side-studies``) of the DDPG baseline
  and the RT methods with the DDPG settings tuned on FWMAV-v0 (:data:`TUNED_SETTINGS`, docs/tuning.md).
- ``case3`` (biased drone): RT on a drone with mass +33 % or centre of pressure +3 mm, starting from the
  M3 twin calibrated offline on the *unbiased* drone (the same twin as case 1); as a reference for what
  the heavier drone can reach, RT with a twin calibrated offline on the biased drone itself.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.monitor import Monitor

import sb3_twinning  # noqa: F401  (registers FWMAV-v0)
from sb3_twinning.common.baseline import baseline_timesteps
from sb3_twinning.common.defaults import N_BOOTSTRAP
from sb3_twinning.envs.fwmav.config import DEG, FWMAVConfig
from sb3_twinning.experiments.case import BASELINE_KINDS, Case, MethodSpec, SideStudy
from sb3_twinning.experiments.recorder import EpisodeStatsCallback, RowCapture, episode_arrays
from sb3_twinning.experiments.records import check_record
from sb3_twinning.experiments.report import (
    biased_drone_claims,
    offline_twin_claims,
    online_twin_ablation,
    online_twin_claims,
    tuned_settings_check,
)
from sb3_twinning.experiments.runner import Job, ProgressSink
from sb3_twinning.twins.polynomial import PolynomialTwin


def physics_notes(case: Case, twin_file: Path | None) -> list[str]:
    """Findings about a case that explain its results: the accuracy of the offline twin it starts from,
    and for biased drones whether the actions can trim the bias in pitch at all
    (:func:`~sb3_twinning.envs.fwmav.analysis.pitch_authority`) and with which A_off (eq. 4;
    :func:`~sb3_twinning.envs.fwmav.analysis.pitch_trim_offset`).

    :param case: the case.
    :param twin_file: the offline twin file, if the case was run with it.
    :return: Markdown bullet lines.
    """
    from sb3_twinning.envs.fwmav.analysis import cop_moment_at_hover, pitch_authority, pitch_trim_offset

    lines = []
    if twin_file is not None and any(s.twin_start == "unbiased_offline" for s in case.methods.values()):
        acc = offline_twin_accuracy(twin_file)
        lines.append(
            f"- Offline M3 twin ({twin_file.name}) on 80 fresh GP trajectories of the nominal drone: "
            f"ρ x/z/θ = {acc['rho_x']:.4f} / {acc['rho_z']:.4f} / {acc['rho_theta']:.4f}, test error {acc['test_error']:.3f}."
        )
    for method, spec in case.methods.items():
        if spec.env_kwargs.get("cop_shift") or spec.env_kwargs.get("cop_shift_body"):
            cfg = FWMAVConfig().replace(**spec.env_kwargs)
            authority, bias = pitch_authority(cfg), cop_moment_at_hover(cfg)
            shift = ", ".join(
                f"{1000 * value:.0f} mm {axis}"
                for value, axis in (
                    (cfg.cop_shift, "along the chord normal"),
                    (cfg.cop_shift_body, "along x_b"),
                )
                if value
            )
            try:
                offset = pitch_trim_offset(cfg) / DEG
                trim = f"can trim it within the action bounds, at θ = 0 with A_off = {offset:.3f}°"
            except ValueError:
                trim = "cannot trim it within the action bounds (A_off ≤ 0.5° moves the stroke by ≤ 0.4 mm)"
            lines.append(
                f"- {method}: the actions' largest cycle-mean pitch moment is {authority:.2e} N m, the "
                f"centre-of-pressure shift ({shift}) gives {bias:.2e} N m at hover: the policy {trim}."
            )
    return lines


#: SB3's TD3 as a model-free baseline (not in the paper; cases 1 and 2).
TD3_BASELINE = MethodSpec(
    "td3",
    description=f"SB3's TD3 (not in the paper) from the same {N_BOOTSTRAP} GP bootstrap episodes as DDPG, with "
    "30 gradient steps after every episode and DDPG's exploration noise N(0, 0.1²) on the scaled action; SB3's "
    "defaults otherwise: MLP actor and two critics of 400 × 300 ReLU units, learning rate 1e-3, mini-batch 256, "
    "replay buffer 10⁶, τ = 0.005, γ = 0.99, policy delay 2, target noise 0.2 clipped at 0.5.",
)
#: SB3's SAC as a model-free baseline (not in the paper; cases 1 and 2).
SAC_BASELINE = MethodSpec(
    "sac",
    description=f"SB3's SAC (not in the paper) from the same {N_BOOTSTRAP} GP bootstrap episodes as DDPG, with "
    "30 gradient steps after every episode; SB3's defaults otherwise: squashed-Gaussian MLP actor and two "
    "critics of 256 × 256 ReLU units, learning rate 3e-4, mini-batch 256, replay buffer 10⁶, τ = 0.005, "
    "γ = 0.99, entropy coefficient tuned automatically (target −3), no action noise.",
)

#: σ of the default twin's seeded near-zero start w_p ~ N(0, σ²) (``PolynomialTwin``'s ``init_scale``).
NEAR_ZERO_TWIN_SCALE: float = inspect.signature(PolynomialTwin.__init__).parameters["init_scale"].default
#: σ of case 2's ablation with a worse twin start: 100 × the near-zero σ, i.e. 0.1, a quarter of the RMS
#: (0.40) of the offline-calibrated M3 weights. 10× fits like the default within a few episodes; from
#: 100× every open-loop replay of the GP trajectories diverges at first and J_p stays several times the
#: default's after the bootstrap's assimilation (docs/experiments.md, "Case-2 ablation").
WIDE_TWIN_INIT_SCALE = 100 * NEAR_ZERO_TWIN_SCALE

#: The shipped hyperparameter file of the DDPG settings tuned on FWMAV-v0 (rl-zoo3's Optuna integration,
#: ``python -m sb3_twinning.zoo train --algo ddpg_bootstrap -optimize``; the study and its budget are in
#: the file and in docs/tuning.md).
TUNED_SETTINGS = "ddpg_tuned"
TUNED_DESCRIPTION = (
    f"with the DDPG settings tuned on FWMAV-v0 ({TUNED_SETTINGS}.yml: learning rate, mini-batch, tau, gamma, "
    "gradient steps per episode, exploration noise) instead of the paper's defaults; everything else as"
)


def tuned(spec: MethodSpec, name: str) -> MethodSpec:
    """``spec`` with the tuned DDPG settings (:data:`TUNED_SETTINGS`).

    :param spec: a DDPG baseline or an RT method.
    :param name: the method's name, for the description.
    """
    return dataclasses.replace(spec, hyperparams=TUNED_SETTINGS, description=f"{TUNED_DESCRIPTION} {name}.")


def tuned_study(pairs: dict[str, str]) -> SideStudy:
    """The side study of cases 1 and 2: the DDPG baseline and the RT methods with tuned DDPG settings.

    :param pairs: tuned method → the case's method it retunes (the baseline first).
    """
    return SideStudy(
        methods=tuple(pairs),
        compared=tuple(pairs.values()),
        question="The paper's DDPG settings (learning rate, mini-batch, τ, noise) were chosen, not tuned, and "
        "the DDPG baseline ends far below RT. With the settings tuned for the DDPG baseline on FWMAV-v0, "
        "for the baseline and RT's model-free branch alike: does each method gain, and does the gap between "
        "RT and the DDPG baseline shrink?",
        check=tuned_settings_check,
        figures=("rewards",),
        title="tuned DDPG settings",
        folder="tuned",
    )


#: The paper's scenarios by name, in report order.
CASES: dict[str, Case] = {
    case.name: case
    for case in (
        Case(
            name="case1",
            methods={
                "rt": MethodSpec("rt", twin_start="unbiased_offline"),
                "ddpg": MethodSpec("ddpg"),
                "td3": TD3_BASELINE,
                "sac": SAC_BASELINE,
                "ddpg_tuned": tuned(MethodSpec("ddpg"), "ddpg"),
                "rt_tuned": tuned(MethodSpec("rt", twin_start="unbiased_offline"), "rt"),
            },
            paper="RT converges within a few tens of episodes with negligible variance; switch to model-based "
            "after C_π episodes, first MB→MF clone near episode 9; DDPG converges slower, lower and wider.",
            claim_check=offline_twin_claims,
            note_writer=physics_notes,
            reward_figure="6a",
            figures=("rewards", "referee", "twin_rewards", "flight"),
            baseline="ddpg",
            rt_methods=("rt",),
            reference_method="rt",
            extra_baselines=("td3", "sac"),
            studies=(tuned_study({"ddpg_tuned": "ddpg", "rt_tuned": "rt"}),),
        ),
        Case(
            name="case2",
            methods={
                "model_free": MethodSpec("ddpg"),
                "model_based": MethodSpec("rt", mode="model_based"),
                "rt_max_variance": MethodSpec("rt", assimilation_strategy="max_variance"),
                "rt_min_error": MethodSpec("rt", assimilation_strategy="min_error"),
                "td3": TD3_BASELINE,
                "sac": SAC_BASELINE,
                "model_based_no_bootstrap": MethodSpec(
                    "rt",
                    mode="model_based",
                    n_bootstrap_episodes=0,
                    description="RTDDPG mode='model_based' with n_bootstrap_episodes=0: no GP bootstrap; it "
                    "flies its own (noised) model-based policy from episode 1, and its assimilation buffer "
                    "holds its own episodes.",
                ),
                "model_based_wide_twin": MethodSpec(
                    "rt",
                    mode="model_based",
                    twin_init_scale=WIDE_TWIN_INIT_SCALE,
                    description=f"RTDDPG mode='model_based' from the M3 twin start w_p ~ N(0, {WIDE_TWIN_INIT_SCALE:g}²), "
                    f"100 × the near-zero σ = {NEAR_ZERO_TWIN_SCALE:g} (the same seeded draw, scaled), with the "
                    f"{N_BOOTSTRAP} GP bootstrap episodes.",
                ),
                "model_free_tuned": tuned(MethodSpec("ddpg"), "model_free"),
                "rt_max_variance_tuned": tuned(
                    MethodSpec("rt", assimilation_strategy="max_variance"), "rt_max_variance"
                ),
                "rt_min_error_tuned": tuned(
                    MethodSpec("rt", assimilation_strategy="min_error"), "rt_min_error"
                ),
            },
            paper="Model-based alone is worst; model-free beats it; both RT variants beat both and overtake "
            "model-free near episode 30; J_p falls by ~3 orders of magnitude in the first 50 episodes.",
            claim_check=online_twin_claims,
            note_writer=physics_notes,
            reward_figure="8a",
            figures=("rewards", "referee", "twin_rewards", "assimilation", "q_value", "buffer", "flight"),
            baseline="model_free",
            model_based="model_based",
            rt_methods=("rt_max_variance", "rt_min_error"),
            extra_baselines=("td3", "sac"),
            studies=(
                SideStudy(
                    title="ablation",
                    folder="ablation",
                    methods=("model_based_no_bootstrap", "model_based_wide_twin"),
                    compared=("model_free", "model_based"),
                    question="Model-based only ends above model-free here, against the paper. Hypothesis: the "
                    f"{N_BOOTSTRAP} GP bootstrap episodes (n_G = 50 assimilation iterations after each) already make "
                    "the near-zero M3 twin accurate, so the model-based branch never faces the paper's poor "
                    "initial model. If so, model-based only without the bootstrap (model_based_no_bootstrap) "
                    "or from a much worse twin (model_based_wide_twin) falls behind model-free (the paper's order) "
                    "on the final reward, and on the mean reward where both fly the same bootstrap episodes.",
                    check=online_twin_ablation,
                    figures=("rewards", "assimilation"),
                ),
                tuned_study(
                    {
                        "model_free_tuned": "model_free",
                        "rt_max_variance_tuned": "rt_max_variance",
                        "rt_min_error_tuned": "rt_min_error",
                    }
                ),
            ),
        ),
        Case(
            name="case3",
            methods={
                "rt_mass_bias": MethodSpec(
                    "rt", twin_start="unbiased_offline", env_kwargs={"mass_scale": 1.33}
                ),
                "rt_cop_bias": MethodSpec(
                    "rt", twin_start="unbiased_offline", env_kwargs={"cop_shift": 0.003}
                ),
                "rt_mass_bias_matched_twin": MethodSpec(
                    "rt", twin_start="offline", env_kwargs={"mass_scale": 1.33}
                ),
            },
            paper="RT recovers from the biased twin and converges with low variance; the drone climbs to "
            "z ≈ 1 m with θ ≈ 0.",
            claim_check=biased_drone_claims,
            note_writer=physics_notes,
            reward_figure="11a",
            figures=("rewards", "referee", "twin_rewards", "flight", "paths"),
            rt_methods=("rt_mass_bias", "rt_cop_bias"),
            matched_twins={"rt_mass_bias": "rt_mass_bias_matched_twin"},
        ),
    )
}

#: File name of the offline-calibrated, unbiased M3 twin inside the experiment folder.
OFFLINE_TWIN = "twin_M3_offline.json"


def canonical_jobs(jobs: list[Job]) -> tuple[list[Job], dict[Job, Job]]:
    """Drop jobs that repeat another job's training exactly (same method spec and seed, e.g. case 2's
    model-free baseline is case 1's DDPG).

    :param jobs: all jobs.
    :return: the jobs to run, and duplicate → the job whose result it shares.
    """
    unique: list[Job] = []
    alias: dict[Job, Job] = {}
    for job in jobs:
        spec = CASES[job.case].methods[job.method]
        identical = next(
            (
                u
                for u in unique
                if (u.seed, u.episodes) == (job.seed, job.episodes)
                and CASES[u.case].methods[u.method] == spec
            ),
            None,
        )
        if identical is None:
            unique.append(job)
        else:
            alias[job] = identical
    return unique, alias


#: End-of-training records (:data:`~sb3_twinning.experiments.records.FINAL_FIELDS`) of every method: the
#: evaluation flight.
FLIGHT_FIELDS = ("flight_time", "flight_state", "flight_cycle_state", "flight_actions")
#: End-of-training records of the twinned methods in addition: the assimilation buffer (never empty, it
#: holds the bootstrap episodes).
BUFFER_FIELDS = ("buffer_real", "buffer_virtual")


def check_result(job: Job, arrays: Mapping[str, np.ndarray]) -> None:
    """The :data:`~sb3_twinning.experiments.runner.ResultCheck` of :func:`run_job`'s results: every
    per-episode field with one value per episode of the job, a finite reward, and the final fields of
    the job's method (:func:`~sb3_twinning.experiments.records.check_record`).

    :param job: the job.
    :param arrays: its records.
    :raises ValueError: saying what is wrong.
    """
    spec = CASES[job.case].methods[job.method]
    check_record(arrays, job.episodes, FLIGHT_FIELDS + (BUFFER_FIELDS if spec.kind == "rt" else ()))


def write_offline_twin(out: Path) -> Path:
    """Calibrate M3 offline on the unbiased drone's GP database (RTDDPG's ``"offline"`` start) and save it.

    :param out: experiment folder; the file is reused when it exists.
    """
    from sb3_twinning.envs.fwmav.default_twin import DEFAULT_MODEL_SET, offline_weights
    from sb3_twinning.envs.fwmav.twin import FWMAVTwin
    from sb3_twinning.envs.fwmav.twin_io import save_twin

    path = Path(out) / OFFLINE_TWIN
    if not path.exists():
        config = FWMAVConfig()
        weights = np.array(offline_weights(config, DEFAULT_MODEL_SET))
        twin = FWMAVTwin(DEFAULT_MODEL_SET, config, weights=weights)
        save_twin(twin, path)  # atomic, with a unique temporary file: concurrent runs cannot collide
    return path


def offline_twin_accuracy(twin_file: Path, n_trajectories: int = 80, seed: int = 1) -> dict[str, float]:
    """Pearson ρ (x, z, θ) and test error of a saved twin on fresh open-loop GP trajectories (§5.1 metrics).

    :param twin_file: a :func:`~sb3_twinning.envs.fwmav.twin_io.save_twin` file.
    :param n_trajectories: test trajectories.
    :param seed: database seed (the calibration used seed 0).
    """
    from sb3_twinning.envs.fwmav.database import generate_database
    from sb3_twinning.envs.fwmav.twin_io import load_twin
    from sb3_twinning.experiments.model_selection import metrics

    twin = load_twin(twin_file)
    data = generate_database(n_trajectories, seed=seed)
    predictions, ok = twin.replay(data)
    return metrics(predictions, ok, data, twin.dt)


def build_model(spec: MethodSpec, seed: int, twin_file: Path | None, **kwargs: Any) -> Any:
    """The RTDDPG or model-free baseline (DDPG, TD3, SAC) of a method, on a Monitor-wrapped ``FWMAV-v0``.

    :param spec: the method.
    :param seed: random seed.
    :param twin_file: the offline twin (needed by ``twin_start="unbiased_offline"``).
    :param kwargs: further constructor arguments.
    """
    import stable_baselines3

    from sb3_twinning import RTDDPG
    from sb3_twinning.common.baseline import make_baseline
    from sb3_twinning.envs.fwmav.default_twin import DEFAULT_MODEL_SET
    from sb3_twinning.envs.fwmav.twin import FWMAVTwin

    env = Monitor(gym.make("FWMAV-v0", **spec.env_kwargs))
    if spec.hyperparams is not None:
        from sb3_twinning.hyperparams import default_path
        from sb3_twinning.hyperparams.reader import ddpg_settings

        if spec.kind not in ("ddpg", "rt"):
            raise ValueError(f"hyperparams sets DDPG settings: kind 'ddpg' or 'rt', got {spec.kind!r}")
        settings = ddpg_settings(default_path(spec.hyperparams), "FWMAV-v0", env.action_space.shape[0])
        kwargs = {**settings, **kwargs}
    if spec.kind in BASELINE_KINDS:
        algorithm = getattr(stable_baselines3, spec.kind.upper())
        return make_baseline(
            algorithm, env, seed=seed, n_bootstrap_episodes=spec.n_bootstrap_episodes, device="cpu", **kwargs
        )
    if spec.kind != "rt":
        raise ValueError(f"MethodSpec.kind must be 'rt' or one of {BASELINE_KINDS}, got {spec.kind!r}")
    start: str | Path = spec.twin_start
    if start == "unbiased_offline":
        if twin_file is None:
            raise ValueError("twin_start='unbiased_offline' needs the offline twin file (write_offline_twin)")
        start = twin_file
    twin = None
    if spec.twin_init_scale is not None:  # the default twin (its seeded draw), with another σ
        if start != "as_given":
            raise ValueError(f"twin_init_scale needs twin_start='as_given', got {spec.twin_start!r}")
        config = env.unwrapped.config
        twin = functools.partial(
            FWMAVTwin, DEFAULT_MODEL_SET, config, seed=seed, init_scale=spec.twin_init_scale
        )
    return RTDDPG(
        env, twin=twin, twin_start=start, mode=spec.mode, assimilation_strategy=spec.assimilation_strategy,
        n_bootstrap_episodes=spec.n_bootstrap_episodes, seed=seed, device="cpu", **kwargs,
    )  # fmt: skip


def evaluation_flight(model: Any, env_kwargs: dict[str, float]) -> dict[str, np.ndarray]:
    """Fly the final live policy once (deterministic) and record the within-cycle trajectory (Fig. 7).

    :param model: a trained model with ``predict``.
    :param env_kwargs: the env overrides of the method.
    """
    env = gym.make("FWMAV-v0", record_trajectory=True, **env_kwargs)
    obs, info = env.reset(seed=0)
    times, states, cycle, actions = [np.zeros(1)], [info["state"][None]], [info["state"]], []
    done = False
    while not done:
        action, _ = model.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        times.append(info["trajectory_time"][1:])
        states.append(info["trajectory"][1:])
        cycle.append(info["state"])
        actions.append(info["action"])
        done = terminated or truncated
    return {
        "flight_time": np.concatenate(times),
        "flight_state": np.concatenate(states),
        "flight_cycle_state": np.array(cycle),
        "flight_actions": np.array(actions),
    }


def buffer_arrays(model: Any) -> dict[str, np.ndarray]:
    """Real trajectories of the final assimilation buffer and the twin's open-loop replay of them (Fig. 9).

    Replays that diverge in the twin are NaN (never an exception: the seed's records must be kept).

    :param model: a trained RTDDPG.
    """
    if len(model.assimilation_buffer) == 0:
        return {}
    data = model.assimilation_buffer.trajectories()
    virtual, ok = model.twin.replay(data)
    virtual = np.where(ok[:, None, None], virtual, np.nan)
    return {"buffer_real": data.states, "buffer_virtual": virtual}


def run_job(job: Job, sink: ProgressSink | None, twin_file: Path | None = None) -> dict[str, np.ndarray]:
    """Train one seed of one method and return its records (the runner writes them).

    :param job: case, method, seed and episode budget.
    :param sink: progress sink (one ``put(1)`` per episode).
    :param twin_file: the offline twin for ``twin_start="unbiased_offline"``.
    """
    try:
        spec = CASES[job.case].methods[job.method]
    except KeyError as exc:
        known = sorted((name, sorted(case.methods)) for name, case in CASES.items())
        raise ValueError(f"unknown job {job.case}/{job.method}; known: {known}") from exc
    if job.episodes <= N_BOOTSTRAP:
        raise ValueError(f"episodes must exceed the {N_BOOTSTRAP} bootstrap episodes, got {job.episodes}")
    model = build_model(spec, job.seed, twin_file)
    capture = RowCapture()
    model.set_logger(Logger(folder=None, output_formats=[capture]))
    recorder = EpisodeStatsCallback(sink)
    n_cycles = model.env.get_attr("config")[0].n_cycles
    if spec.kind in BASELINE_KINDS:
        timesteps = baseline_timesteps(job.episodes, n_cycles, spec.n_bootstrap_episodes)
        if sink is not None:
            sink.put(spec.n_bootstrap_episodes)  # the baseline's bootstrap episodes ran while building it
    else:
        timesteps = job.episodes * n_cycles
    model.learn(timesteps, callback=recorder)
    rewards = np.array(model.env.envs[0].get_episode_rewards())[: job.episodes]
    initially_model_free = not (spec.kind == "rt" and spec.mode == "model_based")
    arrays = episode_arrays(rewards, recorder, capture.rows, initially_model_free)
    arrays.update(evaluation_flight(model, spec.env_kwargs))
    if spec.kind == "rt":
        arrays.update(buffer_arrays(model))
    return arrays


def job_function(twin_file: Path | None) -> functools.partial:
    """A picklable ``fn(job, sink)`` for :func:`~sb3_twinning.experiments.runner.run_jobs`.

    :param twin_file: the offline twin file.
    """
    return functools.partial(run_job, twin_file=twin_file)
