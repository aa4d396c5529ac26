"""The paper's three scenarios (§5.2–5.4) as :class:`~sb3_twinning.experiments.case.Case` objects, and the
job that trains one seed of one method (``docs/experiments.md``).

- ``case1`` (offline twin): RT from the offline-calibrated M3 twin vs the plain-DDPG baseline.
- ``case2`` (online twin from scratch): model-free (DDPG), model-based only, RT with the maximum-variance
  and with the minimum-error assimilation buffer, all from the near-zero M3 twin.
- ``case3`` (biased drone): RT on a drone with mass +33 % or centre of pressure +3 mm, starting from the
  M3 twin calibrated offline on the *unbiased* drone (the same twin as case 1); as a reference for what
  the heavier drone can reach, RT with a twin calibrated offline on the biased drone itself.
"""

from __future__ import annotations

import functools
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
from sb3_twinning.envs.fwmav.config import FWMAVConfig
from sb3_twinning.experiments.case import Case, MethodSpec
from sb3_twinning.experiments.recorder import EpisodeStatsCallback, RowCapture, episode_arrays
from sb3_twinning.experiments.records import check_record
from sb3_twinning.experiments.report import biased_drone_claims, offline_twin_claims, online_twin_claims
from sb3_twinning.experiments.runner import Job, ProgressSink


def physics_notes(case: Case, twin_file: Path | None) -> list[str]:
    """Findings about a case that explain its results: the accuracy of the offline twin it starts from,
    and for biased drones whether the actions can trim the bias in pitch at all
    (:func:`~sb3_twinning.envs.fwmav.analysis.pitch_authority`).

    :param case: the case.
    :param twin_file: the offline twin file, if the case was run with it.
    :return: Markdown bullet lines.
    """
    from sb3_twinning.envs.fwmav.analysis import cop_moment_at_hover, pitch_authority

    lines = []
    if twin_file is not None and any(s.twin_start == "unbiased_offline" for s in case.methods.values()):
        acc = offline_twin_accuracy(twin_file)
        lines.append(
            f"- Offline M3 twin ({twin_file.name}) on 80 fresh GP trajectories of the nominal drone: "
            f"ρ x/z/θ = {acc['rho_x']:.4f} / {acc['rho_z']:.4f} / {acc['rho_theta']:.4f}, test error {acc['test_error']:.3f}."
        )
    for method, spec in case.methods.items():
        if spec.env_kwargs.get("cop_shift"):
            cfg = FWMAVConfig().replace(**spec.env_kwargs)
            authority, bias = pitch_authority(cfg), cop_moment_at_hover(cfg)
            verdict = "cannot" if authority < abs(bias) else "can"
            lines.append(
                f"- {method}: the actions' largest cycle-mean pitch moment is {authority:.2e} N m, the "
                f"{1000 * cfg.cop_shift:.0f} mm centre-of-pressure shift gives {bias:.2e} N m at hover: the policy "
                f"{verdict} trim it within the action bounds (A_off ≤ 0.5° moves the stroke by ≤ 0.4 mm)."
            )
    return lines


#: The paper's scenarios by name, in report order.
CASES: dict[str, Case] = {
    case.name: case
    for case in (
        Case(
            name="case1",
            methods={
                "rt": MethodSpec("rt", twin_start="unbiased_offline"),
                "ddpg": MethodSpec("ddpg"),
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
        ),
        Case(
            name="case2",
            methods={
                "model_free": MethodSpec("ddpg"),
                "model_based": MethodSpec("rt", mode="model_based"),
                "rt_max_variance": MethodSpec("rt", assimilation_strategy="max_variance"),
                "rt_min_error": MethodSpec("rt", assimilation_strategy="min_error"),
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
    """The RTDDPG or baseline DDPG of a method, on a Monitor-wrapped ``FWMAV-v0``.

    :param spec: the method.
    :param seed: random seed.
    :param twin_file: the offline twin (needed by ``twin_start="unbiased_offline"``).
    :param kwargs: further constructor arguments.
    """
    from sb3_twinning import RTDDPG
    from sb3_twinning.common.baseline import make_ddpg_baseline

    env = Monitor(gym.make("FWMAV-v0", **spec.env_kwargs))
    if spec.kind == "ddpg":
        return make_ddpg_baseline(env, seed=seed, device="cpu", **kwargs)
    if spec.kind != "rt":
        raise ValueError(f"MethodSpec.kind must be 'rt' or 'ddpg', got {spec.kind!r}")
    start: str | Path = spec.twin_start
    if start == "unbiased_offline":
        if twin_file is None:
            raise ValueError("twin_start='unbiased_offline' needs the offline twin file (write_offline_twin)")
        start = twin_file
    return RTDDPG(
        env, twin_start=start, mode=spec.mode, assimilation_strategy=spec.assimilation_strategy,
        seed=seed, device="cpu", **kwargs,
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
    if spec.kind == "ddpg":
        timesteps = baseline_timesteps(job.episodes, n_cycles)
        if sink is not None:
            sink.put(N_BOOTSTRAP)  # the baseline's bootstrap episodes ran while building it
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
