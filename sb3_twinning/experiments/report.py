"""``report.md``: our headline numbers per case and method beside the paper's claims (paper §5,
``docs/experiments.md``), the checks of those claims, and the summary printed by ``sb3-twinning reproduce``."""

from __future__ import annotations

import csv
import dataclasses
import os
import stat
import warnings
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sb3_twinning.common.atomic import atomic_write_text
from sb3_twinning.common.defaults import N_BOOTSTRAP
from sb3_twinning.experiments.case import Case, SideStudy
from sb3_twinning.experiments.records import (
    FINAL_EPISODES,
    Results,
    episode_reaching,
    final_episodes,
    final_reward,
)
from sb3_twinning.experiments.study import Method

#: What the paper reports for the model selection (§5.1), quoted in the report.
PAPER_MODEL_SELECTION = (
    "Pearson ρ (x, z, θ): M1 0.970/0.967/0.857, M2 0.978/0.985/0.931, M3 0.999/0.996/0.991, "
    "M4 0.999/0.995/0.983, M5 0.999/0.996/0.991."
)
#: Seeds every method of a claim needs before the claim is judged (fewer: "cannot be judged").
MIN_SEEDS = 3
#: The "episode to 90 %" of a method that never got there within the run.
NOT_REACHED = "—"
#: How to read the tables and figures, once at the top of the report.
READING_NOTES = [
    "How to read the tables and figures:\n",
    '- final reward: mean ± sample standard deviation over seeds (n − 1 in the denominator; "± —" with one '
    "seed). The figures' lines are seed means, their bands 95 % percentile-bootstrap confidence intervals of "
    "the mean over seeds (within the seeds' range, so within the quantity's own range).",
    f"- episode to 90 %: the first episode at which the seed-mean reward has closed 90 % of the gap from its "
    f"first episode to the best final reward of the paper's methods; {NOT_REACHED}: not reached within the run.",
    "- s / episode: the median wall time of a learning episode (rollout and every update; the episodes after "
    "the method's own GP bootstrap episodes), without the one-off costs of a run (above).",
    f"- a claim is judged (HOLDS / DOES NOT HOLD) only when each method it compares has at least {MIN_SEEDS} seeds.",
    "",
]


@dataclass(frozen=True)
class RunCounts:
    """Where the results of an invocation come from: runs reused from disk and runs trained now.

    :param reused: runs whose valid records were already in ``folder`` (from an earlier invocation).
    :param ran: runs trained by this invocation.
    :param folder: the output folder.
    """

    reused: int
    ran: int
    folder: Path

    def __str__(self) -> str:
        total = self.reused + self.ran
        if not total:
            return "no training runs"
        if not self.reused:
            return f"ran all {total} runs now (none reused from {self.folder})"
        return f"reused {self.reused} of {total} runs from {self.folder} (from an earlier invocation); ran {self.ran}"


def episode_text(episode: int | None) -> str:
    """An "episode to 90 %" as the tables print it (:data:`NOT_REACHED` for None).

    :param episode: :func:`episode_to_90`.
    """
    return NOT_REACHED if episode is None else str(episode)


def mean_std_text(mean: float, std: float, digits: int = 2) -> str:
    """``-6.41 ± 0.04``; ``-6.41 ± —`` when the std is undefined (one seed).

    :param mean: seed mean.
    :param std: sample std over seeds (NaN with one seed).
    :param digits: decimals of both.
    """
    return f"{mean:.{digits}f} ± {'—' if np.isnan(std) else f'{std:.{digits}f}'}"


def method_bootstrap(method: Method) -> int:
    """The GP bootstrap episodes a method's runs start with (:attr:`~sb3_twinning.experiments.study.Method.bootstrap_episodes`;
    None: an RT algorithm's ``n_bootstrap_episodes`` among the method's hyperparameters, else N_e, its default
    on every env; a plain algorithm's none).

    :param method: the method.
    """
    if method.bootstrap_episodes is not None:
        return int(method.bootstrap_episodes)
    return int(method.hyperparams.get("n_bootstrap_episodes", N_BOOTSTRAP)) if method.entry.is_rt else 0


def episode_to_90(reward: np.ndarray, goal: float) -> int | None:
    """The report's "episode to 90 %", the one definition of the tables, the printed summary and every claim.

    The first episode (1-based, counted from the first of the N_e GP bootstrap episodes) at which the
    seed-mean reward has closed 90 % of the gap from its own first-episode value to ``goal``: the best
    seed-mean final reward (:func:`~sb3_twinning.experiments.records.final_reward`) among the paper's methods
    of the case that fly the same drone (:func:`summary_rows`). None: never within the run.

    :param reward: (n_seeds, episodes) rewards of one method.
    :param goal: the case's goal for this method's drone.
    """
    curve = np.mean(reward, axis=0)
    return episode_reaching(curve, float(curve[0]), goal)


