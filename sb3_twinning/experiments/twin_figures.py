"""Figures of the model-selection study, after the paper's Figs. 4 and 5 (§5.1)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from sb3_twinning.common.atomic import atomic_write  # noqa: E402
from sb3_twinning.common.trajectories import Trajectories  # noqa: E402
from sb3_twinning.envs.fwmav.config import FWMAVConfig  # noqa: E402
from sb3_twinning.experiments.figures import method_style  # noqa: E402

_LABELS = (("x", 3, "m"), ("z", 4, "m"), ("θ", 5, "rad"))


def _save(fig: plt.Figure, path: Path) -> None:
    try:
        fig.tight_layout()
        atomic_write(path, lambda handle: fig.savefig(handle, format="png", dpi=110))
    finally:
        plt.close(fig)


def trajectory_figure(
    test: Trajectories,
    predictions: dict[str, tuple[np.ndarray, np.ndarray]],
    path: Path,
    models: tuple[str, ...] = ("M3", "M5"),
    n_show: int = 5,
) -> None:
    """Fig. 4: (a) x/R vs z/R of a few test trajectories, real vs twin; (b) x, z, θ against t f_c.

    :param test: real test trajectories.
    :param predictions: model name → (open-loop twin states, finite mask).
    :param path: PNG destination.
    :param models: models to overlay (those present in ``predictions``).
    :param n_show: number of trajectories shown (the first ones whose replays stayed finite in all models).
    """
    cfg = FWMAVConfig()
    models = tuple(m for m in models if m in predictions)
    ok = np.all([predictions[m][1] for m in models], axis=0) if models else np.ones(len(test), bool)
    shown = np.flatnonzero(ok)[:n_show]
    t = np.arange(test.states.shape[1])  # t' = t f_c, cycle index
    fig = plt.figure(figsize=(13, 6.5))
    ax_xz = fig.add_subplot(1, 2, 1)
    axes_t = [fig.add_subplot(3, 2, 2 * r + 2) for r in range(3)]
    styles = {"real": dict(color="k", lw=1.8)}
    for i, model in enumerate(models):  # each model in its colour of every figure, dashed against the real
        styles[model] = dict(color=method_style(model)["color"], lw=1.2, ls=("--", ":", "-.")[i % 3])
    for n, idx in enumerate(shown):
        series = [("real", test.states[idx])] + [(m, predictions[m][0][idx]) for m in models]
        for name, states in series:
            label = name if n == 0 else None
            ax_xz.plot(
                states[:, 3] / cfg.wing_span, states[:, 4] / cfg.wing_span, label=label, **styles[name]
            )
            for ax, (_, j, _) in zip(axes_t, _LABELS, strict=True):
                ax.plot(t, states[:, j], **styles[name])
    ax_xz.set_xlabel("x' = x / R")
    ax_xz.set_ylabel("z' = z / R")
    ax_xz.set_title("(a) open-loop test trajectories")
    ax_xz.legend()
    for ax, (name, _, unit) in zip(axes_t, _LABELS, strict=True):
        ax.set_ylabel(f"{name} [{unit}]")
    axes_t[0].set_title("(b) states against t' = t f_c")
    axes_t[-1].set_xlabel("t'")
    _save(fig, path)


def scatter_figure(
    test: Trajectories, predictions: dict[str, tuple[np.ndarray, np.ndarray]], rows: list[dict], path: Path
) -> None:
    """Fig. 5: real vs virtual x, z, θ over all test points, one column per model, ρ in each panel.

    :param test: real test trajectories.
    :param predictions: model name → (open-loop twin states, finite mask).
    :param rows: the table rows (for ρ and the test error).
    :param path: PNG destination.
    """
    fig, axes = plt.subplots(3, len(rows), figsize=(3.2 * len(rows), 9), squeeze=False)
    for c, row in enumerate(rows):
        pred, ok = predictions[row["model"]]
        for r, (name, j, unit) in enumerate(_LABELS):
            ax = axes[r, c]
            real, virt = test.states[ok, 1:, j].ravel(), pred[ok, 1:, j].ravel()
            ax.scatter(real, virt, s=2, alpha=0.3)
            lims = [min(real.min(), virt.min()), max(real.max(), virt.max())]
            ax.plot(lims, lims, "k--", lw=0.8)
            rho = row[("rho_x", "rho_z", "rho_theta")[r]]
            ax.set_title(f"{row['model']} {name}: ρ = {rho:.4f}", fontsize=9)
            ax.set_xlabel(f"real {name} [{unit}]", fontsize=8)
            ax.set_ylabel(f"virtual {name} [{unit}]", fontsize=8)
        axes[0, c].text(
            0.02, 0.92, f"test error {row['test_error']:.3g}", transform=axes[0, c].transAxes, fontsize=8
        )
    _save(fig, path)
