"""RT against the peers a user would pick, on an env it was not built for: studies of the periodic-evaluation
protocol, their summary, figure and report.

A :class:`Comparison` is a :class:`~sb3_twinning.experiments.study.Study` whose protocol is
:class:`~sb3_twinning.experiments.protocols.PeriodicEvaluation` (deterministic evaluation on fixed-seed
episodes every ``every`` env steps, the same for every method and seed), with the returns whose first
crossing the report gives. Every method trains for the same budget of env steps. Wall time per env step
counts training only (evaluation excluded); an RT method's is compared with its own model-free algorithm's
(the registry's :attr:`~sb3_twinning.algorithms.Algorithm.model_free`).

:data:`PENDULUM`: Pendulum-v1, RTDDPG and RTTD3 with the shipped hyperparameters
(``sb3_twinning/hyperparams/{rtddpg,rttd3}.yml``, entry Pendulum-v1: the generic polynomial twin with the
exact reward, ``docs/any-env.md``) against rl-zoo3's tuned DDPG, TD3 and SAC (``rl_zoo3/hyperparams/*.yml``,
installed with the ``[zoo]`` extra, read by the same safe parser), at rl-zoo3's budget of 20 000 steps.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sb3_twinning.experiments.protocols import EVALUATION_FIELDS, PeriodicEvaluation
from sb3_twinning.experiments.runner import InvalidResult, read_result
from sb3_twinning.experiments.study import Budget, HyperparamsFile, Method, Study

#: Method → field → (n_seeds, n_evaluations) arrays.
ComparisonResults = dict[str, dict[str, np.ndarray]]


@dataclass(frozen=True)
class Comparison:
    """A periodic-evaluation study and what its report measures.

    :param study: the methods (RT's, then the peers), protocol and budget.
    :param thresholds: returns whose first crossing (seed-mean curve) the report gives, the goal's last.
    :param title: the report section's and the figure's title.
    :param ylim: the figure's return axis, or None.
    """

    study: Study
    thresholds: tuple[float, ...]
    title: str
    ylim: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.study.protocol, PeriodicEvaluation):
            raise ValueError(f"a comparison evaluates periodically, got {type(self.study.protocol).__name__}")

    @property
    def name(self) -> str:
        """The study's name (the results sub-folder)."""
        return self.study.name

    @property
    def protocol(self) -> PeriodicEvaluation:
        """The study's periodic evaluation."""
        assert isinstance(self.study.protocol, PeriodicEvaluation)
        return self.study.protocol

    def is_rt(self, method: str) -> bool:
        """Whether ``method`` is one of RT's (its peers are not).

        :param method: a method of the study.
        """
        return self.study.methods[method].entry.is_rt


def first_crossing(steps: np.ndarray, curve: np.ndarray, threshold: float) -> int | None:
    """The first evaluation step at which ``curve`` ≥ ``threshold``, or None.

    :param steps: evaluation steps.
    :param curve: the seed-mean evaluation return.
    :param threshold: the return to reach.
    """
    hits = np.flatnonzero(curve >= threshold)
    return int(steps[hits[0]]) if hits.size else None


def threshold_key(threshold: float) -> str:
    """The summary key of a threshold: ``steps_to_200`` for −200, ``steps_to_90`` for 90.

    :param threshold: a return.
    """
    return f"steps_to_{abs(threshold):g}"


def summary(
    results: ComparisonResults, thresholds: tuple[float, ...], model_free: Mapping[str, str]
) -> list[dict[str, Any]]:
    """Per method: steps to each threshold (seed-mean curve), final return mean ± std over seeds, wall time
    per env step, and for an RT method the ratio of its wall time per step to its own model-free algorithm's.

    :param results: method → stacked records (``(n_seeds, n_evals)`` arrays).
    :param thresholds: returns to reach.
    :param model_free: RT method → the method of its own model-free algorithm (for the time ratio).
    """
    rows = []
    per_step = {}
    for name, rec in results.items():
        steps = rec["eval_steps"][0]
        curve = np.mean(rec["eval_return"], axis=0)
        final = rec["eval_return"][:, -1]
        per_step[name] = float(np.median(rec["train_seconds"][:, -1] / rec["eval_steps"][:, -1]))
        rows.append(
            {
                "method": name,
                "seeds": int(rec["eval_return"].shape[0]),
                **{threshold_key(t): first_crossing(steps, curve, t) for t in thresholds},
                "final_mean": float(np.mean(final)),
                "final_std": float(np.std(final, ddof=1)) if len(final) > 1 else 0.0,
                "seconds_per_step": per_step[name],
            }
        )
    for row in rows:
        own = model_free.get(row["method"])
        row["time_ratio_to_own_model_free"] = (
            row["seconds_per_step"] / per_step[own] if own in per_step else None
        )
    return rows


def own_model_free(comparison: Comparison) -> dict[str, str]:
    """RT method → the study's method of its model-free algorithm (the registry's ``model_free``), if any.

    :param comparison: the comparison.
    """
    methods = comparison.study.methods
    out = {}
    for name, method in methods.items():
        if method.entry.is_rt:
            match = [m for m, other in methods.items() if other.algorithm == method.entry.model_free]
            if match:
                out[name] = match[0]
    return out


def load_results(comparison: Comparison, out: Path, seeds: int, steps: int) -> ComparisonResults:
    """method → the stacked records of its seeds (each validated by the protocol).

    :param comparison: the comparison.
    :param out: experiment output folder.
    :param seeds: seeds per method.
    :param steps: the budget.
    """
    study = comparison.study
    results = {}
    for method in study.methods:
        runs = []
        for job in study.jobs(seeds, steps, [method]):
            arrays = read_result(job.path(out))
            try:
                study.check_job(job, arrays)
            except ValueError as exc:
                raise InvalidResult(f"{job.path(out)}: {exc}") from exc
            runs.append(arrays)
        n = min(len(run["eval_steps"]) for run in runs)
        results[method] = {f: np.stack([run[f][:n] for run in runs]) for f in EVALUATION_FIELDS}
    return results


def plot_evaluation(comparison: Comparison, results: ComparisonResults, path: Path) -> Path:
    """Deterministic evaluation return against env steps, seed mean and 95 % CI, with the thresholds.

    :param comparison: the comparison.
    :param results: method → stacked records.
    :param path: output PNG.
    """
    from sb3_twinning.experiments.figures import _band, _save, plt

    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    for name, rec in results.items():
        _band(ax, rec["eval_return"], f"{name} ({rec['eval_return'].shape[0]} seeds)", x=rec["eval_steps"][0])
    for threshold in comparison.thresholds:
        ax.axhline(threshold, color="0.5", lw=0.8, ls="--")
    ax.set(
        xlabel="env steps",
        ylabel=f"evaluation return ({comparison.protocol.episodes} deterministic episodes)",
        title=comparison.title,
    )
    if comparison.ylim is not None:
        ax.set_ylim(*comparison.ylim)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def report_markdown(comparison: Comparison, rows: list[dict[str, Any]], figure: Path, folder: Path) -> str:
    """The comparison's section of the report: the table, RT's share of the best peer's steps, the figure.

    :param comparison: the comparison.
    :param rows: :func:`summary` rows.
    :param figure: the evaluation figure.
    :param folder: the folder of the report (figure links are relative to it).
    """
    protocol, thresholds = comparison.protocol, comparison.thresholds
    goal = threshold_key(thresholds[-1])
    header = " | ".join(f"steps to {t:g}" for t in thresholds)
    lines = [
        f"## {comparison.title}\n",
        f"Every method {rows[0]['seeds']} seeds; evaluation every {protocol.every} steps on {protocol.episodes} "
        "deterministic episodes (fixed seeds); steps to a return are those of the seed-mean curve.\n",
        f"| method | seeds | {header} | return at the budget | ms / env step | time vs own model-free |",
        "|---|---|" + "---|" * len(thresholds) + "---|---|---|",
    ]
    for r in rows:
        ratio = (
            "" if r["time_ratio_to_own_model_free"] is None else f"{r['time_ratio_to_own_model_free']:.2f}×"
        )
        crossings = " | ".join(str(r[threshold_key(t)]) for t in thresholds)
        lines.append(
            f"| {r['method']} | {r['seeds']} | {crossings} | {r['final_mean']:.1f} ± {r['final_std']:.1f} | "
            f"{1e3 * r['seconds_per_step']:.2f} | {ratio} |"
        )
    peers = [r for r in rows if not comparison.is_rt(r["method"]) and r[goal] is not None]
    best = min(peers, key=lambda r: r[goal]) if peers else None
    lines.append("")
    for r in rows:
        if not comparison.is_rt(r["method"]):
            continue
        if best is None or r[goal] is None:
            verdict = f"not measurable (a curve never reached {thresholds[-1]:g})"
        else:
            verdict = (
                f"{r[goal] / best[goal]:.2f} of the steps of the best peer ({best['method']}, {best[goal]})"
            )
        lines.append(f"- {r['method']} reaches {thresholds[-1]:g} in {verdict}; goal ≤ 0.5.")
    lines += ["", f"![evaluation]({Path(figure).relative_to(folder)})", ""]
    return "\n".join(lines)


def write_report(comparison: Comparison, out: Path, seeds: int, steps: int) -> Path:
    """The figure and ``OUT/<name>/report.md`` of a comparison whose every job has a valid result.

    :param comparison: the comparison.
    :param out: experiment output folder.
    :param seeds: seeds per method.
    :param steps: the budget.
    :return: the report's path.
    """
    from sb3_twinning.common.atomic import atomic_write_text

    folder = Path(out) / comparison.name
    results = load_results(comparison, out, seeds, steps)
    rows = summary(results, comparison.thresholds, own_model_free(comparison))
    figure = plot_evaluation(comparison, results, folder / "figures" / "evaluation.png")
    text = report_markdown(comparison, rows, figure, folder)
    print(text)
    return atomic_write_text(folder / "report.md", f"# sb3-twinning: {comparison.title}\n\n" + text)


def _pendulum() -> Comparison:
    env = "Pendulum-v1"
    ours = {name: Method(name, env, hyperparams_file=HyperparamsFile(name)) for name in ("rtddpg", "rttd3")}
    peers = {
        name: Method(name, env, hyperparams_file=HyperparamsFile(name, "zoo"))
        for name in ("ddpg", "td3", "sac")
    }
    protocol = PeriodicEvaluation(every=500, episodes=10, seed=10_000)
    study = Study("pendulum", {**ours, **peers}, protocol, Budget(20_000, "steps"))  # rl-zoo3's n_timesteps
    return Comparison(
        study, (-400.0, -200.0), "Pendulum-v1: RT against rl-zoo3's tuned DDPG, TD3, SAC", (-1700, 0)
    )


#: Pendulum-v1: RTDDPG and RTTD3 against rl-zoo3's tuned DDPG, TD3 and SAC (module docstring).
PENDULUM = _pendulum()
#: The comparisons ``sb3-twinning reproduce`` knows, by name.
COMPARISONS: dict[str, Comparison] = {PENDULUM.name: PENDULUM}
