"""``report.md``: our headline numbers per case and method beside the paper's claims (DESIGN §5)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sb3_twinning.experiments.records import episode_reaching, final_reward

Results = dict[str, dict[str, np.ndarray]]

#: Suffix of a case-3 reference method: the same biased drone, twin calibrated offline on it.
MATCHED_SUFFIX = "_matched_twin"

#: What the paper reports, per case (DESIGN §5), quoted in the report.
PAPER: dict[str, str] = {
    "model-selection": "Pearson ρ (x, z, θ): M1 0.970/0.967/0.857, M2 0.978/0.985/0.931, M3 0.999/0.996/0.991, "
    "M4 0.999/0.995/0.983, M5 0.999/0.996/0.991.",
    "case1": "RT converges within a few tens of episodes with negligible variance; switch to model-based "
    "after C_π episodes, first MB→MF clone near episode 9; DDPG converges slower, lower and wider.",
    "case2": "Model-based alone is worst; model-free beats it; both RT variants beat both and overtake "
    "model-free near episode 30; J_p falls by ~3 orders of magnitude in the first 50 episodes.",
    "case3": "RT recovers from the biased twin and converges with low variance; the drone climbs to "
    "z ≈ 1 m with θ ≈ 0.",
}


def summary_rows(results: Results, groups: dict[str, str] | None = None) -> list[dict[str, object]]:
    """Final reward (last 10 episodes, mean ± sample std over seeds), mean reward over all episodes, and
    the episode where the seed-mean first reaches 90 % of the way from its start to the best final value
    among the comparable methods (those flying the same drone).

    :param results: method → stacked records.
    :param groups: method → comparison group (default: all methods are comparable).
    """
    groups = groups or {}
    finals = {m: final_reward(r["reward"]) for m, r in results.items()}
    best: dict[str, float] = {}
    for m, f in finals.items():
        key = groups.get(m, "")
        best[key] = max(best.get(key, -np.inf), float(np.mean(f)))
    rows = []
    for method, rec in results.items():
        curve = np.mean(rec["reward"], axis=0)
        spread = float(np.std(finals[method], ddof=1)) if len(finals[method]) > 1 else 0.0
        rows.append(
            {
                "method": method,
                "seeds": rec["reward"].shape[0],
                "episodes": rec["reward"].shape[1],
                "final_mean": float(np.mean(finals[method])),
                "final_std": spread,
                "mean_reward": float(np.mean(rec["reward"])),
                "episode_90": episode_reaching(curve, float(curve[0]), best[groups.get(method, "")]),
                "wall_time_per_episode": float(np.nanmedian(rec["wall_time"]))
                if "wall_time" in rec
                else np.nan,
            }
        )
    return rows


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


def claim_checks(case: str, results: Results, reference_final: float | None = None) -> list[str]:
    """Check the paper's claims for one case against our results.

    :param case: ``case1``, ``case2`` or ``case3``.
    :param results: method → stacked records.
    :param reference_final: unbiased RT final reward (for case 3).
    :return: Markdown bullet lines, each starting with HOLDS / DOES NOT HOLD.
    """
    rows = {r["method"]: r for r in summary_rows(results)}

    def verdict(ok: bool, text: str) -> str:
        return f"- **{'HOLDS' if ok else 'DOES NOT HOLD'}**: {text}"

    lines = []
    if case == "case1" and {"rt", "ddpg"} <= rows.keys():
        rt, dd = rows["rt"], rows["ddpg"]
        ref = dd["final_mean"]
        first = np.mean(results["rt"]["reward"][:, 0])
        e_rt = episode_reaching(np.mean(results["rt"]["reward"], axis=0), first, ref)
        e_dd = episode_reaching(np.mean(results["ddpg"]["reward"], axis=0), first, ref)
        lines.append(
            verdict(
                e_rt is not None and (e_dd is None or e_rt < e_dd),
                f"RT closes 90 % of the gap to DDPG's final reward faster (RT: episode {e_rt}, DDPG: {e_dd}).",
            )
        )
        lines.append(
            verdict(
                rt["final_mean"] >= dd["final_mean"] and rt["final_std"] <= dd["final_std"],
                f"RT ends higher with less spread (RT {rt['final_mean']:.2f} ± {rt['final_std']:.2f}, "
                f"DDPG {dd['final_mean']:.2f} ± {dd['final_std']:.2f}).",
            )
        )
    if case == "case2" and {"model_free", "model_based"} <= rows.keys():
        mf, mb = rows["model_free"], rows["model_based"]
        for key, label in (("final_mean", "final"), ("mean_reward", "mean")):
            lines.append(
                verdict(
                    mf[key] > mb[key],
                    f"model-free > model-based on the {label} reward ({mf[key]:.2f} vs {mb[key]:.2f}).",
                )
            )
        for rt_name in ("rt_max_variance", "rt_min_error"):
            if rt_name not in rows:
                continue
            rt = rows[rt_name]
            for key, label in (("final_mean", "final"), ("mean_reward", "mean")):
                lines.append(
                    verdict(
                        rt[key] > mf[key],
                        f"{rt_name} > model-free on the {label} reward ({rt[key]:.2f} vs {mf[key]:.2f}).",
                    )
                )
            ep = overtaking_episode(results[rt_name]["reward"], results["model_free"]["reward"])
            lines.append(
                verdict(
                    ep is not None and ep <= 60,
                    f"{rt_name} overtakes model-free by episode ~30–60 (ours: {ep}).",
                )
            )
            cost = results[rt_name].get("assimilation_cost")
            if cost is not None and cost.shape[1] >= 50 and np.all(np.isfinite(cost[:, [0, 49]])):
                drop = np.log10(np.median(cost[:, 0]) / np.median(cost[:, 49]))
                lines.append(
                    verdict(
                        drop >= 2.0,
                        f"{rt_name}: J_p falls by ≥ 2 orders of magnitude in 50 episodes (paper: ~3; ours: {drop:.1f}).",
                    )
                )
    if case == "case3":
        for method, row in rows.items():
            if method.endswith(MATCHED_SUFFIX):
                continue
            matched = rows.get(method + MATCHED_SUFFIX)
            for ref, label in (
                (reference_final, "the unbiased RT final"),
                (matched and matched["final_mean"], "RT with a twin matched to this drone"),
            ):
                if ref is None:
                    continue
                gap = abs(row["final_mean"] - ref) / abs(ref)
                lines.append(
                    verdict(
                        gap <= 0.2,
                        f"{method} final reward {row['final_mean']:.2f} within 20 % of {label} {ref:.2f} ({100 * gap:.0f} %).",
                    )
                )
    return lines


def _table(rows: list[dict[str, object]]) -> str:
    head = "| method | seeds | episodes | final reward (last 10) | mean reward | episode to 90 % | s / episode |\n"
    head += "|---|---|---|---|---|---|---|\n"
    for r in rows:
        head += (
            f"| {r['method']} | {r['seeds']} | {r['episodes']} | {r['final_mean']:.2f} ± {r['final_std']:.2f} | "
            f"{r['mean_reward']:.2f} | {r['episode_90']} | {r['wall_time_per_episode']:.3f} |\n"
        )
    return head


def write_report(
    path: Path,
    cases: dict[str, Results],
    figures: dict[str, list[Path]],
    model_selection: str | None = None,
    wall_time: float | None = None,
    notes: dict[str, list[str]] | None = None,
    groups: dict[str, dict[str, str]] | None = None,
) -> Path:
    """Write ``report.md``.

    :param path: output file.
    :param cases: case name → results.
    :param figures: case name → figure paths (linked relative to the report).
    :param model_selection: Markdown of the model-selection table, if it was run.
    :param wall_time: total wall time of the reproduction [s].
    :param notes: case name → extra Markdown lines (findings that explain a claim).
    :param groups: case name → method → comparison group (see :func:`summary_rows`).
    """
    path = Path(path)
    parts = ["# sb3-twinning: reproduction report\n"]
    if wall_time is not None:
        parts.append(f"Total wall time: {wall_time / 60:.1f} min.\n")
    if model_selection is not None:
        parts += [
            "## Model selection (paper §5.1)\n",
            f"Paper: {PAPER['model-selection']}\n",
            model_selection,
            "",
        ]
    reference = None
    if "case1" in cases and "rt" in cases["case1"]:
        reference = float(np.mean(final_reward(cases["case1"]["rt"]["reward"])))
    for case, results in cases.items():
        parts += [
            f"## {case}\n",
            f"Paper: {PAPER.get(case, '')}\n",
            _table(summary_rows(results, (groups or {}).get(case))),
        ]
        checks = claim_checks(case, results, reference)
        if checks:
            parts += ["Claims:\n", *checks, ""]
        if notes and notes.get(case):
            parts += ["Notes:\n", *notes[case], ""]
        for fig in figures.get(case, []):
            parts.append(f"![{fig.stem}]({Path(fig).relative_to(path.parent)})")
        parts.append("")
    path.write_text("\n".join(parts), encoding="utf-8")
    return path