def summary_rows(
    results: Results,
    groups: dict[str, str] | None = None,
    goal_methods: Collection[str] | None = None,
    bootstrap: Mapping[str, int] | None = None,
) -> list[dict[str, object]]:
    """Per method: the final reward (mean of the last 10 post-bootstrap episodes, fewer if the runs have fewer:
    :func:`~sb3_twinning.experiments.records.final_reward`; mean ± sample std over seeds), the mean reward
    over all episodes, and the :func:`episode_to_90`, whose goal is the best seed-mean final reward among
    the ``goal_methods`` of the method's comparison group (those flying the same drone).

    :param results: method → stacked records.
    :param groups: method → comparison group (default: all methods are comparable).
    :param goal_methods: the methods whose final rewards set the goal (default: all; a group without any
        of them takes the best of its own methods). :func:`case_rows` passes the case's paper methods.
    :param bootstrap: method → the GP bootstrap episodes its runs start with, left out of its s / episode
        (:func:`seconds_per_episode`; a method not in it: N_e).
    :return: one row per method, in results order; ``final_episodes`` is the number of episodes averaged.
    """
    groups = groups or {}
    finals = {m: final_reward(r["reward"]) for m, r in results.items()}
    best: dict[str, float] = {}
    fallback: dict[str, float] = {}
    for m, f in finals.items():
        key = groups.get(m, "")
        fallback[key] = max(fallback.get(key, -np.inf), float(np.mean(f)))
        if goal_methods is None or m in goal_methods:
            best[key] = max(best.get(key, -np.inf), float(np.mean(f)))
    rows = []
    for method, rec in results.items():
        key = groups.get(method, "")
        spread = float(np.std(finals[method], ddof=1)) if len(finals[method]) > 1 else np.nan
        rows.append(
            {
                "method": method,
                "seeds": rec["reward"].shape[0],
                "episodes": rec["reward"].shape[1],
                "final_mean": float(np.mean(finals[method])),
                "final_std": spread,
                "final_episodes": final_episodes(rec["reward"].shape[1]),
                "mean_reward": float(np.mean(rec["reward"])),
                "episode_90": episode_to_90(rec["reward"], best.get(key, fallback[key])),
                "wall_time_per_episode": seconds_per_episode(rec, (bootstrap or {}).get(method, N_BOOTSTRAP)),
            }
        )
    return rows


def seconds_per_episode(rec: Mapping[str, np.ndarray], n_bootstrap: int) -> float:
    """Median wall time of a learning episode: over the seeds' episodes after the method's own GP bootstrap
    episodes, so that no untimed or update-free bootstrap episode counts; a run's one-off costs
    (:func:`one_off_seconds`) are in one of its episodes, which the median passes over.

    :param rec: one method's stacked records.
    :param n_bootstrap: the GP bootstrap episodes its runs start with (:func:`method_bootstrap`).
    :return: seconds, NaN if no such episode was timed.
    """
    times = np.asarray(rec.get("wall_time", np.full((1, 1), np.nan)), dtype=float)[:, n_bootstrap:]
    return float(np.nanmedian(times)) if np.any(np.isfinite(times)) else np.nan


def one_off_seconds(rec: Mapping[str, np.ndarray], n_bootstrap: int) -> np.ndarray:
    """Per seed: how much longer the run's first timed episode took than the method's learning episode
    (:func:`seconds_per_episode`), never below 0: what a run pays once (the twin's kernels compiled, or loaded
    from the disk cache, in this process; torch's warm-up).

    :param rec: one method's stacked records.
    :param n_bootstrap: the GP bootstrap episodes its runs start with (:func:`method_bootstrap`).
    """
    times = np.asarray(rec["wall_time"], dtype=float)
    first = np.array([row[np.isfinite(row)][0] if np.any(np.isfinite(row)) else np.nan for row in times])
    return np.maximum(np.nan_to_num(first - seconds_per_episode(rec, n_bootstrap)), 0.0)


def one_off_line(results: Mapping[str, Results], cases: Mapping[str, Case]) -> str | None:
    """The report's line on the one-off costs of the runs, which s / episode leaves out.

    :param results: case name → results.
    :param cases: case name → case (its methods' bootstrap episodes).
    :return: Markdown, or None when no record has timings.
    """
    costs = {
        (case, method): one_off_seconds(rec, _bootstraps(cases[case]).get(method, N_BOOTSTRAP))
        for case, res in results.items()
        for method, rec in res.items()
        if "wall_time" in rec
    }
    if not costs:
        return None
    (case, method), worst = max(costs.items(), key=lambda item: float(np.max(item[1])))
    total = sum(float(np.sum(c)) for c in costs.values())
    here = (
        f"here {total:.1f} s over all runs, at most {float(np.max(worst)):.1f} s ({case} {method}), counted in "
        "the training time"
        if total >= 0.05
        else "none here (no run's first episode took longer than its method's s / episode)"
    )
    return (
        f"One-off costs, not in s / episode: the first episode of a run also compiles the twin's kernels (or "
        f"loads them from the disk cache) and warms up torch; {here}. The offline twin calibration of "
        "twin_start='offline' (once per machine, then cached) runs when a model is built, before its first "
        "episode: it is in no record.\n"
    )


