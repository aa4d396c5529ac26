"""Figures mirroring the paper's (Figs. 6–11), drawn from stacked per-seed records, and the choice of figures
per case (:func:`case_figures`, driven by :attr:`~sb3_twinning.experiments.case.Case.figures`).

Every curve over seeds is the seed mean with a band: the 95 % percentile-bootstrap confidence interval of
that mean (:func:`seed_band`), which never leaves the range of the seeds' values (a reward ≤ 0 stays ≤ 0, a
share of runs stays in 0–100 %); one seed has no band. A method keeps one colour (and line style) in every
figure (:func:`method_style`). Per-episode figures shade the GP bootstrap episodes and take their y-range
from the learning episodes after them.
"""

from __future__ import annotations

import dataclasses
import warnings
import zlib
from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from sb3_twinning.common.atomic import atomic_write, real_folder  # noqa: E402
from sb3_twinning.common.defaults import N_BOOTSTRAP  # noqa: E402
from sb3_twinning.envs.fwmav.config import FWMAVConfig  # noqa: E402
from sb3_twinning.experiments.case import Case, FigureKind  # noqa: E402
from sb3_twinning.experiments.records import MAX_MAGNITUDE, Results, final_reward  # noqa: E402
from sb3_twinning.experiments.report import method_bootstrap  # noqa: E402

#: What every band is, said in the figures' legends.
BAND_NOTE = "line: seed mean; band: 95 % bootstrap CI"
#: Method (or twin model) → (colour, line style) in every figure. Equal trainings under different names
#: share one (case 2's model_free is case 1's ddpg); a method with tuned settings keeps its method's colour,
#: dashed, and one with the generic model-based update dotted. Other names get a colour from :data:`_OTHER_COLOURS` chosen by the name (:func:`method_style`).
METHOD_STYLES: dict[str, tuple[str, str]] = {
    **dict.fromkeys(("ddpg", "model_free"), ("tab:blue", "-")),
    **dict.fromkeys(("ddpg_tuned", "model_free_tuned"), ("tab:blue", "--")),
    **dict.fromkeys(("rt", "rt_max_variance", "rtddpg", "rt_mass_bias"), ("tab:orange", "-")),
    **dict.fromkeys(("rt_tuned", "rt_max_variance_tuned"), ("tab:orange", "--")),
    **dict.fromkeys(("rt_min_error", "rttd3"), ("tab:red", "-")),
    "rt_min_error_tuned": ("tab:red", "--"),
    **dict.fromkeys(("rt_generic_update", "rt_max_variance_generic_update"), ("tab:orange", ":")),
    "model_based_generic_update": ("tab:brown", ":"),
    "td3": ("tab:green", "-"),
    "sac": ("tab:purple", "-"),
    "rtsac": ("tab:pink", "-"),
    "model_based": ("tab:brown", "-"),
    "model_based_no_bootstrap": ("tab:pink", "-"),
    "model_based_wide_twin": ("tab:olive", "-"),
    "rt_cop_bias": ("tab:cyan", "-"),
    "rt_mass_bias_matched_twin": ("tab:gray", "-"),
    **{
        f"M{i}": (c, "-")
        for i, c in enumerate(("tab:purple", "tab:green", "tab:blue", "tab:olive", "tab:red"), 1)
    },
}
_OTHER_COLOURS = (
    "tab:blue",
    "tab:orange",
    "tab:green",
    "tab:red",
    "tab:purple",
    "tab:brown",
    "tab:pink",
    "tab:cyan",
)
#: The drone's state entries, in the order of its records (the buffer scatter's panels).
DRONE_STATES = ("ẋ [m/s]", "ż [m/s]", "θ̇ [rad/s]", "x [m]", "z [m]", "θ [rad]")
#: The RT policies in the twin-reward figure, in the colours of the methods that fly only one of them.
POLICY_STYLES = {"model-based": METHOD_STYLES["model_based"], "model-free": METHOD_STYLES["model_free"]}


def method_style(name: str) -> dict[str, str]:
    """Matplotlib ``color`` and ``linestyle`` of a method in every figure (:data:`METHOD_STYLES`; another name
    gets a colour chosen by the name's CRC-32, the same in every run).

    :param name: a method (or twin model) name.
    """
    color, linestyle = METHOD_STYLES.get(
        name, (_OTHER_COLOURS[zlib.crc32(name.encode()) % len(_OTHER_COLOURS)], "-")
    )
    return {"color": color, "linestyle": linestyle}


