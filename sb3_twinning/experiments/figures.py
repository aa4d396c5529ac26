"""Figures mirroring the paper's (Figs. 6–11), drawn from stacked per-seed records (mean and 95 % CI), and
the choice of figures per case (:func:`case_figures`, driven by :attr:`~sb3_twinning.experiments.case.Case.figures`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from sb3_twinning.common.atomic import atomic_write  # noqa: E402
from sb3_twinning.experiments.case import Case, FigureKind  # noqa: E402
from sb3_twinning.experiments.records import Results, final_reward, mean_ci  # noqa: E402


def _band(
    ax: plt.Axes, values: np.ndarray, label: str, scale: float = 1.0, x: np.ndarray | None = None
) -> None:
    mean, lo, hi = mean_ci(values)
    x = np.arange(1, mean.shape[0] + 1) if x is None else x
    (line,) = ax.plot(x, scale * mean, label=label)
    ax.fill_between(x, scale * lo, scale * hi, color=line.get_color(), alpha=0.2, linewidth=0)


def _save(fig: plt.Figure, path: Path) -> Path:
    try:
        fig.tight_layout()
        return atomic_write(path, lambda handle: fig.savefig(handle, format="png", dpi=120))
    finally:
        plt.close(fig)


def plot_rewards(results: Results, path: Path, title: str) -> Path:
    """Cumulative reward per episode, mean and 95 % CI over seeds (Figs. 6a, 8a, 11a).

    :param results: method → stacked records.
    :param path: output PNG.
    :param title: figure title.
    """
    fig, ax = plt.subplots(figsize=(7, 4))
    for method, rec in results.items():
        _band(ax, rec["reward"], f"{method} ({rec['reward'].shape[0]} seeds)")
    ax.set(xlabel="episode", ylabel="cumulative reward  Σ r_k", title=title)
    ax.grid(alpha=0.3)
    ax.legend()
    return _save(fig, path)


def plot_fractions(results: Results, path: Path, title: str) -> Path:
    """Share of runs with a model-free live policy and with a model failure (Figs. 8b–c, 11b–c).

    :param results: method → stacked records (methods without a referee are skipped).
    :param path: output PNG.
    :param title: figure title.
    """
    fig, (ax_mf, ax_fail) = plt.subplots(1, 2, figsize=(10, 3.6))
    for method, rec in results.items():
        if "model_failure" not in rec or not np.any(np.isfinite(rec["model_failure"])):
            continue
        _band(ax_mf, rec["live_model_free"], method, scale=100)
        _band(ax_fail, rec["model_failure"], method, scale=100)
    ax_mf.set(xlabel="episode", ylabel="model-free live [% of runs]", ylim=(-5, 105))
    ax_fail.set(xlabel="episode", ylabel="model failure [% of runs]", ylim=(-5, 105))
    for ax in (ax_mf, ax_fail):
        ax.grid(alpha=0.3)
        ax.legend()
    fig.suptitle(title)
    return _save(fig, path)


def plot_assimilation(results: Results, path: Path) -> Path:
    """Assimilation cost J_p and assimilation-buffer update rate (Fig. 10a).

    :param results: method → stacked records.
    :param path: output PNG.
    """
    fig, (ax_cost, ax_upd) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    for method, rec in results.items():
        cost = rec.get("assimilation_cost")
        if cost is None or not np.any(np.isfinite(cost)):
            continue
        mean, lo, hi = mean_ci(np.log10(np.maximum(cost, 1e-300)))
        x = np.arange(1, mean.shape[0] + 1)
        (line,) = ax_cost.plot(x, 10**mean, label=method)
        ax_cost.fill_between(x, 10**lo, 10**hi, color=line.get_color(), alpha=0.2, linewidth=0)
        _band(ax_upd, rec["buffer_updated"], method, scale=100)
    ax_cost.set(yscale="log", ylabel="J_p (geometric mean over seeds)")
    ax_upd.set(xlabel="episode", ylabel="buffer updated [% of runs]")
    for ax in (ax_cost, ax_upd):
        ax.grid(alpha=0.3)
        ax.legend()
    return _save(fig, path)


def plot_q(results: Results, path: Path) -> Path:
    """Mean critic Q over the mini-batches per episode (Fig. 10b).

    :param results: method → stacked records.
    :param path: output PNG.
    """
    fig, ax = plt.subplots(figsize=(7, 4))
    for method, rec in results.items():
        if "mean_q" in rec and np.any(np.isfinite(rec["mean_q"])):
            _band(ax, rec["mean_q"], method)
    ax.set(xlabel="episode", ylabel="mean Q")
    ax.grid(alpha=0.3)
    ax.legend()
    return _save(fig, path)


def plot_buffer_scatter(rec: dict[str, np.ndarray], path: Path, title: str) -> Path:
    """Real vs twin states of the final assimilation buffers, with Pearson ρ per state (Fig. 9).

    :param rec: one method's stacked records with ``buffer_real`` and ``buffer_virtual``.
    :param path: output PNG.
    :param title: figure title.
    """
    names = ("ẋ [m/s]", "ż [m/s]", "θ̇ [rad/s]", "x [m]", "z [m]", "θ [rad]")
    real = rec["buffer_real"].reshape(-1, 6)
    virtual = rec["buffer_virtual"].reshape(-1, 6)
    finite = np.all(np.isfinite(virtual), axis=1)  # replays that diverged in the twin are NaN
    real, virtual = real[finite], virtual[finite]
    fig, axes = plt.subplots(2, 3, figsize=(10, 6))
    for i, ax in enumerate(axes.ravel()):
        ax.scatter(real[:, i], virtual[:, i], s=3, alpha=0.4)
        lims = [min(real[:, i].min(), virtual[:, i].min()), max(real[:, i].max(), virtual[:, i].max())]
        ax.plot(lims, lims, "k--", lw=0.8)
        rho = np.corrcoef(real[:, i], virtual[:, i])[0, 1] if np.std(real[:, i]) > 0 else np.nan
        ax.set(xlabel=f"real {names[i]}", ylabel="twin", title=f"ρ = {rho:.3f}")
    fig.suptitle(title)
    return _save(fig, path)


def plot_flight(rec: dict[str, np.ndarray], path: Path, title: str, span: float = 0.05) -> Path:
    """The trained drone's flight: positions, velocities and actions, mean and 95 % CI (Fig. 7).

    :param rec: one method's stacked records with the ``flight_*`` arrays.
    :param path: output PNG.
    :param title: figure title.
    :param span: wing span R used to make positions dimensionless (x' = x/R).
    """
    t = rec["flight_time"][0]
    state = rec["flight_state"]
    fig, axes = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    _band(axes[0], state[:, :, 3] / span, "x' = x/R", x=t)
    _band(axes[0], state[:, :, 4] / span, "z' = z/R", x=t)
    _band(axes[0], np.degrees(state[:, :, 5]), "θ [deg]", x=t)
    axes[0].set(ylabel="position")
    _band(axes[1], state[:, :, 0], "ẋ [m/s]", x=t)
    _band(axes[1], state[:, :, 1], "ż [m/s]", x=t)
    _band(axes[1], state[:, :, 2], "θ̇ [rad/s]", x=t)
    axes[1].set(ylabel="velocity")
    actions = np.degrees(rec["flight_actions"])
    n_cycles = actions.shape[1]
    edges = np.linspace(t[0], t[-1], n_cycles + 1)
    centres = 0.5 * (edges[1:] + edges[:-1])
    for i, name in enumerate(("A_φ", "β", "A_off")):
        _band(axes[2], actions[:, :, i], f"{name} [deg]", x=centres)
    axes[2].set(xlabel="t [s]", ylabel="action")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    fig.suptitle(title)
    return _save(fig, path)


def plot_paths(results: Results, path: Path, title: str, every: int = 5) -> Path:
    """Mean x–z paths of the trained drones with heading arrows every ``every`` cycles (Fig. 11d).

    :param results: method → stacked records with ``flight_cycle_state``.
    :param path: output PNG.
    :param title: figure title.
    :param every: cycles between heading arrows.
    """
    fig, ax = plt.subplots(figsize=(5, 6))
    for method, rec in results.items():
        if "flight_cycle_state" not in rec:
            continue
        mean = np.mean(rec["flight_cycle_state"], axis=0)
        (line,) = ax.plot(mean[:, 3], mean[:, 4], label=method)
        for k in range(0, mean.shape[0], every):
            dx, dz = 0.08 * np.cos(mean[k, 5]), 0.08 * np.sin(mean[k, 5])
            ax.arrow(
                mean[k, 3],
                mean[k, 4],
                dx,
                dz,
                color=line.get_color(),
                head_width=0.02,
                length_includes_head=True,
            )
    ax.plot([0], [1], "r*", ms=12, label="target")
    ax.set(xlabel="x [m]", ylabel="z [m]", title=title, aspect="equal")
    ax.grid(alpha=0.3)
    ax.legend()
    return _save(fig, path)


def plot_twin_rewards(rec: dict[str, np.ndarray], path: Path, title: str) -> Path:
    """Twin rewards (−J_a) of the model-based and model-free policies, with the model-free-live and clone
    shares over seeds (Fig. 6b).

    :param rec: one RT method's stacked records.
    :param path: output PNG.
    :param title: figure title.
    """
    live_mf = rec["live_model_free"] > 0.5
    j_mf = np.where(live_mf, rec["j_live"], rec["j_idle"])
    j_mb = np.where(live_mf, rec["j_idle"], rec["j_live"])
    fig, ax = plt.subplots(figsize=(7, 4))
    _band(ax, -j_mb, "model-based (twin)")
    _band(ax, -j_mf, "model-free (twin)")
    ax.set(xlabel="episode", ylabel="twin reward  −J_a", title=title)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left")
    share = ax.twinx()
    x = np.arange(1, rec["reward"].shape[1] + 1)
    share.plot(x, 100 * np.mean(rec["live_model_free"], axis=0), "k:", label="p: model-free live [%]")
    share.bar(x, 100 * np.mean(rec["clone"], axis=0), color="0.6", alpha=0.5, label="c: clone [%]")
    share.set(ylabel="% of runs", ylim=(0, 105))
    share.legend(loc="lower right")
    return _save(fig, path)


def _rewards(case: Case, results: Results, folder: Path) -> list[Path]:
    title = f"{case.name}: cumulative reward (Fig. {case.reward_figure})"
    return [plot_rewards(results, folder / "rewards.png", title)]


def _referee(case: Case, results: Results, folder: Path) -> list[Path]:
    twinned = case.twinned(results)
    if not twinned:
        return []
    return [plot_fractions(twinned, folder / "model_free_and_failure.png", f"{case.name}: referee")]


def _twin_rewards(case: Case, results: Results, folder: Path) -> list[Path]:
    return [
        plot_twin_rewards(rec, folder / f"twin_rewards_{method}.png", f"{case.name} {method} (Fig. 6b)")
        for method, rec in case.twinned(results).items()
        if np.any(rec["live_model_free"] < 1)
    ]


def _assimilation(case: Case, results: Results, folder: Path) -> list[Path]:
    return [plot_assimilation(case.twinned(results), folder / "assimilation.png")]


def _q_value(case: Case, results: Results, folder: Path) -> list[Path]:
    return [plot_q(results, folder / "q_value.png")]


def _buffer(case: Case, results: Results, folder: Path) -> list[Path]:
    return [
        plot_buffer_scatter(rec, folder / f"buffer_{method}.png", f"{method}: final buffer (Fig. 9)")
        for method, rec in results.items()
        if method in case.rt_methods and "buffer_real" in rec
    ]


def _flight(case: Case, results: Results, folder: Path) -> list[Path]:
    best = max(results, key=lambda m: float(np.mean(final_reward(results[m]["reward"]))))
    title = f"{case.name} {best}: trained flight (Fig. 7)"
    return [plot_flight(results[best], folder / f"flight_{best}.png", title)]


def _paths(case: Case, results: Results, folder: Path) -> list[Path]:
    return [plot_paths(results, folder / "paths.png", f"{case.name}: trained x–z paths (Fig. 11d)")]


#: How each :data:`~sb3_twinning.experiments.case.FigureKind` is drawn: ``draw(case, results, folder)``
#: returns the written files (none when the case has nothing to show, e.g. no twinned method).
CASE_FIGURES: dict[FigureKind, Callable[[Case, Results, Path], list[Path]]] = {
    "rewards": _rewards,
    "referee": _referee,
    "twin_rewards": _twin_rewards,
    "assimilation": _assimilation,
    "q_value": _q_value,
    "buffer": _buffer,
    "flight": _flight,
    "paths": _paths,
}


def case_figures(case: Case, results: Results, folder: Path) -> list[Path]:
    """The paper's figures of one case, in the order of :attr:`~sb3_twinning.experiments.case.Case.figures`.

    Every method of the case but its side studies' (:meth:`~sb3_twinning.experiments.case.Case.main_results`)
    is in the figures that show all methods (rewards, Q, paths: the extra baselines next to the paper's);
    the twin-related figures show the twinned methods (:meth:`~sb3_twinning.experiments.case.Case.twinned`),
    the buffer scatter the case's RT methods, the flight the method with the best final reward.

    :param case: the case.
    :param results: method → stacked records of the case's methods.
    :param folder: output folder.
    :return: the written figure files.
    """
    shown = case.main_results(results)
    return [path for kind in case.figures for path in CASE_FIGURES[kind](case, shown, folder)]


def study_figures(case: Case, results: Results, folder: Path) -> dict[str, list[Path]]:
    """The figures of a case's side-study sections (:attr:`~sb3_twinning.experiments.case.SideStudy.figures`),
    each in ``folder/<study.folder>``: the study's methods with its compared ones
    (:meth:`~sb3_twinning.experiments.case.Case.study_results`), titled "<case> <study title>".

    :param case: the case.
    :param results: method → stacked records of the case's methods, the studies' included.
    :param folder: the case's figure folder.
    :return: study title → the written figure files (no entry for a study none of whose methods was run).
    """
    drawn = {}
    for study in case.studies:
        shown = case.study_results(study, results)
        if not shown:
            continue
        view = dataclasses.replace(
            case, study=dataclasses.replace(case.study, name=f"{case.name} {study.title}")
        )
        drawn[study.title] = [
            path for kind in study.figures for path in CASE_FIGURES[kind](view, shown, folder / study.folder)
        ]
    return drawn
