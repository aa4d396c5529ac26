"""Paper §5.1 model selection: fit the closures M1–M5 on 20 GP trajectories of FWMAV-v0, test on 80.

``python -m sb3_twinning.experiments.model_selection --out DIR`` writes

- ``DIR/table.csv``: model, n_weights, rho_x, rho_z, rho_theta (Pearson ρ between real and open-loop twin
  positions over all test points k = 1..N_c), test_error (the data term of J_p, eq. 10, averaged over
  the test trajectories: Σ_k Δt ‖ȳ_k − š_k‖²), plus train_cost, n_test_diverged and fit_seconds;
- ``DIR/weights_<model>.json`` (:mod:`sb3_twinning.envs.fwmav.twin_io` format) and ``DIR/database.npz``;
- ``DIR/fig4_trajectories.png`` and ``DIR/fig5_scatter.png`` (:mod:`~sb3_twinning.experiments.twin_figures`).

Each model starts from near-zero weights (N(0, 1e-3²)) and runs ``--n-iter`` ADAM iterations whose
learning rate decays geometrically from ``--lr`` to ``--lr-final`` (in 20 blocks,
:func:`sb3_twinning.twins.calibration.calibrate`); models run in parallel processes (``--jobs``).
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sb3_twinning.common.atomic import atomic_write_text
from sb3_twinning.common.gp_actions import GP_LENGTH_SCALE, GP_STD_FRACTION
from sb3_twinning.common.trajectories import Trajectories
from sb3_twinning.envs.fwmav.closure import MODEL_SETS
from sb3_twinning.envs.fwmav.database import generate_database
from sb3_twinning.envs.fwmav.twin import FWMAVTwin
from sb3_twinning.envs.fwmav.twin_io import twin_to_dict
from sb3_twinning.twins.calibration import calibrate

#: Columns of ``table.csv``.
COLUMNS = (
    "model",
    "n_weights",
    "rho_x",
    "rho_z",
    "rho_theta",
    "test_error",
    "train_cost",
    "n_test_diverged",
    "fit_seconds",
)


@dataclass
class FitSettings:
    """Offline-fit hyperparameters.

    :param n_iter: total ADAM iterations.
    :param lr: initial learning rate.
    :param lr_final: final learning rate (geometric decay over 20 blocks).
    :param alpha_p: α_p of eq. (10).
    :param substeps: RK4 sub-steps per cycle.
    :param seed: seed of the near-zero initial weights.
    :param normalise_states: weight each state component of J_p by 1 / its variance over the training
        set (normalised to mean 1) instead of the paper's plain 2-norm.
    """

    n_iter: int = 10000
    lr: float = 0.02
    lr_final: float = 2e-3
    alpha_p: float = 1e-6
    substeps: int = 2
    seed: int = 0
    normalise_states: bool = False


def fit_model(model: str, train: Trajectories, settings: FitSettings) -> tuple[FWMAVTwin, float, float]:
    """Fit one closure from near-zero weights (Algorithm 1 step 4 run offline, :func:`calibrate`).

    :param model: ``"M1"`` … ``"M5"``.
    :param train: training trajectories.
    :param settings: hyperparameters.
    :return: the fitted twin, its final training J_p and the wall time [s].
    """
    weights = None
    if settings.normalise_states:
        weights = 1.0 / np.var(train.states[:, 1:].reshape(-1, train.states.shape[2]), axis=0)
        weights /= weights.mean()
    twin = FWMAVTwin(
        model,
        init_scale=1e-3,
        seed=settings.seed,
        alpha_p=settings.alpha_p,
        substeps=settings.substeps,
        state_weights=weights,
    )
    start = time.perf_counter()
    report = calibrate(twin, train, settings.n_iter, settings.lr, settings.lr_final)
    return twin, float(report.costs[-1]), time.perf_counter() - start


def metrics(predictions: np.ndarray, ok: np.ndarray, test: Trajectories, dt: float) -> dict:
    """Pearson ρ of x, z, θ over all points k ≥ 1 of the finite replays, and the integrated test error.

    :param predictions: twin states (n, N+1, 6).
    :param ok: replays that stayed finite.
    :param test: the real test trajectories.
    :param dt: Δt.
    """
    if not np.any(ok):
        raise RuntimeError("every test replay diverged; no metric can be computed")
    pred, real = predictions[ok, 1:], test.states[ok, 1:]
    rho = [float(np.corrcoef(pred[..., j].ravel(), real[..., j].ravel())[0, 1]) for j in (3, 4, 5)]
    error = float(np.mean(dt * np.sum((pred - real) ** 2, axis=(1, 2))))
    return {
        "rho_x": rho[0],
        "rho_z": rho[1],
        "rho_theta": rho[2],
        "test_error": error,
        "n_test_diverged": int(np.sum(~ok)),
    }


def _study_one(args: tuple) -> tuple[dict, dict, np.ndarray, np.ndarray]:
    model, train, test, settings = args
    twin, train_cost, seconds = fit_model(model, train, settings)
    predictions, ok = twin.replay(test)
    row = {
        "model": model,
        "n_weights": twin.model.n_weights,
        **metrics(predictions, ok, test, twin.dt),
        "train_cost": train_cost,
        "fit_seconds": seconds,
    }
    return row, twin_to_dict(twin), predictions, ok


def run(
    out: Path,
    models: tuple[str, ...] = tuple(MODEL_SETS),
    n_trajectories: int = 100,
    n_train: int = 20,
    seed: int = 0,
    settings: FitSettings | None = None,
    jobs: int = 2,
    figures: bool = True,
    gp_length_scale: float = GP_LENGTH_SCALE,
    gp_std_fraction: float = GP_STD_FRACTION,
) -> list[dict]:
    """The whole study; returns the table rows.

    :param out: output directory (created).
    :param models: model sets to compare.
    :param n_trajectories: size of the GP database (paper: 100).
    :param n_train: trajectories used for fitting (paper: 20); the rest is the test set.
    :param seed: database seed.
    :param settings: fit hyperparameters.
    :param jobs: parallel worker processes.
    :param figures: write Figs. 4–5.
    :param gp_length_scale: GP length scale of the database actions [cycles].
    :param gp_std_fraction: GP standard deviation as a fraction of each action range.
    """
    unknown = [m for m in models if m not in MODEL_SETS]
    if unknown:
        raise ValueError(f"unknown model(s) {unknown}; allowed: {sorted(MODEL_SETS)}")
    if not (1 <= n_train < n_trajectories):
        raise ValueError(f"need 1 <= n_train < n_trajectories, got {n_train}, {n_trajectories}")
    settings = settings or FitSettings()
    out.mkdir(parents=True, exist_ok=True)
    database = generate_database(
        n_trajectories, seed=seed, length_scale=gp_length_scale, std_fraction=gp_std_fraction
    )
    database.save(out / "database.npz")
    train, test = database[:n_train], database[n_train:]
    tasks = [(m, train, test, settings) for m in models]
    if jobs > 1:
        with ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
            results = list(pool.map(_study_one, tasks))
    else:
        results = [_study_one(t) for t in tasks]
    rows, predictions = [], {}
    for model, (row, twin_dict, pred, ok) in zip(models, results, strict=True):
        rows.append(row)
        predictions[model] = (pred, ok)
        atomic_write_text(out / f"weights_{model}.json", json.dumps(twin_dict, indent=1))
    table = io.StringIO(newline="")
    writer = csv.DictWriter(table, fieldnames=COLUMNS)
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(out / "table.csv", table.getvalue())
    if figures:
        from sb3_twinning.experiments.twin_figures import scatter_figure, trajectory_figure

        trajectory_figure(test, predictions, out / "fig4_trajectories.png")
        scatter_figure(test, predictions, rows, out / "fig5_scatter.png")
    return rows


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point (``--help`` lists the options)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="output directory")
    parser.add_argument("--models", nargs="+", default=list(MODEL_SETS), help="model sets (default M1..M5)")
    parser.add_argument("--n-trajectories", type=int, default=100)
    parser.add_argument("--n-train", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0, help="database seed")
    parser.add_argument("--n-iter", type=int, default=FitSettings.n_iter, help="ADAM iterations per model")
    parser.add_argument("--lr", type=float, default=FitSettings.lr)
    parser.add_argument("--lr-final", type=float, default=FitSettings.lr_final)
    parser.add_argument("--alpha-p", type=float, default=FitSettings.alpha_p)
    parser.add_argument(
        "--normalise-states", action="store_true", help="J_p with per-component 1/variance weights"
    )
    parser.add_argument(
        "--gp-length-scale", type=float, default=GP_LENGTH_SCALE, help="GP length scale [cycles]"
    )
    parser.add_argument(
        "--gp-std", type=float, default=GP_STD_FRACTION, help="GP std as a fraction of the action range"
    )
    parser.add_argument("--jobs", type=int, default=2, help="parallel processes")
    parser.add_argument("--no-figures", action="store_true")
    args = parser.parse_args(argv)
    settings = FitSettings(
        n_iter=args.n_iter,
        lr=args.lr,
        lr_final=args.lr_final,
        alpha_p=args.alpha_p,
        normalise_states=args.normalise_states,
    )
    start = time.perf_counter()
    rows = run(
        args.out,
        tuple(args.models),
        args.n_trajectories,
        args.n_train,
        args.seed,
        settings,
        args.jobs,
        not args.no_figures,
        args.gp_length_scale,
        args.gp_std,
    )
    print(
        f"{'model':6s} {'n_w':>4s} {'rho_x':>7s} {'rho_z':>7s} {'rho_th':>7s} {'test_err':>9s} {'diverged':>8s}"
    )
    for r in rows:
        print(
            f"{r['model']:6s} {r['n_weights']:4d} {r['rho_x']:7.4f} {r['rho_z']:7.4f} {r['rho_theta']:7.4f} "
            f"{r['test_error']:9.4f} {r['n_test_diverged']:8d}"
        )
    print(f"wrote {args.out}/table.csv in {time.perf_counter() - start:.1f} s")


if __name__ == "__main__":
    main()