def case_rows(case: Case, results: Results) -> list[dict[str, object]]:
    """:func:`summary_rows` of a case's results: methods compared within the drone they fly
    (:meth:`~Case.comparable_groups`), the goal set by the paper's methods (:meth:`~Case.paper_methods`: the
    extra baselines and the side studies' methods are measured against it, they never move it).

    :param case: the case.
    :param results: method → stacked records of this case (its ablation methods may be among them).
    """
    return summary_rows(results, case.comparable_groups(), case.paper_methods(), _bootstraps(case))


def _bootstraps(case: Case) -> dict[str, int]:
    """Method → the GP bootstrap episodes its runs start with (:func:`method_bootstrap`)."""
    return {name: method_bootstrap(method) for name, method in case.methods.items()}


def overtaking_episode(leader: np.ndarray, other: np.ndarray, window: int = 5) -> int | None:
    """First episode (1-based) from which the ``window``-episode moving average of the seed-mean
    reward of ``leader`` stays above that of ``other`` for ``window`` episodes.

    :param leader: (n_seeds, episodes) rewards of the method expected to overtake.
    :param other: (n_seeds, episodes) rewards of the other method.
    :param window: smoothing and persistence window.
    """
    kernel = np.ones(window) / window
    a = np.convolve(np.mean(leader, axis=0), kernel, mode="valid")
    b = np.convolve(np.mean(other, axis=0), kernel, mode="valid")
    n = min(a.size, b.size)
    above = a[:n] > b[:n]
    for i in range(n - window + 1):
        if np.all(above[i : i + window]):
            return i + window
    return None


def _verdict(ok: bool, text: str, seeds: int) -> str:
    """A claim's line: HOLDS / DOES NOT HOLD, or "cannot be judged" with fewer than :data:`MIN_SEEDS` seeds.

    :param ok: whether the data support the claim.
    :param text: the claim and its numbers.
    :param seeds: the fewest seeds among the methods it compares.
    """
    if seeds < MIN_SEEDS:
        return f"- **CANNOT BE JUDGED** with {seeds} seed{'' if seeds == 1 else 's'} (at least {MIN_SEEDS} needed): {text}"
    return f"- **{'HOLDS' if ok else 'DOES NOT HOLD'}**: {text}"


def _seeds(*rows: Mapping[str, object]) -> int:
    """The fewest seeds among the rows (of the methods a claim compares)."""
    return min(int(r["seeds"]) for r in rows)


def _rows(case: Case, results: Results) -> dict[str, dict[str, object]]:
    return {r["method"]: r for r in case_rows(case, results)}


def offline_twin_claims(case: Case, results: Results, reference: float | None) -> list[str]:
    """Case 1 (§5.2): RT from the offline twin converges faster than the baseline, higher and tighter.

    :param case: the case (its :attr:`~Case.rt_methods` and :attr:`~Case.baseline`).
    :param results: method → stacked records.
    :param reference: unused (the case is its own reference).
    :return: Markdown bullet lines, each starting with HOLDS / DOES NOT HOLD (or CANNOT BE JUDGED).
    """
    rows = _rows(case, results)
    if case.baseline not in rows:
        return []
    dd = rows[case.baseline]
    lines = []
    for name in (m for m in rows if m in case.rt_methods):
        rt = rows[name]
        e_rt, e_dd = rt["episode_90"], dd["episode_90"]  # the table's episode to 90 % (episode_to_90)
        lines.append(
            _verdict(
                e_rt is not None and (e_dd is None or e_rt < e_dd),
                "RT converges faster: it closes 90 % of the gap to the best final reward sooner "
                f"(episode to 90 %: RT {episode_text(e_rt)}, DDPG {episode_text(e_dd)}).",
                _seeds(rt, dd),
            )
        )
        lines.append(
            _verdict(
                rt["final_mean"] >= dd["final_mean"] and rt["final_std"] <= dd["final_std"],
                f"RT ends higher with less spread (RT {mean_std_text(rt['final_mean'], rt['final_std'])}, "
                f"DDPG {mean_std_text(dd['final_mean'], dd['final_std'])}).",
                _seeds(rt, dd),
            )
        )
    return lines


