"""The paper's three scenarios (§5.2–5.4) as (case, method) specifications, and the job that trains one seed.

- ``case1`` (offline twin): RT from the offline-calibrated M3 twin vs the plain-DDPG baseline.
- ``case2`` (online twin from scratch): model-free (DDPG), model-based only, RT with the maximum-variance
  and with the minimum-error assimilation buffer, all from the near-zero M3 twin.
- ``case3`` (biased drone): RT on a drone with mass +33 % or centre of pressure +3 mm, starting from the
  M3 twin calibrated offline on the *unbiased* drone (the same twin as case 1); as a reference for what
  the heavier drone can reach, RT with a twin calibrated offline on the biased drone itself.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.monitor import Monitor

import sb3_twinning  # noqa: F401  (registers FWMAV-v0)
from sb3_twinning.envs.fwmav.config import FWMAVConfig
from sb3_twinning.experiments.recorder import EpisodeRecorder, RowCapture, episode_arrays
from sb3_twinning.experiments.runner import Job, ProgressSink


@dataclass(frozen=True)
class MethodSpec:
    """How one method of a case is trained.

    :param kind: ``"rt"`` (RTDDPG) or ``"ddpg"`` (the plain baseline).
    :param mode: RTDDPG ``mode`` (``"rt"`` or ``"model_based"``).
    :param twin_start: ``"as_given"`` (near-zero M3), ``"unbiased_offline"`` (the offline M3 twin file of the
        nominal drone) or ``"offline"`` (RTDDPG calibrates M3 offline on the method's own drone).
    :param assimilation_strategy: ``"max_variance"`` or ``"min_error"``.
    :param env_kwargs: ``FWMAV-v0`` overrides (the biases of case 3).
    """

    kind: str
    mode: str = "rt"
    twin_start: str = "as_given"
    assimilation_strategy: str = "max_variance"
    env_kwargs: dict[str, float] = field(default_factory=dict)


CASES: dict[str, dict[str, MethodSpec]] = {
    "case1": {
        "rt": MethodSpec("rt", twin_start="unbiased_offline"),
        "ddpg": MethodSpec("ddpg"),
    },
    "case2": {
        "model_free": MethodSpec("ddpg"),
        "model_based": MethodSpec("rt", mode="model_based"),
        "rt_max_variance": MethodSpec("rt", assimilation_strategy="max_variance"),
        "rt_min_error": MethodSpec("rt", assimilation_strategy="min_error"),
    },
    "case3": {
        "rt_mass_bias": MethodSpec("rt", twin_start="unbiased_offline", env_kwargs={"mass_scale": 1.33}),
        "rt_cop_bias": MethodSpec("rt", twin_start="unbiased_offline", env_kwargs={"cop_shift": 0.003}),
        "rt_mass_bias_matched_twin": MethodSpec("rt", twin_start="offline", env_kwargs={"mass_scale": 1.33}),
    },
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
        spec = CASES[job.case][job.method]
        twin = next(
            (
                u
                for u in unique
                if (u.seed, u.episodes) == (job.seed, job.episodes) and CASES[u.case][u.method] == spec
            ),
            None,
        )
        if twin is None:
            unique.append(job)
        else:
            alias[job] = twin
    return unique, alias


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
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp")
        save_twin(FWMAVTwin(DEFAULT_MODEL_SET, config, weights=weights), tmp)
        tmp.replace(path)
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
    from sb3_twinning.rtddpg import make_ddpg_baseline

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


def comparable_groups(case: str) -> dict[str, str]:
    """Method → the drone it flies (methods on the same drone are compared with each other).

    :param case: case name.
    """
    return {m: repr(sorted(spec.env_kwargs.items())) for m, spec in CASES[case].items()}


def run_job(job: Job, sink: ProgressSink | None, twin_file: Path | None = None) -> dict[str, np.ndarray]:
    """Train one seed of one method and return its records (the runner writes them).

    :param job: case, method, seed and episode budget.
    :param sink: progress sink (one ``put(1)`` per episode).
    :param twin_file: the offline twin for ``twin_start="unbiased_offline"``.
    """
    from sb3_twinning.common.defaults import N_BOOTSTRAP

    try:
        spec = CASES[job.case][job.method]
    except KeyError as exc:
        raise ValueError(
            f"unknown job {job.case}/{job.method}; known: {sorted((c, sorted(m)) for c, m in CASES.items())}"
        ) from exc
    if job.episodes <= N_BOOTSTRAP:
        raise ValueError(f"episodes must exceed the {N_BOOTSTRAP} bootstrap episodes, got {job.episodes}")
    model = build_model(spec, job.seed, twin_file)
    capture = RowCapture()
    model.set_logger(Logger(folder=None, output_formats=[capture]))
    recorder = EpisodeRecorder(sink)
    n_cycles = model.env.get_attr("config")[0].n_cycles
    learned = job.episodes - (N_BOOTSTRAP if spec.kind == "ddpg" else 0)
    if sink is not None and spec.kind == "ddpg":
        sink.put(N_BOOTSTRAP)  # the baseline's bootstrap episodes ran while building it
    model.learn(learned * n_cycles, callback=recorder)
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
