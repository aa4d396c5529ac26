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

import textwrap
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sb3_twinning.common.defaults import GENERIC_MODEL_BASED
from sb3_twinning.experiments.protocols import EVALUATION_FIELDS, PeriodicEvaluation
from sb3_twinning.experiments.report import RunCounts, mean_std_text
from sb3_twinning.experiments.runner import InvalidResult, read_result
from sb3_twinning.experiments.study import Budget, HyperparamsFile, Method, Study

#: Method → field → (n_seeds, n_evaluations) arrays (the records' fields; the seed-mean curve is over the k-th
#: evaluations, drawn at their point ``eval_points``, each made after at least that many steps).
ComparisonResults = dict[str, dict[str, np.ndarray]]


@dataclass(frozen=True)
class Comparison:
    """A periodic-evaluation study and what its report measures.

    :param study: the methods (RT's, then the peers), protocol and budget.
    :param thresholds: returns whose first crossing (seed-mean curve) the report gives, the goal's last.
    :param title: the report section's and the figure's title.
    :param ylim: the figure's return axis, or None.
    :param seeds: seeds per method when ``reproduce`` is not given ``--seeds``.
    :param goal_by: env steps by which the seed-mean curve should reach the goal (the last threshold), said in
        the suite's report; None: no such goal.
    """

    study: Study
    thresholds: tuple[float, ...]
    title: str
    ylim: tuple[float, float] | None = None
    seeds: int = 3
    goal_by: int | None = None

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
    """Per method: steps to each threshold (seed-mean curve), final return mean ± sample std over seeds (std
    NaN with one seed) and its worst seed, wall time per env step, and for an RT method the ratio of its wall
    time per step to its own model-free algorithm's.

    :param results: method → stacked records (``(n_seeds, n_evals)`` arrays).
    :param thresholds: returns to reach.
    :param model_free: RT method → the method of its own model-free algorithm (for the time ratio).
    """
    rows = []
    per_step = {}
    for name, rec in results.items():
        steps = rec["eval_points"][0]
        curve = np.mean(rec["eval_return"], axis=0)
        final = rec["eval_return"][:, -1]
        per_step[name] = float(np.median(rec["train_seconds"][:, -1] / rec["eval_steps"][:, -1]))
        rows.append(
            {
                "method": name,
                "seeds": int(rec["eval_return"].shape[0]),
                **{threshold_key(t): first_crossing(steps, curve, t) for t in thresholds},
                "final_mean": float(np.mean(final)),
                "final_std": float(np.std(final, ddof=1)) if len(final) > 1 else np.nan,
                "final_worst": float(np.min(final)),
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
    :raises InvalidResult: naming the file, if a result is missing, unsafe to read
        (:func:`~sb3_twinning.experiments.runner.read_result`) or invalid.
    """
    study = comparison.study
    results = {}
    for method in study.methods:
        runs = []
        for job in study.jobs(seeds, steps, [method]):
            arrays = read_result(job.path(out), out)
            try:
                study.check_job(job, arrays)
            except ValueError as exc:
                raise InvalidResult(f"{job.path(out)}: {exc}") from exc
            runs.append(arrays)
        results[method] = {f: np.stack([run[f] for run in runs]) for f in EVALUATION_FIELDS}  # same points
    return results


def plot_evaluation(comparison: Comparison, results: ComparisonResults, path: Path) -> Path:
    """Deterministic evaluation return against env steps, seed mean and 95 % bootstrap CI, with the thresholds.

    :param comparison: the comparison.
    :param results: method → stacked records.
    :param path: output PNG.
    """
    from sb3_twinning.experiments.figures import _band, _legend, _save, method_style, plt, seeds_label

    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    for name, rec in results.items():
        label = f"{name} ({seeds_label(rec['eval_return'].shape[0])})"
        _band(ax, rec["eval_return"], label, x=rec["eval_points"][0], style=method_style(name))
    for threshold in comparison.thresholds:
        ax.axhline(threshold, color="0.5", lw=0.8, ls="--")
    ax.set(
        xlabel="env steps",
        ylabel=f"evaluation return ({comparison.protocol.episodes} deterministic episodes)",
    )
    ax.set_title("\n".join(textwrap.wrap(comparison.title, 80)), fontsize="medium")  # fits the axes' width
    if comparison.ylim is not None:
        ax.set_ylim(*comparison.ylim)
    ax.grid(alpha=0.3)
    _legend(ax)
    return _save(fig, path)


def best_peer(comparison: Comparison, rows: list[dict[str, Any]], key: str) -> dict[str, Any] | None:
    """The peer (not an RT method) that reached a threshold first, or None if none did.

    :param comparison: the comparison.
    :param rows: :func:`summary` rows.
    :param key: the threshold's key (:func:`threshold_key`).
    """
    reached = [r for r in rows if not comparison.is_rt(r["method"]) and r[key] is not None]
    return min(reached, key=lambda r: r[key]) if reached else None


def speed_verdict(row: dict[str, Any], best: dict[str, Any] | None, key: str, threshold: float) -> str:
    """An RT method's steps to ``threshold`` against the best peer's, and the goal's verdict (≤ 0.5×).

    :param row: the method's :func:`summary` row.
    :param best: :func:`best_peer`'s row, or None.
    :param key: the threshold's key (:func:`threshold_key`).
    :param threshold: the return.
    """
    if row[key] is None:
        return f"never reached {threshold:g} (goal ≤ 0.5× the best peer's steps): **missed**"
    if best is None:
        return f"reached {threshold:g} at {row[key]}; no peer did: **met**"
    share = row[key] / best[key]
    verdict = "met" if share <= 0.5 else "missed"
    return (
        f"{share:.2f}× the steps of {best['method']} ({row[key]} vs {best[key]}; goal ≤ 0.5): **{verdict}**"
    )


def report_markdown(comparison: Comparison, rows: list[dict[str, Any]], figure: Path, folder: Path) -> str:
    """The comparison's section of the report: the table, RT's share of the best peer's steps, the figure.

    :param comparison: the comparison.
    :param rows: :func:`summary` rows.
    :param figure: the evaluation figure.
    :param folder: the folder of the report (figure links are relative to it).
    """
    from sb3_twinning.experiments.figures import seeds_label

    protocol, thresholds = comparison.protocol, comparison.thresholds
    goal = threshold_key(thresholds[-1])
    header = " | ".join(f"steps to {t:g}" for t in thresholds)
    lines = [
        f"## {comparison.title}\n",
        f"Every method {seeds_label(rows[0]['seeds'])}; evaluation every {protocol.every} steps on {protocol.episodes} "
        "deterministic episodes (fixed seeds); steps to a return are those of the seed-mean curve.\n",
        f"| method | seeds | {header} | return at the budget | worst seed | ms / env step | "
        "time vs own model-free |",
        "|---|---|" + "---|" * len(thresholds) + "---|---|---|---|",
    ]
    for r in rows:
        ratio = (
            "" if r["time_ratio_to_own_model_free"] is None else f"{r['time_ratio_to_own_model_free']:.2f}×"
        )
        crossings = " | ".join(
            "—" if r[threshold_key(t)] is None else str(r[threshold_key(t)]) for t in thresholds
        )
        lines.append(
            f"| {r['method']} | {r['seeds']} | {crossings} | {mean_std_text(r['final_mean'], r['final_std'], 1)} | "
            f"{r['final_worst']:.1f} | {1e3 * r['seconds_per_step']:.2f} | {ratio} |"
        )
    best = best_peer(comparison, rows, goal)
    lines.append("")
    for r in rows:
        if comparison.is_rt(r["method"]):
            lines.append(f"- {r['method']}: {speed_verdict(r, best, goal, thresholds[-1])}.")
    lines += ["", f"![evaluation]({Path(figure).relative_to(folder)})", ""]
    return "\n".join(lines)


def write_report(
    comparison: Comparison, out: Path, seeds: int, steps: int, runs: RunCounts | None = None
) -> Path:
    """The figure and ``OUT/<name>/report.md`` of a comparison whose every job has a valid result.

    :param comparison: the comparison.
    :param out: experiment output folder.
    :param seeds: seeds per method.
    :param steps: the budget.
    :param runs: the runs reused from disk and trained now
        (:class:`~sb3_twinning.experiments.report.RunCounts`), said at the top; None: not said.
    :return: the report's path.
    """
    from sb3_twinning.common.atomic import atomic_write_text, real_folder

    folder = Path(out) / comparison.name
    results = load_results(comparison, out, seeds, steps)
    rows = summary(results, comparison.thresholds, own_model_free(comparison))
    figures = real_folder(out, comparison.name, "figures")  # never a symlink to elsewhere
    figure = plot_evaluation(comparison, results, figures / "evaluation.png")
    text = report_markdown(comparison, rows, figure, folder)
    print(text)
    said = "" if runs is None else f"Runs: {runs}.\n\n"
    return atomic_write_text(folder / "report.md", f"# sb3-twinning: {comparison.title}\n\n{said}" + text)


def suite_goals(comparison: Comparison, results: ComparisonResults, rows: list[dict[str, Any]]) -> list[str]:
    """The suite's goals for one env, each with the figure it is judged on: per RT method, its steps to the
    goal threshold against the best peer's (≤ 0.5×), its return at the budget against the peers' spread
    (at or above the lowest peer's mean − std), its wall time per step against its own model-free
    algorithm's (≤ 2×), and the seed-mean return at :attr:`Comparison.goal_by` (≥ the goal).

    :param comparison: one env of the suite.
    :param results: its stacked records.
    :param rows: their :func:`summary`.
    """
    goal = comparison.thresholds[-1]
    key = threshold_key(goal)
    peers = [r for r in rows if not comparison.is_rt(r["method"])]
    best = best_peer(comparison, rows, key)
    floor = min(r["final_mean"] - np.nan_to_num(r["final_std"]) for r in peers) if peers else -np.inf
    lines = []
    for r in rows:
        if not comparison.is_rt(r["method"]):
            continue
        speed = speed_verdict(r, best, key, goal)
        level = "met" if r["final_mean"] >= floor else "missed"
        ratio = r["time_ratio_to_own_model_free"]
        timing = (
            "no model-free peer"
            if ratio is None
            else f"{ratio:.2f}× its model-free peer's time per step (goal ≤ 2): **{'met' if ratio <= 2 else 'missed'}**"
        )
        parts = [
            speed,
            f"return at the budget {r['final_mean']:.1f} vs the peers' floor {floor:.1f}: **{level}**",
            timing,
        ]
        if comparison.goal_by is not None:
            rec = results[r["method"]]
            steps = rec["eval_points"][0]
            at = np.flatnonzero(steps <= comparison.goal_by)
            if at.size:
                value = float(np.mean(rec["eval_return"][:, at[-1]]))
                hit = "met" if value >= goal else "missed"
                parts.append(
                    f"seed mean {value:.1f} at {int(steps[at[-1]])} steps (goal ≥ {goal:g} by {comparison.goal_by}): **{hit}**"
                )
        lines.append(f"- {r['method']}: " + "; ".join(parts) + ".")
    return lines


def write_suite_report(
    comparisons: tuple[Comparison, ...],
    out: Path,
    sizes: Mapping[str, tuple[int, int]],
    runs: RunCounts | None,
    elapsed: float,
) -> Path:
    """``OUT/suite-report.md``: per env the goals (:func:`suite_goals`) and a link to its report, and what the
    suite cost (this invocation's wall time, and the training time of every record, evaluation excluded).

    :param comparisons: the suite's envs.
    :param out: experiment output folder.
    :param sizes: comparison name → (seeds, budget).
    :param runs: the runs reused from disk and trained now, or None.
    :param elapsed: this invocation's wall time in seconds.
    """
    from sb3_twinning.common.atomic import atomic_write_text
    from sb3_twinning.experiments.figures import seeds_label
    from sb3_twinning.experiments.report import duration_text

    lines = ["# sb3-twinning: the benchmark suite\n"]
    if runs is not None:
        lines.append(f"Runs: {runs}.\n")
    training = 0.0
    for comparison in comparisons:
        results = load_results(comparison, out, *sizes[comparison.name])
        rows = summary(results, comparison.thresholds, own_model_free(comparison))
        training += sum(float(np.sum(rec["train_seconds"][:, -1])) for rec in results.values())
        seeds, steps = sizes[comparison.name]
        lines += [
            f"## {next(iter(comparison.study.methods.values())).env_id}\n",
            f"{seeds_label(seeds)} per method, {steps} env steps; [report]({comparison.name}/report.md). "
            + "; ".join(
                f"{name}: {m.description}" for name, m in comparison.study.methods.items() if m.description
            )
            + ".\n",
            *suite_goals(comparison, results, rows),
            "",
        ]
    lines.append(
        f"Cost: {duration_text(elapsed)} of wall time for this invocation; {duration_text(training)} of training "
        "in all the records (evaluation excluded), on the workers the runner used."
    )
    text = "\n".join(lines) + "\n"
    print(text)
    return atomic_write_text(Path(out) / "suite-report.md", text)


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


#: The ablation of the generic model-based update (:data:`~sb3_twinning.common.defaults.GENERIC_MODEL_BASED`,
#: :data:`~sb3_twinning.common.defaults.GENERIC_N_MB_ITERATIONS`, policy_lr 5e-3, the fitted reward's ridge
#: :data:`~sb3_twinning.twins.box.GENERIC_REWARD_RIDGE`): method name → RTDDPG's arguments beyond the generic
#: defaults (YAML form), each changing one part with the rest as the default.
MODEL_BASED_ABLATION: dict[str, dict[str, Any]] = {
    "generic": {},
    "papers_update": {"model_based": {}, "twin_kwargs": {"policy_lr": 1e-3}},
    "previous_default": {  # the default before the guard, the reward's ridge and the held-out referee
        "model_based": {"starts": "replay", "n_starts": 32, "terminal_value": True},
        "n_mb_iterations": 100,
        "twin_kwargs": {"reward_ridge": 1e-10},
    },
    "no_guard": {"model_based": {**GENERIC_MODEL_BASED, "guard": False}},
    "reward_ridge_1e-10": {"twin_kwargs": {"reward_ridge": 1e-10}},
    "reward_ridge_0.1": {"twin_kwargs": {"reward_ridge": 0.1}},
    "twin_starts": {"model_based": {**GENERIC_MODEL_BASED, "starts": "twin"}},
    "no_terminal_value": {"model_based": {**GENERIC_MODEL_BASED, "terminal_value": False}},
    "papers_referee": {"model_based": {**GENERIC_MODEL_BASED, "referee_starts": "twin"}},
    "n_mb_100": {"n_mb_iterations": 100},
    "policy_lr_1e-3": {"twin_kwargs": {"policy_lr": 1e-3}},
}


def _pendulum_model_based() -> Comparison:
    env = "Pendulum-v1"
    ours = {name: Method("rtddpg", env, hyperparams=args) for name, args in MODEL_BASED_ABLATION.items()}
    peers = {"sac": Method("sac", env, hyperparams_file=HyperparamsFile("sac", "zoo"))}
    protocol = PeriodicEvaluation(every=400, episodes=10, seed=10_000)
    study = Study("pendulum-mb", {**ours, **peers}, protocol, Budget(4_000, "steps"))
    title = "Pendulum-v1, fitted reward, generic defaults: the model-based options of RTDDPG"
    return Comparison(study, (-400.0, -200.0), title, (-1700, 0))


#: The RT algorithms of the benchmark suite, each with its model-free algorithm (its peer).
SUITE_PAIRS = {"rtddpg": "ddpg", "rttd3": "td3", "rtsac": "sac"}


def has_zoo_entry(algorithm: str, env_id: str) -> bool:
    """Whether rl-zoo3's installed ``hyperparams/<algorithm>.yml`` has tuned settings for ``env_id``.

    :param algorithm: rl-zoo3's algorithm name (``"sac"``).
    :param env_id: the env id.
    :raises ImportError: naming the ``[zoo]`` extra if rl-zoo3 is missing.
    """
    from sb3_twinning.hyperparams.reader import yaml_entries

    return env_id in yaml_entries(HyperparamsFile(algorithm, "zoo").path())


def suite_comparison(
    env: str,
    budget: int,
    thresholds: tuple[float, ...],
    protocol: PeriodicEvaluation,
    seeds: int,
    ylim: tuple[float, float] | None,
    goal_by: int | None = None,
) -> Comparison:
    """One env of the benchmark suite: RTDDPG, RTTD3 and RTSAC with the generic defaults (the env
    recommends no settings; the shipped YAML entries are not used, so every env gets the same RT) against
    DDPG, TD3 and SAC with rl-zoo3's tuned settings for ``env`` where rl-zoo3 has them (read when a run
    starts), else SB3's defaults (each method's ``description`` says which).

    :param env: the env id.
    :param budget: env steps per run.
    :param thresholds: the returns whose first crossing the report gives (the goal's last).
    :param protocol: the periodic evaluation.
    :param seeds: seeds per method.
    :param ylim: the figure's return axis, or None.
    :param goal_by: :attr:`Comparison.goal_by`.
    """
    ours = {name: Method(name, env, description="generic defaults") for name in SUITE_PAIRS}
    peers = {}
    for name in SUITE_PAIRS.values():
        try:
            tuned = has_zoo_entry(name, env)
        except ImportError:
            tuned = True  # said when a run starts: the peers need the [zoo] extra
        peers[name] = (
            Method(name, env, hyperparams_file=HyperparamsFile(name, "zoo"), description="rl-zoo3 tuned")
            if tuned
            else Method(name, env, description="SB3 defaults (rl-zoo3 has no settings for this env)")
        )
    study = Study(f"suite-{env.split('-')[0].lower()}", {**ours, **peers}, protocol, Budget(budget, "steps"))
    title = f"{env}: RTDDPG, RTTD3, RTSAC (generic defaults) against DDPG, TD3, SAC"
    return Comparison(study, thresholds, title, ylim, seeds, goal_by)


def _suite() -> tuple[Comparison, ...]:
    return (
        suite_comparison(
            "Pendulum-v1",
            20_000,
            (-400.0, -200.0),
            PeriodicEvaluation(400, 10, 10_000),
            10,
            (-1700, 0),
            1_600,
        ),
        suite_comparison(
            "MountainCarContinuous-v0", 20_000, (90.0,), PeriodicEvaluation(2_000, 5, 10_000), 5, (-60, 100)
        ),
        suite_comparison(
            "InvertedPendulum-v5", 15_000, (950.0,), PeriodicEvaluation(1_000, 5, 10_000), 5, (0, 1050)
        ),
    )


#: Pendulum-v1: RTDDPG and RTTD3 against rl-zoo3's tuned DDPG, TD3 and SAC (module docstring).
PENDULUM = _pendulum()
#: Pendulum-v1: the ablation of RTDDPG's model-based options with the generic defaults and the fitted
#: reward, next to rl-zoo3's tuned SAC (:data:`MODEL_BASED_ABLATION`).
PENDULUM_MODEL_BASED = _pendulum_model_based()
#: The benchmark suite (``reproduce suite``): Pendulum-v1 (10 seeds, rl-zoo3's 20 000 steps: its DDPG and TD3 act
#: randomly for the first 10 000), MountainCarContinuous-v0 (5 seeds, 20 000 steps) and InvertedPendulum-v5
#: (5 seeds, 15 000 steps; MuJoCo: the ``[suite]`` extra) (:func:`suite_comparison`).
SUITE: tuple[Comparison, ...] = _suite()
#: The comparisons ``sb3-twinning reproduce`` knows, by name (the suite's envs each on its own too).
COMPARISONS: dict[str, Comparison] = {c.name: c for c in (PENDULUM, PENDULUM_MODEL_BASED, *SUITE)}