def online_twin_claims(case: Case, results: Results, reference: float | None) -> list[str]:
    """Case 2 (§5.3): model-free beats model-based only; the RT methods beat model-free, overtake it by
    episode ~30–60 and their assimilation cost J_p falls by orders of magnitude in 50 episodes.

    :param case: the case (its :attr:`~Case.baseline`, :attr:`~Case.model_based`, :attr:`~Case.rt_methods`).
    :param results: method → stacked records.
    :param reference: unused (the case is its own reference).
    :return: Markdown bullet lines, each starting with HOLDS / DOES NOT HOLD.
    """
    rows = _rows(case, results)
    if case.baseline not in rows or case.model_based not in rows:
        return []
    mf, mb = rows[case.baseline], rows[case.model_based]
    lines = []
    for key, label in (("final_mean", "final"), ("mean_reward", "mean")):
        lines.append(
            _verdict(
                mf[key] > mb[key],
                f"model-free > model-based on the {label} reward ({mf[key]:.2f} vs {mb[key]:.2f}).",
                _seeds(mf, mb),
            )
        )
    for name in (m for m in rows if m in case.rt_methods):
        rt = rows[name]
        for key, label in (("final_mean", "final"), ("mean_reward", "mean")):
            lines.append(
                _verdict(
                    rt[key] > mf[key],
                    f"{name} > model-free on the {label} reward ({rt[key]:.2f} vs {mf[key]:.2f}).",
                    _seeds(rt, mf),
                )
            )
        ep = overtaking_episode(results[name]["reward"], results[case.baseline]["reward"])
        lines.append(
            _verdict(
                ep is not None and ep <= 60,
                f"{name} overtakes model-free by episode ~30–60 (ours: {'never' if ep is None else ep}).",
                _seeds(rt, mf),
            )
        )
        cost = results[name].get("assimilation_cost")
        if cost is not None and cost.shape[1] >= 50 and np.all(np.isfinite(cost[:, [0, 49]])):
            drop = np.log10(np.median(cost[:, 0]) / np.median(cost[:, 49]))
            lines.append(
                _verdict(
                    drop >= 2.0,
                    f"{name}: J_p falls by ≥ 2 orders of magnitude in 50 episodes (paper: ~3; ours: {drop:.1f}).",
                    _seeds(rt),
                )
            )
    return lines


def biased_drone_claims(case: Case, results: Results, reference: float | None) -> list[str]:
    """Case 3 (§5.4): RT on a biased drone ends within 20 % of the unbiased RT final reward and of RT with
    a twin matched to the biased drone.

    :param case: the case (its :attr:`~Case.rt_methods` and :attr:`~Case.matched_twins`).
    :param results: method → stacked records.
    :param reference: the unbiased RT final reward (case 1), if it was run.
    :return: Markdown bullet lines, each starting with HOLDS / DOES NOT HOLD.
    """
    rows = _rows(case, results)
    lines = []
    for name in (m for m in rows if m in case.rt_methods):
        final = rows[name]["final_mean"]
        matched = case.matched_twins.get(name)
        for ref, label, seeds in (
            (reference, "the unbiased RT final", _seeds(rows[name])),
            (
                rows[matched]["final_mean"] if matched in rows else None,
                "RT with a twin matched to this drone",
                _seeds(rows[name], rows[matched]) if matched in rows else 0,
            ),
        ):
            if ref is None:
                continue
            gap = abs(final - ref) / abs(ref)
            lines.append(
                _verdict(
                    gap <= 0.2,
                    f"{name} final reward {final:.2f} within 20 % of {label} {ref:.2f} ({100 * gap:.0f} %).",
                    seeds,
                )
            )
    return lines


def online_twin_ablation(case: Case, study: SideStudy, results: Results) -> list[str]:
    """Case 2's ablation: model-based only ends above model-free here, against the paper, and the
    hypothesis is that the N_e GP bootstrap episodes already make the near-zero twin accurate. If so, the
    model-based method without them, or from a much worse twin, falls behind model-free (the paper's order)
    on the final reward, and on the mean reward over all episodes where that compares like with like (the
    method flies the same bootstrap episodes as model-free).

    :param case: the case (its :attr:`~Case.baseline`, :attr:`~Case.model_based`).
    :param study: the ablation (its methods).
    :param results: method → stacked records, the ablation methods included.
    :return: Markdown bullet lines: HOLDS / DOES NOT HOLD per ablation method and reward, then J_p.
    """
    rows = _rows(case, results)
    if case.baseline not in rows:
        return []
    mf, mb = rows[case.baseline], rows.get(case.model_based)
    ablations = [m for m in rows if m in study.methods]
    n_bootstrap = method_bootstrap(case.methods[case.baseline])
    lines = []
    for name in ablations:
        same_start = method_bootstrap(case.methods[name]) == n_bootstrap
        for key, label in (("final_mean", "final"), ("mean_reward", "mean")):
            if key == "mean_reward" and not same_start:
                lines.append(
                    f"- {name}: the mean reward is not compared, its first {n_bootstrap} episodes are its own "
                    "policy's, not the GP bootstrap episodes every other method flies."
                )
                continue
            standard = f"; {case.model_based}: {mb[key]:.2f}" if mb is not None else ""
            lines.append(
                _verdict(
                    mf[key] > rows[name][key],
                    f"model-free > {name} on the {label} reward ({mf[key]:.2f} vs {rows[name][key]:.2f}{standard}).",
                    _seeds(mf, rows[name]),
                )
            )
    shown = [m for m in (case.model_based, *ablations) if m in results]
    costs = {m: results[m].get("assimilation_cost") for m in shown}
    after = {
        m: (float(np.nanmedian(c[:, N_BOOTSTRAP - 1])), float(np.nanmedian(c[:, -1])))
        for m, c in costs.items()
        if c is not None and c.shape[1] >= N_BOOTSTRAP and np.any(np.isfinite(c[:, N_BOOTSTRAP - 1]))
    }
    if after:
        lines.append(
            f"- J_p on the method's own assimilation buffer after episode {N_BOOTSTRAP} / at the end (median "
            "over seeds): " + "; ".join(f"{m} {a:.3g} / {b:.3g}" for m, (a, b) in after.items()) + "."
        )
    return lines