def seeds_label(n: int) -> str:
    """``"1 seed"``, ``"3 seeds"``.

    :param n: number of seeds.
    """
    return f"{n} seed{'' if n == 1 else 's'}"


def seed_band(
    values: np.ndarray, level: float = 0.95, resamples: int = 1000, seed: int = 0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Seed mean (axis 0) and its percentile-bootstrap confidence interval over seeds, ignoring NaN, ±inf and
    values beyond ±:data:`~sb3_twinning.experiments.records.MAX_MAGNITUDE` (what a diverged critic or twin
    records: off any chart).

    The seeds are resampled with replacement; the interval's ends are the ``level`` percentiles of the
    resampled means, so they lie within the seeds' range (and within any bound the values respect). Fixed
    ``seed``: the same figure every time. One seed: an empty interval.

    :param values: (n_seeds, ...) array.
    :param level: confidence level.
    :param resamples: bootstrap resamples.
    :param seed: seed of the resampling.
    :return: (mean, lower, upper), each of shape ``values.shape[1:]``.
    """
    values = np.asarray(values, dtype=float)
    flat = values.reshape(values.shape[0], -1)
    finite = (np.abs(flat) <= MAX_MAGNITUDE).astype(float)  # False for NaN and ±inf too
    data = np.where(finite > 0, flat, 0.0)
    n = flat.shape[0]
    counts = np.random.default_rng(seed).multinomial(n, np.full(n, 1.0 / n), size=resamples).astype(float)
    with np.errstate(invalid="ignore", divide="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns (e.g. Q before training) stay NaN
        mean = data.sum(axis=0) / finite.sum(axis=0)
        means = (counts @ data) / (counts @ finite)
        lo, hi = np.nanpercentile(means, [50 * (1 - level), 50 * (1 + level)], axis=0)
    shape = values.shape[1:]
    return mean.reshape(shape), lo.reshape(shape), hi.reshape(shape)


def _band(
    ax: plt.Axes,
    values: np.ndarray,
    label: str,
    scale: float = 1.0,
    x: np.ndarray | None = None,
    style: dict[str, str] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Draw the seed mean and its band (:func:`seed_band`); return (x, lower, upper) as drawn."""
    mean, lo, hi = seed_band(values)
    x = np.arange(1, mean.shape[0] + 1) if x is None else x
    (line,) = ax.plot(x, scale * mean, label=label, **(style or {}))
    ax.fill_between(x, scale * lo, scale * hi, color=line.get_color(), alpha=0.2, linewidth=0)
    return x, scale * lo, scale * hi


def _mark_bootstrap(ax: plt.Axes, n_bootstrap: int) -> None:
    """Shade the GP bootstrap episodes 1 … ``n_bootstrap`` (labelled in the legend)."""
    if n_bootstrap > 0:
        ax.axvspan(
            0.5, n_bootstrap + 0.5, color="0.88", zorder=0, lw=0, label=f"GP bootstrap (ep. 1–{n_bootstrap})"
        )


def _ylim_after(ax: plt.Axes, bands: list[tuple[np.ndarray, np.ndarray, np.ndarray]], first: float) -> None:
    """Set the y-range from the bands' values at x > ``first`` (the learning episodes), with a 5 % margin."""
    after = [np.concatenate([lo[x > first], hi[x > first]]) for x, lo, hi in bands]
    values = np.concatenate(after) if after else np.array([])
    values = values[np.isfinite(values)]
    if values.size:
        low, high = float(values.min()), float(values.max())
        pad = 0.05 * (high - low) or 0.05 * abs(high) or 1.0
        ax.set_ylim(low - pad, high + pad)


def _legend(ax: plt.Axes, **kwargs: object) -> None:
    """A legend that says what the bands are."""
    ax.legend(title=BAND_NOTE, title_fontsize=7, fontsize=8, **kwargs)


def _save(fig: plt.Figure, path: Path) -> Path:
    try:
        fig.tight_layout()
        return atomic_write(path, lambda handle: fig.savefig(handle, format="png", dpi=120))
    finally:
        plt.close(fig)


def plot_rewards(results: Results, path: Path, title: str, n_bootstrap: int = N_BOOTSTRAP) -> Path:
    """Cumulative reward per episode, seed mean and 95 % bootstrap CI (Figs. 6a, 8a, 11a); the y-range is
    the learning episodes' (after the shaded GP bootstrap).

    :param results: method → stacked records.
    :param path: output PNG.
    :param title: figure title.
    :param n_bootstrap: the GP bootstrap episodes at the start of the runs (0: none shaded).
    """
    fig, ax = plt.subplots(figsize=(9, 4))
    _mark_bootstrap(ax, n_bootstrap)
    shared = _shared_bootstrap(results, n_bootstrap)
    if shared:
        who = "all" if len(shared) == len(results) else ", ".join(shared)
        first = results[shared[0]]["reward"][:, :n_bootstrap]
        _band(ax, first, f"the same GP episodes for {who}", style={"color": "0.35"})
    bands = []
    for method, rec in results.items():
        start = n_bootstrap - 1 if method in shared else 0  # from the last shared episode on
        x = np.arange(start + 1, rec["reward"].shape[1] + 1)
        label = f"{method} ({seeds_label(rec['reward'].shape[0])})"
        bands.append(_band(ax, rec["reward"][:, start:], label, x=x, style=method_style(method)))
    _ylim_after(ax, bands, n_bootstrap + 0.5)
    ax.set(xlabel="episode", ylabel="cumulative reward  Σ r_k", title=title)
    ax.grid(alpha=0.3)
    _legend(ax, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return _save(fig, path)


def _shared_bootstrap(results: Results, n_bootstrap: int) -> list[str]:
    """The methods whose first ``n_bootstrap`` rewards are the first method's, seed for seed (the same GP
    episodes), if more than one; else none.

    :param results: method → stacked records.
    :param n_bootstrap: the GP bootstrap episodes.
    """
    if n_bootstrap < 1 or not results:
        return []
    first = next(iter(results.values()))["reward"][:, :n_bootstrap]
    shared = [m for m, rec in results.items() if np.array_equal(rec["reward"][:, :n_bootstrap], first)]
    return shared if len(shared) > 1 else []


def plot_fractions(results: Results, path: Path, title: str, n_bootstrap: int = N_BOOTSTRAP) -> Path:
    """Share of runs with a model-free live policy and with a model failure (Figs. 8b–c, 11b–c).

    :param results: method → stacked records (methods without a referee are skipped).
    :param path: output PNG.
    :param title: figure title.
    :param n_bootstrap: the GP bootstrap episodes at the start of the runs (0: none shaded).
    """
    fig, (ax_mf, ax_fail) = plt.subplots(1, 2, figsize=(10, 3.6))
    for ax in (ax_mf, ax_fail):
        _mark_bootstrap(ax, n_bootstrap)
    for method, rec in results.items():
        if "model_failure" not in rec or not np.any(np.isfinite(rec["model_failure"])):
            continue
        label = f"{method} ({seeds_label(rec['reward'].shape[0])})"
        _band(ax_mf, rec["live_model_free"], label, scale=100, style=method_style(method))
        _band(ax_fail, rec["model_failure"], label, scale=100, style=method_style(method))
    ax_mf.set(xlabel="episode", ylabel="model-free live [% of runs]", ylim=(-5, 105))
    ax_fail.set(xlabel="episode", ylabel="model failure [% of runs]", ylim=(-5, 105))
    for ax in (ax_mf, ax_fail):
        ax.grid(alpha=0.3)
        _legend(ax)
    fig.suptitle(title)
    return _save(fig, path)


def plot_assimilation(results: Results, path: Path, n_bootstrap: int = N_BOOTSTRAP) -> Path:
    """Assimilation cost J_p and assimilation-buffer update rate (Fig. 10a).

    :param results: method → stacked records.
    :param path: output PNG.
    :param n_bootstrap: the GP bootstrap episodes at the start of the runs (0: none shaded).
    """
    fig, (ax_cost, ax_upd) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    for ax in (ax_cost, ax_upd):
        _mark_bootstrap(ax, n_bootstrap)
    for method, rec in results.items():
        cost = rec.get("assimilation_cost")
        if cost is None or not np.any(np.isfinite(cost)):
            continue
        drawn = np.where(cost <= MAX_MAGNITUDE, np.maximum(cost, 1e-300), np.nan)  # a diverged twin's: off it
        mean, lo, hi = seed_band(np.log10(drawn))
        x = np.arange(1, mean.shape[0] + 1)
        (line,) = ax_cost.plot(x, 10**mean, label=method, **method_style(method))
        ax_cost.fill_between(x, 10**lo, 10**hi, color=line.get_color(), alpha=0.2, linewidth=0)
        _band(ax_upd, rec["buffer_updated"], method, scale=100, style=method_style(method))
    ax_cost.set(yscale="log", ylabel="J_p (geometric mean over seeds)")
    ax_upd.set(xlabel="episode", ylabel="buffer updated [% of runs]", ylim=(-5, 105))
    for ax in (ax_cost, ax_upd):
        ax.grid(alpha=0.3)
        _legend(ax)
    return _save(fig, path)


def plot_q(results: Results, path: Path, n_bootstrap: int = N_BOOTSTRAP) -> Path:
    """Mean critic Q over the mini-batches per episode (Fig. 10b); the y-range is the learning episodes'.

    :param results: method → stacked records.
    :param path: output PNG.
    :param n_bootstrap: the GP bootstrap episodes at the start of the runs (0: none shaded).
    """
    fig, ax = plt.subplots(figsize=(9, 4))
    _mark_bootstrap(ax, n_bootstrap)
    bands = [
        _band(ax, rec["mean_q"], method, style=method_style(method))
        for method, rec in results.items()
        if "mean_q" in rec and np.any(np.isfinite(rec["mean_q"]))
    ]
    _ylim_after(ax, bands, n_bootstrap + 0.5)
    ax.set(xlabel="episode", ylabel="mean Q")
    ax.grid(alpha=0.3)
    _legend(ax, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return _save(fig, path)


def plot_buffer_scatter(rec: dict[str, np.ndarray], path: Path, title: str) -> Path:
    """Real vs twin states of the final assimilation buffers, with Pearson ρ per state (Fig. 9): one panel per
    state entry, three per row (the drone's six named, another env's ``s[i]``).

    :param rec: one method's stacked records with ``buffer_real`` and ``buffer_virtual``.
    :param path: output PNG.
    :param title: figure title.
    """
    d = rec["buffer_real"].shape[-1]
    names = DRONE_STATES if d == len(DRONE_STATES) else tuple(f"s[{i}]" for i in range(d))
    real = rec["buffer_real"].reshape(-1, d)
    virtual = rec["buffer_virtual"].reshape(-1, d)
    finite = np.all(np.isfinite(virtual), axis=1)  # replays that diverged in the twin are NaN
    real, virtual = real[finite], virtual[finite]
    rows, cols = -(-d // 3), min(d, 3)
    fig, axes = plt.subplots(rows, cols, figsize=(10 * cols / 3, 3 * rows), squeeze=False)
    for ax in axes.ravel()[d:]:
        ax.set_visible(False)
    for i, ax in enumerate(axes.ravel()[:d]):
        ax.scatter(real[:, i], virtual[:, i], s=3, alpha=0.4)
        lims = [min(real[:, i].min(), virtual[:, i].min()), max(real[:, i].max(), virtual[:, i].max())]
        ax.plot(lims, lims, "k--", lw=0.8)
        rho = np.corrcoef(real[:, i], virtual[:, i])[0, 1] if np.std(real[:, i]) > 0 else np.nan
        ax.set(xlabel=f"real {names[i]}", ylabel="twin", title=f"ρ = {rho:.3f}")
    fig.suptitle(title)
    return _save(fig, path)


def plot_flight(rec: dict[str, np.ndarray], path: Path, title: str, span: float = 0.05) -> Path:
    """The trained drone's flight, seed mean and 95 % bootstrap CI (Fig. 7): one quantity (one unit) per
    axis, the target s̃ dashed: positions x/R and z/R, pitch θ, velocities ẋ and ż, pitch rate θ̇, and the
    actions of each cycle (A_φ and β; A_off on its own axis, its range is ±0.5°).

    :param rec: one method's stacked records with the ``flight_*`` arrays.
    :param path: output PNG.
    :param title: figure title.
    :param span: wing span R used to make positions dimensionless (x' = x/R).
    """
    t = rec["flight_time"][0]
    state = rec["flight_state"]
    target = np.asarray(FWMAVConfig().target)
    fig, axes = plt.subplots(3, 2, figsize=(11, 8), sharex=True)
    panels = (
        (axes[0, 0], "position / R", ((3, "x' = x/R", 1 / span), (4, "z' = z/R", 1 / span))),
        (axes[0, 1], "pitch θ [deg]", ((5, "θ", np.degrees(1.0)),)),
        (axes[1, 0], "velocity [m/s]", ((0, "ẋ", 1.0), (1, "ż", 1.0))),
        (axes[1, 1], "pitch rate θ̇ [rad/s]", ((2, "θ̇", 1.0),)),
    )
    for ax, ylabel, series in panels:
        for (index, label, scale), color in zip(series, ("tab:blue", "tab:orange"), strict=False):
            _band(ax, state[:, :, index], label, scale=scale, x=t, style={"color": color})
            ax.axhline(
                scale * target[index], color=color, ls="--", lw=1, label=f"target {label.split(' ')[0]}"
            )
        ax.set(ylabel=ylabel)
    actions = np.degrees(rec["flight_actions"])
    edges = np.linspace(t[0], t[-1], actions.shape[1] + 1)
    centres = 0.5 * (edges[1:] + edges[:-1])
    for i, (name, color) in enumerate((("A_φ", "tab:green"), ("β", "tab:purple"))):
        _band(axes[2, 0], actions[:, :, i], name, x=centres, style={"color": color})
    axes[2, 0].set(xlabel="t [s]", ylabel="action [deg]")
    _band(axes[2, 1], actions[:, :, 2], "A_off", x=centres, style={"color": "tab:brown"})
    axes[2, 1].set(xlabel="t [s]", ylabel="A_off [deg]")
    for ax in axes.ravel():
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    fig.suptitle(f"{title} — {seeds_label(state.shape[0])}; {BAND_NOTE}")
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
        (line,) = ax.plot(mean[:, 3], mean[:, 4], label=method, **method_style(method))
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
    target = FWMAVConfig().target
    ax.plot([target[3]], [target[4]], "k*", ms=12, label="target")
    ax.set(xlabel="x [m]", ylabel="z [m] (seed-mean path)", title=title, aspect="equal")
    ax.grid(alpha=0.3)
    ax.legend()
    return _save(fig, path)


def plot_twin_rewards(
    rec: dict[str, np.ndarray], path: Path, title: str, n_bootstrap: int = N_BOOTSTRAP
) -> Path:
    """Twin rewards (−J_a) of the model-based and model-free policies, with the model-free-live and clone
    shares over seeds (Fig. 6b); the y-range is the learning episodes'.

    :param rec: one RT method's stacked records.
    :param path: output PNG.
    :param title: figure title.
    :param n_bootstrap: the GP bootstrap episodes at the start of the runs (0: none shaded).
    """
    live_mf = rec["live_model_free"] > 0.5
    j_mf = np.where(live_mf, rec["j_live"], rec["j_idle"])
    j_mb = np.where(live_mf, rec["j_idle"], rec["j_live"])
    fig, ax = plt.subplots(figsize=(9.5, 4))
    _mark_bootstrap(ax, n_bootstrap)
    bands = [
        _band(ax, -j, f"{policy} (twin)", style={"color": POLICY_STYLES[policy][0]})
        for policy, j in (("model-based", j_mb), ("model-free", j_mf))
    ]
    _ylim_after(ax, bands, n_bootstrap + 0.5)
    ax.set(
        xlabel="episode", ylabel="twin reward  −J_a", title=f"{title} — {seeds_label(rec['reward'].shape[0])}"
    )
    ax.grid(alpha=0.3)
    _legend(ax, loc="upper left", bbox_to_anchor=(1.1, 1.0))
    share = ax.twinx()
    x = np.arange(1, rec["reward"].shape[1] + 1)
    share.plot(x, 100 * np.mean(rec["live_model_free"], axis=0), "k:", label="p: model-free live [%]")
    share.bar(x, 100 * np.mean(rec["clone"], axis=0), color="0.6", alpha=0.5, label="c: clone [%]")
    share.set(ylabel="% of runs", ylim=(0, 105))
    share.legend(loc="lower left", bbox_to_anchor=(1.1, 0.0), fontsize=8)
    return _save(fig, path)


def bootstrap_episodes(case: Case, results: Results) -> int:
    """The most GP bootstrap episodes any method of ``results`` starts with (the shaded span;
    :func:`~sb3_twinning.experiments.report.method_bootstrap`).

    :param case: the case.
    :param results: method → stacked records of some of its methods.
    """
    return max((method_bootstrap(case.methods[m]) for m in results if m in case.methods), default=0)


def _rewards(case: Case, results: Results, folder: Path) -> list[Path]:
    title = f"{case.name}: cumulative reward (Fig. {case.reward_figure})"
    return [plot_rewards(results, folder / "rewards.png", title, bootstrap_episodes(case, results))]


def _referee(case: Case, results: Results, folder: Path) -> list[Path]:
    twinned = case.twinned(results)
    if not twinned:
        return []
    path, title = folder / "model_free_and_failure.png", f"{case.name}: referee"
    return [plot_fractions(twinned, path, title, bootstrap_episodes(case, twinned))]


def _twin_rewards(case: Case, results: Results, folder: Path) -> list[Path]:
    return [
        plot_twin_rewards(
            rec,
            folder / f"twin_rewards_{method}.png",
            f"{case.name} {method} (Fig. 6b)",
            bootstrap_episodes(case, {method: rec}),
        )
        for method, rec in case.twinned(results).items()
        if np.any(rec["live_model_free"] < 1)
    ]


def _assimilation(case: Case, results: Results, folder: Path) -> list[Path]:
    twinned = case.twinned(results)
    return [plot_assimilation(twinned, folder / "assimilation.png", bootstrap_episodes(case, twinned))]


def _q_value(case: Case, results: Results, folder: Path) -> list[Path]:
    return [plot_q(results, folder / "q_value.png", bootstrap_episodes(case, results))]


def _buffer(case: Case, results: Results, folder: Path) -> list[Path]:
    return [
        plot_buffer_scatter(rec, folder / f"buffer_{method}.png", f"{method}: final buffer (Fig. 9)")
        for method, rec in results.items()
        if method in case.rt_methods
        and "buffer_real" in rec
        and np.any(np.all(np.isfinite(rec["buffer_virtual"]), axis=-1))  # some replay did not diverge
    ]


def _drone_flights(results: Results) -> Results:
    """The methods of ``results`` whose evaluation flight is the drone's (its 6 states and 3 actions): the
    flight figures read them by position; another env's flight is recorded, not drawn."""
    return {
        m: rec
        for m, rec in results.items()
        if "flight_state" in rec
        and rec["flight_state"].shape[-1] == len(DRONE_STATES)
        and rec["flight_actions"].shape[-1] == 3
    }


def _flight(case: Case, results: Results, folder: Path) -> list[Path]:
    flown = _drone_flights(results)
    if not flown:
        return []
    best = max(flown, key=lambda m: float(np.mean(final_reward(flown[m]["reward"]))))
    title = f"{case.name} {best}: trained flight (Fig. 7)"
    return [plot_flight(flown[best], folder / f"flight_{best}.png", title)]


def _paths(case: Case, results: Results, folder: Path) -> list[Path]:
    flown = _drone_flights(results)
    if not flown:
        return []
    return [plot_paths(flown, folder / "paths.png", f"{case.name}: trained x–z paths (Fig. 11d)")]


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


def case_figures(case: Case, results: Results, out: Path) -> list[Path]:
    """The paper's figures of one case, in the order of :attr:`~sb3_twinning.experiments.case.Case.figures`.

    Every method of the case but its side studies' (:meth:`~sb3_twinning.experiments.case.Case.main_results`)
    is in the figures that show all methods (rewards, Q, paths: the extra baselines next to the paper's);
    the twin-related figures show the twinned methods (:meth:`~sb3_twinning.experiments.case.Case.twinned`),
    the buffer scatter the case's RT methods, the flight the method with the best final reward.

    :param case: the case.
    :param results: method → stacked records of the case's methods.
    :param out: experiment output folder; the figures go to ``OUT/<case>/figures``.
    :return: the written figure files.
    """
    shown = case.main_results(results)
    folder = real_folder(out, case.name, "figures")  # a symlink there is moved aside, never written through
    return [path for kind in case.figures for path in CASE_FIGURES[kind](case, shown, folder)]


def study_figures(case: Case, results: Results, out: Path) -> dict[str, list[Path]]:
    """The figures of a case's side-study sections (:attr:`~sb3_twinning.experiments.case.SideStudy.figures`),
    each in ``OUT/<case>/figures/<study.folder>``: the study's methods with its compared ones
    (:meth:`~sb3_twinning.experiments.case.Case.study_results`), titled "<case> <study title>".

    :param case: the case.
    :param results: method → stacked records of the case's methods, the studies' included.
    :param out: experiment output folder.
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
            path
            for kind in study.figures
            for path in CASE_FIGURES[kind](view, shown, real_folder(out, case.name, "figures", study.folder))
        ]
    return drawn
