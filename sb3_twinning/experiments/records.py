"""Per-episode records of one training run, their file layout, and the statistics over seeds.

A run's ``.npz`` (written by :mod:`sb3_twinning.experiments.runner`) holds one array of length
``episodes`` per name in :data:`EPISODE_FIELDS`, plus optional end-of-training arrays
(:data:`FINAL_FIELDS`). Fields a method does not have (e.g. the assimilation cost of plain DDPG) are NaN.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from scipy import stats

#: Per-episode arrays and their meaning.
EPISODE_FIELDS: dict[str, str] = {
    "reward": "real episode return Σ_k r_k (eq. 8)",
    "live_model_free": "1 if the model-free policy acted in the real environment",
    "switch": "1 if the referee switched the live policy after this episode",
    "clone": "1 if the referee cloned weights after this episode",
    "model_failure": "1 if the twin was judged unreliable (RVET fail or divergence)",
    "buffer_updated": "1 if the assimilation buffer changed",
    "assimilation_cost": "J_p after the assimilation update (eq. 10)",
    "mean_q": "mean critic Q over the episode's mini-batches",
    "j_live": "twin cost J_a of the live policy (eq. 13)",
    "j_idle": "twin cost J_a of the idle policy (eq. 13)",
    "wall_time": "seconds spent on the episode (rollout + all updates)",
}

#: End-of-training arrays (evaluation flight of the final live policy, assimilation buffer).
FINAL_FIELDS: dict[str, str] = {
    "flight_time": "(T,) times of the within-cycle evaluation flight",
    "flight_state": "(T, 6) within-cycle reported state [ẋ, ż, θ̇, x, z, θ]",
    "flight_cycle_state": "(N_c + 1, 6) cycle-averaged states of the evaluation flight",
    "flight_actions": "(N_c, 3) actions of the evaluation flight",
    "buffer_real": "(n_e, N_c + 1, 6) real trajectories in the assimilation buffer",
    "buffer_virtual": "(n_e, N_c + 1, 6) the twin's replay of them",
}


def _seed_of(path: Path) -> int:
    return int(path.stem.split("_")[1])


def load_method(
    folder: Path, episodes: int | None = None, seeds: Sequence[int] | None = None
) -> dict[str, np.ndarray]:
    """Stack the seed files of one method: per-episode fields as (n_seeds, episodes), finals stacked.

    :param folder: ``OUT/<case>/<method>``.
    :param episodes: only runs with this episode budget (default: any).
    :param seeds: only these seeds (default: all found).
    :return: field name → array; ``"seeds"`` holds the seeds loaded.
    """
    pattern = f"seed_*_ep{episodes}.npz" if episodes is not None else "seed_*.npz"
    files = sorted(Path(folder).glob(pattern))
    if seeds is not None:
        wanted = set(seeds)
        files = [p for p in files if _seed_of(p) in wanted]
    if not files:
        raise FileNotFoundError(f"no {pattern} results in {folder} for seeds {seeds}")
    runs = []
    for path in files:
        with np.load(path) as data:
            runs.append({key: data[key] for key in data.files})
    out: dict[str, np.ndarray] = {"seeds": np.array([_seed_of(p) for p in files])}
    n_episodes = min(len(run["reward"]) for run in runs)
    for key in EPISODE_FIELDS:
        if all(key in run for run in runs):
            out[key] = np.stack([np.asarray(run[key], dtype=float)[:n_episodes] for run in runs])
    for key in FINAL_FIELDS:
        if all(key in run for run in runs):
            out[key] = np.stack([run[key] for run in runs])
    return out


def load_case(
    out: Path, case: str, episodes: int | None = None, seeds: Sequence[int] | None = None
) -> dict[str, dict[str, np.ndarray]]:
    """All methods of one case.

    :param out: experiment output folder.
    :param case: case name (sub-folder).
    :param episodes: only runs with this episode budget (default: any).
    :param seeds: only these seeds (default: all found).
    """
    root = Path(out) / case
    folders = sorted(root.iterdir()) if root.exists() else []
    methods = [p for p in folders if p.is_dir() and any(p.glob("seed_*.npz"))]  # not e.g. figures/
    if not methods:
        raise FileNotFoundError(f"no results for {case!r} in {root}")
    return {m.name: load_method(m, episodes, seeds) for m in methods}


def mean_ci(values: np.ndarray, level: float = 0.95) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean over seeds (axis 0) and its Student-t confidence interval, ignoring NaN.

    :param values: (n_seeds, ...) array.
    :param level: confidence level.
    :return: (mean, lower, upper).
    """
    values = np.asarray(values, dtype=float)
    n = np.sum(np.isfinite(values), axis=0)
    with np.errstate(invalid="ignore", divide="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns (e.g. Q before training) stay NaN
        mean = np.nanmean(values, axis=0) if values.size else values
        std = np.nanstd(values, axis=0, ddof=1) if values.shape[0] > 1 else np.zeros_like(mean)
        half = stats.t.ppf(0.5 + level / 2, np.maximum(n - 1, 1)) * std / np.sqrt(np.maximum(n, 1))
    half = np.where(n > 1, half, 0.0)
    return mean, mean - half, mean + half


def final_reward(reward: np.ndarray, last: int = 10) -> np.ndarray:
    """Per-seed mean reward of the last ``last`` episodes.

    :param reward: (n_seeds, episodes).
    :param last: number of final episodes.
    """
    return np.mean(reward[:, -last:], axis=1)


def episode_reaching(curve: np.ndarray, start: float, goal: float, fraction: float = 0.9) -> int | None:
    """First episode (1-based) where ``curve`` closes ``fraction`` of the way from ``start`` to ``goal``.

    :param curve: seed-mean reward per episode.
    :param start: the reference start value.
    :param goal: the reference end value.
    :param fraction: share of the gap to close.
    :return: the episode number, or None if never reached.
    """
    threshold = start + fraction * (goal - start)
    hit = curve >= threshold if goal >= start else curve <= threshold
    idx = np.flatnonzero(hit)
    return int(idx[0]) + 1 if idx.size else None