def variant_pairs(case: Case, study: SideStudy, plain: Callable[[Method], Method]) -> dict[str, str]:
    """Each method of ``study`` that becomes one of its compared methods once ``plain`` undoes what the
    study varies → that compared method.

    :param case: the case.
    :param study: one of its side studies.
    :param plain: a method without the study's variation (its settings file, its model-based update).
    """
    pairs = {}
    for method in study.methods:
        match = [c for c in study.compared if case.methods[c] == plain(case.methods[method])]
        if match:
            pairs[method] = match[0]
    return pairs


def retuned_pairs(case: Case, study: SideStudy) -> dict[str, str]:
    """Each method of ``study`` that is one of its compared methods with other DDPG settings
    (:attr:`~sb3_twinning.experiments.study.Method.hyperparams_file`) → that compared method.

    :param case: the case.
    :param study: one of its side studies.
    """
    return variant_pairs(case, study, without_settings_file)


def without_settings_file(method: Method) -> Method:
    """``method`` with its DDPG settings file removed (its :attr:`~sb3_twinning.experiments.study.Method.hyperparams_file`).

    :param method: a method.
    """
    return dataclasses.replace(method, hyperparams_file=None)


def _gap_change(before: float, after: float, rt: str, base: str) -> str:
    """What happened to RT's lead over the baseline (``before`` → ``after``, RT − baseline)."""
    if before <= 0:
        return f"{rt} did not lead with the paper's settings"
    if after < 0:
        return f"{rt}'s lead is gone: the tuned {base} ends {-after:.2f} above"
    verb = "shrinks" if after < before else "grows"
    return f"the gap {verb} by {100 * abs(before - after) / before:.0f} %"


def tuned_settings_check(case: Case, study: SideStudy, results: Results) -> list[str]:
    """The tuned-DDPG study of cases 1 and 2: does tuning DDPG's settings (for the baseline and RT's
    model-free branch alike) help each method, and does the gap between RT and the DDPG baseline shrink?

    :param case: the case (its :attr:`~Case.baseline` and :attr:`~Case.rt_methods`).
    :param study: the study (its methods: the compared ones with the tuned settings, :func:`retuned_pairs`).
    :param results: method → stacked records, the study's methods included.
    :return: Markdown bullet lines: tuned vs default per method, then the RT − DDPG gap under both.
    """
    rows = _rows(case, results)
    pairs = {t: d for t, d in retuned_pairs(case, study).items() if t in rows and d in rows}
    lines = [
        _verdict(
            rows[tuned]["final_mean"] > rows[default]["final_mean"],
            f"{tuned} > {default} on the final reward ({rows[tuned]['final_mean']:.2f} vs "
            f"{rows[default]['final_mean']:.2f}; mean reward {rows[tuned]['mean_reward']:.2f} vs "
            f"{rows[default]['mean_reward']:.2f}; episode to 90 % {episode_text(rows[tuned]['episode_90'])} vs "
            f"{episode_text(rows[default]['episode_90'])}).",
            _seeds(rows[tuned], rows[default]),
        )
        for tuned, default in pairs.items()
    ]
    tuned_of = {d: t for t, d in pairs.items()}
    base = case.baseline
    if base not in tuned_of:
        return lines
    for rt in (m for m in case.rt_methods if m in tuned_of):
        before = rows[rt]["final_mean"] - rows[base]["final_mean"]
        after = rows[tuned_of[rt]]["final_mean"] - rows[tuned_of[base]]["final_mean"]
        change = _gap_change(before, after, rt, base)
        lines.append(
            f"- {rt} − {base} on the final reward: {before:+.2f} with the paper's settings, {after:+.2f} "
            f"with the tuned ones ({tuned_of[rt]} − {tuned_of[base]}): {change}."
        )
        lines.append(
            _verdict(
                after > 0,
                f"{tuned_of[rt]} > {tuned_of[base]} on the final reward ({rows[tuned_of[rt]]['final_mean']:.2f} "
                f"vs {rows[tuned_of[base]]['final_mean']:.2f}).",
                _seeds(rows[tuned_of[rt]], rows[tuned_of[base]]),
            )
        )
    return lines


