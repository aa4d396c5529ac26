"""RT on an env it was not built for: Pendulum-v1, RTDDPG and RTTD3 against rl-zoo3's tuned DDPG, TD3, SAC.

Every method trains for the same budget of env steps (rl-zoo3's ``n_timesteps`` for Pendulum-v1, 20 000) and
is evaluated every :data:`EVAL_EVERY` steps on :data:`EVAL_EPISODES` deterministic episodes with fixed
seeds (the same for every method and seed). The RT methods use the shipped hyperparameters
(``sb3_twinning/hyperparams/{rtddpg,rttd3}.yml``, entry Pendulum-v1: the generic polynomial twin with the
exact reward, ``docs/any-env.md``); the peers use rl-zoo3's own files (``rl_zoo3/hyperparams/*.yml``,
installed with the ``[zoo]`` extra), read by the same safe parser. Wall time per env step counts training
only (evaluation excluded).

Per job the runner writes ``eval_steps``, ``eval_return`` (mean over the evaluation episodes),
``eval_std`` and ``train_seconds`` (cumulative training wall time at each evaluation).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm

from sb3_twinning.experiments.runner import Job, ProgressSink
from sb3_twinning.hyperparams.reader import load_hyperparams

ENV_ID = "Pendulum-v1"
#: Env steps between two evaluations, and deterministic episodes per evaluation.
EVAL_EVERY = 500
EVAL_EPISODES = 10
#: Seeds of the evaluation episodes (one per evaluation episode, shared by every run).
EVAL_SEED = 10_000
#: Returns whose first crossing the report gives.
THRESHOLDS = (-400.0, -200.0)
#: Fields of one run's record.
FIELDS = ("eval_steps", "eval_return", "eval_std", "train_seconds")


@dataclass(frozen=True)
class PendulumMethod:
    """One method of the study.

    :param algo: the algorithm class name in SB3 or sb3-twinning (``"RTDDPG"``, ``"TD3"``, ...).
    :param source: ``"ours"`` (the shipped hyperparameters) or ``"zoo"`` (rl-zoo3's tuned file).
    :param file: the hyperparameter file's stem (``rtddpg``, ``ddpg``, ...).
    """

    algo: str
    source: str
    file: str


METHODS: dict[str, PendulumMethod] = {
    "rtddpg": PendulumMethod("RTDDPG", "ours", "rtddpg"),
    "rttd3": PendulumMethod("RTTD3", "ours", "rttd3"),
    "ddpg": PendulumMethod("DDPG", "zoo", "ddpg"),
    "td3": PendulumMethod("TD3", "zoo", "td3"),
    "sac": PendulumMethod("SAC", "zoo", "sac"),
}
#: The RT method → the model-free algorithm it is built on (for the wall-time ratio).
OWN_MODEL_FREE = {"rtddpg": "ddpg", "rttd3": "td3"}


def hyperparameter_file(method: PendulumMethod) -> Path:
    """The YAML a method reads: the shipped one (ours) or rl-zoo3's installed one (the tuned peers).

    :param method: the method.
    :raises ImportError: naming the ``[zoo]`` extra if rl-zoo3 is needed and missing.
    """
    if method.source == "ours":
        from sb3_twinning.hyperparams import default_path

        return default_path(method.file)
    try:
        import rl_zoo3
    except ImportError as exc:
        raise ImportError("the tuned peers read rl-zoo3's files: pip install 'sb3-twinning[zoo]'") from exc
    return Path(rl_zoo3.__file__).parent / "hyperparams" / f"{method.file}.yml"


def budget() -> int:
    """The common budget of env steps: rl-zoo3's ``n_timesteps`` of SAC on Pendulum-v1 (all three agree)."""
    return int(load_hyperparams(hyperparameter_file(METHODS["sac"]), ENV_ID, 1)["n_timesteps"])


def build(name: str, seed: int) -> BaseAlgorithm:
    """The model of one method on a fresh Pendulum-v1.

    :param name: a key of :data:`METHODS`.
    :param seed: the run's seed.
    """
    import stable_baselines3

    import sb3_twinning

    method = METHODS[name]
    params = load_hyperparams(hyperparameter_file(method), ENV_ID, 1)
    params.pop("n_timesteps", None)
    policy = params.pop("policy", "MlpPolicy")
    cls = getattr(sb3_twinning, method.algo, None) or getattr(stable_baselines3, method.algo)
    return cls(policy, gym.make(ENV_ID), seed=seed, device="cpu", **params)


def evaluate(model: BaseAlgorithm, env: gym.Env) -> tuple[float, float]:
    """Mean and std of the return of :data:`EVAL_EPISODES` deterministic episodes with fixed seeds.

    :param model: the trained model.
    :param env: a Pendulum-v1 for evaluation.
    """
    returns = []
    for i in range(EVAL_EPISODES):
        obs, _ = env.reset(seed=EVAL_SEED + i)
        done, total = False, 0.0
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, _ = env.step(action)
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
    return float(np.mean(returns)), float(np.std(returns))


def run_job(job: Job, sink: ProgressSink | None) -> dict[str, np.ndarray]:
    """Train one seed of one method for ``job.episodes`` env steps (the budget), evaluating as it goes.

    :param job: ``case="pendulum"``, the method, the seed; ``episodes`` holds the budget in env steps.
    :param sink: progress sink (one ``put`` of the steps learnt per evaluation block), or None.
    """
    if job.method not in METHODS:
        raise ValueError(f"unknown Pendulum method {job.method!r}; known: {sorted(METHODS)}")
    model = build(job.method, job.seed)
    env = gym.make(ENV_ID)
    steps, returns, stds, seconds = [], [], [], []
    trained = 0.0
    while model.num_timesteps < job.episodes:
        chunk, before = min(EVAL_EVERY, job.episodes - model.num_timesteps), model.num_timesteps
        start = time.perf_counter()
        model.learn(chunk, reset_num_timesteps=False)
        trained += time.perf_counter() - start
        mean, std = evaluate(model, env)
        steps.append(model.num_timesteps)
        returns.append(mean)
        stds.append(std)
        seconds.append(trained)
        if sink is not None:
            sink.put(model.num_timesteps - before)  # RT learns whole episodes: 600 steps for a chunk of 500
    return {"eval_steps": np.array(steps, dtype=float), "eval_return": np.array(returns),
            "eval_std": np.array(stds), "train_seconds": np.array(seconds)}  # fmt: skip


def check_result(job: Job, arrays: dict[str, Any]) -> None:
    """ValueError unless ``arrays`` is a whole record of ``job`` (every field, up to the budget, finite).

    :param job: the job.
    :param arrays: its record.
    """
    missing = [f for f in FIELDS if f not in arrays]
    if missing:
        raise ValueError(f"missing fields {missing}")
    n = len(arrays["eval_steps"])
    if any(np.shape(arrays[f]) != (n,) for f in FIELDS) or n == 0:
        raise ValueError(f"fields of unequal length or empty: { {f: np.shape(arrays[f]) for f in FIELDS} }")
    if int(arrays["eval_steps"][-1]) != job.episodes:
        raise ValueError(
            f"the run stops at {int(arrays['eval_steps'][-1])} steps, the budget is {job.episodes}"
        )
    if not all(np.all(np.isfinite(arrays[f])) for f in FIELDS):
        raise ValueError("non-finite values")


def first_crossing(steps: np.ndarray, curve: np.ndarray, threshold: float) -> int | None:
    """The first evaluation step at which ``curve`` ≥ ``threshold`` (returns are ≤ 0), or None.

    :param steps: evaluation steps.
    :param curve: the seed-mean evaluation return.
    :param threshold: the return to reach.
    """
    hits = np.flatnonzero(curve >= threshold)
    return int(steps[hits[0]]) if hits.size else None


def summary(results: dict[str, dict[str, np.ndarray]]) -> list[dict[str, Any]]:
    """Per method: steps to each threshold (seed-mean curve), final return mean ± std over seeds, wall time
    per env step, and for RT the ratio of its wall time per step to its own model-free algorithm's.

    :param results: method → stacked records (``(n_seeds, n_evals)`` arrays).
    """
    rows = []
    per_step = {}
    for name, rec in results.items():
        steps = rec["eval_steps"][0]
        curve = np.mean(rec["eval_return"], axis=0)
        final = rec["eval_return"][:, -1]
        per_step[name] = float(np.median(rec["train_seconds"][:, -1] / steps[-1]))
        rows.append({
            "method": name,
            "seeds": int(rec["eval_return"].shape[0]),
            **{f"steps_to_{int(-t)}": first_crossing(steps, curve, t) for t in THRESHOLDS},
            "final_mean": float(np.mean(final)),
            "final_std": float(np.std(final, ddof=1)) if len(final) > 1 else 0.0,
            "seconds_per_step": per_step[name],
        })  # fmt: skip
    for row in rows:
        own = OWN_MODEL_FREE.get(row["method"])
        row["time_ratio_to_own_model_free"] = (
            row["seconds_per_step"] / per_step[own] if own in per_step else None
        )
    return rows


def jobs(seeds: int, steps: int) -> list[Job]:
    """The study's jobs: every method × seed, ``Job.episodes`` holding the budget in env steps.

    :param seeds: seeds per method.
    :param steps: the common budget of env steps.
    """
    return [Job("pendulum", method, seed, steps) for method in METHODS for seed in range(seeds)]


def load_results(out: Path, seeds: int, steps: int) -> dict[str, dict[str, np.ndarray]]:
    """method → the stacked records of its seeds (each validated, :func:`check_result`).

    :param out: experiment output folder.
    :param seeds: seeds per method.
    :param steps: the budget.
    """
    from sb3_twinning.experiments.runner import InvalidResult, read_result

    results = {}
    for method in METHODS:
        runs = []
        for job in (Job("pendulum", method, seed, steps) for seed in range(seeds)):
            arrays = read_result(job.path(out))
            try:
                check_result(job, arrays)
            except ValueError as exc:
                raise InvalidResult(f"{job.path(out)}: {exc}") from exc
            runs.append(arrays)
        results[method] = {f: np.stack([run[f] for run in runs]) for f in FIELDS}
    return results


def plot_evaluation(results: dict[str, dict[str, np.ndarray]], path: Path) -> Path:
    """Deterministic evaluation return against env steps, seed mean and 95 % CI, with the thresholds.

    :param results: method → stacked records.
    :param path: output PNG.
    """
    from sb3_twinning.experiments.figures import _band, _save, plt

    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    for name, rec in results.items():
        _band(ax, rec["eval_return"], f"{name} ({rec['eval_return'].shape[0]} seeds)", x=rec["eval_steps"][0])
    for threshold in THRESHOLDS:
        ax.axhline(threshold, color="0.5", lw=0.8, ls="--")
    ax.set(xlabel="env steps", ylabel=f"evaluation return ({EVAL_EPISODES} deterministic episodes)",
           title="Pendulum-v1: RT against rl-zoo3's tuned DDPG, TD3, SAC", ylim=(-1700, 0))  # fmt: skip
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def report_markdown(rows: list[dict[str, Any]], figure: Path, folder: Path) -> str:
    """The study's section of the report: the table, the goal's two ratios, the figure.

    :param rows: :func:`summary` rows.
    :param figure: the evaluation figure.
    :param folder: the folder of the report (figure links are relative to it).
    """
    lines = [
        "## Pendulum-v1: RT against rl-zoo3's tuned peers\n",
        f"Every method {rows[0]['seeds']} seeds; evaluation every {EVAL_EVERY} steps on {EVAL_EPISODES} "
        "deterministic episodes (fixed seeds); steps to a return are those of the seed-mean curve.\n",
        "| method | seeds | steps to −400 | steps to −200 | return at the budget | ms / env step | time vs own model-free |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        ratio = (
            "" if r["time_ratio_to_own_model_free"] is None else f"{r['time_ratio_to_own_model_free']:.2f}×"
        )
        lines.append(
            f"| {r['method']} | {r['seeds']} | {r['steps_to_400']} | {r['steps_to_200']} | "
            f"{r['final_mean']:.1f} ± {r['final_std']:.1f} | {1e3 * r['seconds_per_step']:.2f} | {ratio} |"
        )
    peers = [r for r in rows if METHODS[r["method"]].source == "zoo" and r["steps_to_200"] is not None]
    best = min(peers, key=lambda r: r["steps_to_200"]) if peers else None
    lines.append("")
    for r in rows:
        if METHODS[r["method"]].source != "ours":
            continue
        if best is None or r["steps_to_200"] is None:
            verdict = "not measurable (a curve never reached −200)"
        else:
            share = r["steps_to_200"] / best["steps_to_200"]
            verdict = f"{share:.2f} of the steps of the best peer ({best['method']}, {best['steps_to_200']})"
        lines.append(f"- {r['method']} reaches −200 in {verdict}; goal ≤ 0.5.")
    lines += ["", f"![evaluation]({Path(figure).relative_to(folder)})", ""]
    return "\n".join(lines)


def run_study(out: Path, seeds: int, steps: int | None, workers: int | None, backend: str,
              address: str | None) -> Path:  # fmt: skip
    """Train (resumably) every job without a valid result, then write the figure and the report.

    :param out: experiment output folder (``OUT/pendulum/`` receives everything).
    :param seeds: seeds per method.
    :param steps: the budget (None: :func:`budget`).
    :param workers: parallel workers.
    :param backend: the runner's backend.
    :param address: a Ray cluster's address.
    :return: the report's path.
    """
    from sb3_twinning.common.atomic import atomic_write_text
    from sb3_twinning.experiments.runner import run_jobs

    steps = budget() if steps is None else int(steps)
    run_jobs(jobs(seeds, steps), run_job, out, workers=workers, backend=backend, address=address,
             check=check_result)  # fmt: skip
    folder = Path(out) / "pendulum"
    results = load_results(out, seeds, steps)
    rows = summary(results)
    figure = plot_evaluation(results, folder / "figures" / "evaluation.png")
    text = report_markdown(rows, figure, folder)
    print(text)
    return atomic_write_text(folder / "report.md", "# sb3-twinning: Pendulum-v1 study\n\n" + text)