#: The issue's goal for RT with its own tuned settings: its 90 % point at or before this episode.
OWN_TUNED_EPISODE_90 = 10


def own_tuned_check(case: Case, study: SideStudy, results: Results) -> list[str]:
    """The tuned-RT study of cases 1 and 2: RT with its own tuned settings against the DDPG baseline with
    its own tuned settings (each side tuned by the same engine, protocol and budget, docs/tuning.md), and
    the RT − DDPG gap under the paper's settings and the tuned ones, side by side.

    :param case: the case (its :attr:`~Case.baseline`).
    :param study: the study: its methods are compared RT methods with another settings file
        (:func:`retuned_pairs`); its compared methods hold the case's baseline and the baseline with a
        settings file (the tuned DDPG).
    :param results: method → stacked records, the study's methods included.
    :return: Markdown bullet lines: per tuned RT, ≥ the tuned baseline, its 90 % point, the two gaps.
    """
    rows, base = _rows(case, results), case.baseline
    if base is None:
        return []
    tuned_base = next(
        (
            c
            for c in study.compared
            if c != base and without_settings_file(case.methods[c]) == case.methods[base]
        ),
        None,
    )
    if base not in rows or tuned_base not in rows:
        return []
    lines = []
    for own, paper in retuned_pairs(case, study).items():
        if own not in rows or paper not in rows:
            continue
        mine, theirs, e90 = rows[own], rows[tuned_base], rows[own]["episode_90"]
        lines.append(
            _verdict(
                mine["final_mean"] >= theirs["final_mean"],
                f"{own} ≥ {tuned_base} on the final reward ({mean_std_text(mine['final_mean'], mine['final_std'])} "
                f"vs {mean_std_text(theirs['final_mean'], theirs['final_std'])}; mean reward "
                f"{mine['mean_reward']:.2f} vs {theirs['mean_reward']:.2f}).",
                _seeds(mine, theirs),
            )
        )
        lines.append(
            _verdict(
                e90 is not None and e90 <= OWN_TUNED_EPISODE_90,
                f"{own} reaches 90 % by episode {OWN_TUNED_EPISODE_90} (episode {episode_text(e90)}; "
                f"{tuned_base}: {episode_text(theirs['episode_90'])}, {paper}: {episode_text(rows[paper]['episode_90'])}).",
                _seeds(mine, theirs),
            )
        )
        before = rows[paper]["final_mean"] - rows[base]["final_mean"]
        after = mine["final_mean"] - theirs["final_mean"]
        lines.append(
            f"- {paper} − {base} on the final reward: {before:+.2f} with the paper's settings; {own} − "
            f"{tuned_base}, each with its own tuned settings: {after:+.2f} ({_gap_change(before, after, paper, base)})."
        )
    return lines


def generic_update_pairs(case: Case, study: SideStudy) -> dict[str, str]:
    """Each method of ``study`` that is one of its compared methods with another model-based update (its
    ``model_based`` hyperparameter) → that compared method.

    :param case: the case.
    :param study: one of its side studies.
    """

    def plain(method: Method) -> Method:
        others = {k: v for k, v in method.hyperparams.items() if k != "model_based"}
        return dataclasses.replace(method, hyperparams=others)

    return variant_pairs(case, study, plain)


def generic_update_check(case: Case, study: SideStudy, results: Results) -> list[str]:
    """The generic model-based update on the drone: does each method with it end above the same method with
    the paper's update (final reward), and where does it reach 90 %?

    :param case: the case.
    :param study: the study (its methods: compared methods with another ``model_based``,
        :func:`generic_update_pairs`).
    :param results: method → stacked records, the study's methods included.
    :return: Markdown bullet lines, one per pair.
    """
    rows = _rows(case, results)
    return [
        _verdict(
            rows[new]["final_mean"] > rows[old]["final_mean"],
            f"{new} > {old} on the final reward ({rows[new]['final_mean']:.2f} vs {rows[old]['final_mean']:.2f}; "
            f"mean reward {rows[new]['mean_reward']:.2f} vs {rows[old]['mean_reward']:.2f}; episode to 90 % "
            f"{episode_text(rows[new]['episode_90'])} vs {episode_text(rows[old]['episode_90'])}).",
            _seeds(rows[new], rows[old]),
        )
        for new, old in generic_update_pairs(case, study).items()
        if new in rows and old in rows
    ]


def _final_label(rows: Sequence[dict[str, object]]) -> str:
    """``last 10``, or ``last n post-bootstrap`` when the runs have fewer post-bootstrap episodes."""
    n = min((int(r["final_episodes"]) for r in rows), default=FINAL_EPISODES)
    return f"last {n}" if n == FINAL_EPISODES else f"last {n} post-bootstrap"


def _final_note(rows: Sequence[dict[str, object]]) -> list[str]:
    """The line that says the final reward averages fewer than 10 episodes, if it does."""
    n = min((int(r["final_episodes"]) for r in rows), default=FINAL_EPISODES)
    if n == FINAL_EPISODES:
        return []
    return [
        f"Final reward: the mean of the last {n} episodes, all there are after the {N_BOOTSTRAP} GP bootstrap "
        f"episodes (fewer than {FINAL_EPISODES}: the bootstrap episodes are never counted).\n"
    ]


def _table(rows: list[dict[str, object]]) -> str:
    head = (
        f"| method | seeds | episodes | final reward ({_final_label(rows)}) | mean reward | episode to 90 % "
        "| s / episode |\n"
    )
    head += "|---|---|---|---|---|---|---|\n"
    for r in rows:
        head += (
            f"| {r['method']} | {r['seeds']} | {r['episodes']} | {mean_std_text(r['final_mean'], r['final_std'])} | "
            f"{r['mean_reward']:.2f} | {episode_text(r['episode_90'])} | {r['wall_time_per_episode']:.3f} |\n"
        )
    if any(r["episode_90"] is None for r in rows):
        head += f"\n{NOT_REACHED} (episode to 90 %): the seed-mean reward never closed 90 % of the gap within the run.\n"
    return head


def duration_text(seconds: float) -> str:
    """``11 s``, ``3.2 min``, ``2 h 35 min``.

    :param seconds: a duration.
    """
    if seconds < 60:
        return f"{seconds:.0f} s"
    if seconds < 3600:
        return f"{seconds / 60:.1f} min"
    return f"{int(seconds // 3600)} h {int(seconds % 3600 // 60)} min"


def model_selection_markdown(folder: Path) -> str | None:
    """The model-selection table (§5.1) as Markdown, from ``folder/table.csv``.

    :param folder: the model-selection output folder.
    :return: the table, or None if the study was not run (or its table is not a regular file in a real
        folder: a symlink or FIFO is never opened, and the study is run again).
    """
    table = folder / "table.csv"
    for path in (folder, table):
        if not os.path.lexists(path):
            return None
    if not (stat.S_ISDIR(os.lstat(folder).st_mode) and stat.S_ISREG(os.lstat(table).st_mode)):
        warnings.warn(f"{table}: not a regular file in a real folder; not read", stacklevel=2)
        return None
    if os.lstat(table).st_size > 1 << 20:
        warnings.warn(f"{table}: larger than 1 MiB, not a model-selection table; not read", stacklevel=2)
        return None
    lines = ["| model | weights | ρ_x | ρ_z | ρ_θ | test error |", "|---|---|---|---|---|---|"]
    try:
        with table.open() as handle:
            rows = list(csv.DictReader(handle))
        for r in rows:
            rho = [float(r[k]) for k in ("rho_x", "rho_z", "rho_theta")]
            error = float(r["test_error"])
            lines.append(
                f"| {r['model']} | {int(r['n_weights'])} | {rho[0]:.4f} | {rho[1]:.4f} | {rho[2]:.4f} | {error:.3f} |"
            )
    except (KeyError, ValueError, TypeError, UnicodeDecodeError, csv.Error) as exc:
        warnings.warn(f"{table}: not a model-selection table ({exc!r}); not read", stacklevel=2)
        return None
    return "\n".join(lines) + "\n"


def print_summary(case: Case, results: Results) -> None:
    """Print the headline table of one case (methods compared within the drone they fly, :func:`case_rows`),
    and of each of its side studies that was run.

    :param case: the case.
    :param results: method → stacked records (the ablation methods may be among them).
    """
    rows = {r["method"]: r for r in case_rows(case, results)}
    sections = [(case.name, case.main_results(results))]
    sections += [(f"{case.name} {s.title}", case.study_results(s, results)) for s in case.studies]
    for title, shown in sections:
        if not shown:
            continue
        final_head = f"final ({_final_label([rows[m] for m in shown])})"
        width, name = max(18, len(final_head)), max(16, *(len(m) for m in shown))
        print(
            f"\n{title}: {'method':<{name}} {'seeds':>5} {final_head:>{width}} {'mean':>8} {'ep→90%':>7} {'s/ep':>6}"
        )
        for r in (rows[m] for m in shown):
            final = mean_std_text(r["final_mean"], r["final_std"])
            print(
                f"{'':{len(title) + 2}}{r['method']:<{name}} {r['seeds']:>5} {final:>{width}} {r['mean_reward']:>8.2f} {episode_text(r['episode_90']):>7} {r['wall_time_per_episode']:>6.3f}"
            )
    print(
        f"  (± sample std over seeds; ep→90%: first episode at 90 % of the gap to the best final, {NOT_REACHED} not "
        "reached; s/ep: median learning episode, one-off costs excluded)"
    )


def reference_final(results: Mapping[str, Results], cases: Mapping[str, Case]) -> float | None:
    """Seed-mean final reward of the first case's :attr:`~Case.reference_method` found in ``results``.

    :param results: case name → results.
    :param cases: case name → case.
    :return: the reference the other cases' claims compare with, or None if no such method was run.
    """
    for name, res in results.items():
        method = cases[name].reference_method
        if method in res:
            return float(np.mean(final_reward(res[method]["reward"])))
    return None


def compute_time(results: Mapping[str, Results], shared: Collection[tuple[str, str, int]] = ()) -> float:
    """Training time of the results: the per-episode wall times of every seed run, summed [s].

    This counts the runs of earlier invocations that a resumed run reused, which its own wall time does not.

    :param results: case name → results.
    :param shared: (case, method, seed) whose record is a copy of another's (trained once, counted once).
    """
    return sum(
        float(np.nansum(rec["wall_time"][i]))
        for case, res in results.items()
        for method, rec in res.items()
        for i, seed in enumerate(rec["seeds"])
        if "wall_time" in rec and (case, method, int(seed)) not in shared
    )


def write_report(
    path: Path,
    results: Mapping[str, Results],
    figures: Mapping[str, Sequence[Path]],
    cases: Mapping[str, Case],
    model_selection: str | None = None,
    wall_time: float | None = None,
    notes: Mapping[str, list[str]] | None = None,
    training_time: float | None = None,
    study_figures: Mapping[str, Mapping[str, Sequence[Path]]] | None = None,
    runs: RunCounts | None = None,
) -> Path:
    """Write ``report.md`` atomically: per case, the paper's claim, our table (:func:`case_rows`: methods
    compared within the drone they fly), the claim checks, the notes (with the methods' descriptions) and the
    figures; then a section per side study whose methods are in ``results``.

    :param path: output file.
    :param results: case name → results, in report order (a case's side-study methods may be among them).
    :param figures: case name → figure paths (linked relative to the report).
    :param cases: case name → case (e.g. :data:`~sb3_twinning.experiments.paper.CASES`).
    :param model_selection: Markdown of the model-selection table, if it was run.
    :param wall_time: wall time of the invocation that wrote the report [s].
    :param notes: case name → extra Markdown lines (findings that explain a claim).
    :param training_time: training time of all the results, resumed ones included [s] (:func:`compute_time`).
    :param study_figures: case name → study title → figure paths of that study's section.
    :param runs: how many runs were reused from disk and how many were trained by the invocation.
    """
    path = Path(path)
    parts = ["# sb3-twinning: reproduction report\n"]
    if runs is not None:
        parts.append(f"Runs: {runs}.\n")
    if training_time is not None:
        parts.append(
            f"Training time of these results: {duration_text(training_time)} (the seed runs' wall times summed, "
            "those reused from earlier runs included).\n"
        )
    if wall_time is not None:
        parts.append(f"Wall time of the run that wrote this report: {duration_text(wall_time)}.\n")
    one_off = one_off_line(results, cases)
    if one_off is not None:
        parts.append(one_off)
    parts += READING_NOTES
    if model_selection is not None:
        parts += [
            "## Model selection (paper §5.1)\n",
            f"Paper: {PAPER_MODEL_SELECTION}\n",
            model_selection,
            "",
        ]
    reference = reference_final(results, cases)
    for name, res in results.items():
        case = cases[name]
        rows = {r["method"]: r for r in case_rows(case, res)}
        main = case.main_results(res)
        parts += [
            f"## {name}\n",
            f"Paper: {case.paper}\n",
            _table([rows[m] for m in main]),
            *_final_note([rows[m] for m in main]),
        ]
        checks = case.claims(main, reference)
        if checks:
            parts += ["Claims:\n", *checks, ""]
        case_notes = [*(notes.get(name, []) if notes else []), *_descriptions(case, main)]
        if case_notes:
            parts += ["Notes:\n", *case_notes, ""]
        parts += _figure_links(figures.get(name, []), path)
        parts.append("")
        for study in case.studies:
            shown = case.study_results(study, res)
            if not shown:
                continue
            parts += [
                f"### {study.title}\n",
                f"{study.question}\n",
                _table([rows[m] for m in shown]),
                *_final_note([rows[m] for m in shown]),
            ]
            checks = study.check(case, study, res)
            if checks:
                parts += ["Checks:\n", *checks, ""]
            described = _descriptions(case, {m: r for m, r in shown.items() if m in study.methods})
            if described:
                parts += ["Notes:\n", *described, ""]
            parts += _figure_links((study_figures or {}).get(name, {}).get(study.title, []), path)
            parts.append("")
    return atomic_write_text(path, "\n".join(parts))


def _descriptions(case: Case, results: Results) -> list[str]:
    """One note line per method of ``results`` that has a description (:attr:`~sb3_twinning.experiments.study.Method.description`)."""
    specs = {m: case.methods[m] for m in results if m in case.methods}
    return [f"- {m}: {spec.description}" for m, spec in specs.items() if spec.description]


def _figure_links(figures: Sequence[Path], report: Path) -> list[str]:
    """Markdown image links, relative to the report's folder."""
    return [f"![{Path(fig).stem}]({Path(fig).relative_to(report.parent)})" for fig in figures]
