"""Per-episode records of one training run, their file layout, and the statistics over seeds.

A run's ``.npz`` (written by :mod:`sb3_twinning.experiments.runner`) holds one array of length
``episodes`` per name in :data:`EPISODE_FIELDS`, plus optional end-of-training arrays
(:data:`FINAL_FIELDS`). Fields a method does not have (e.g. the assimilation cost of plain DDPG) are NaN,
and so are the timings and Q of episodes no learner saw (the baseline's bootstrap episodes): only the
reward is finite in every episode. :func:`check_record` checks exactly that, and every file is checked
when it is loaded.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np
from scipy import stats

from sb3_twinning.common.defaults import N_BOOTSTRAP
from sb3_twinning.experiments.runner import InvalidResult, read_result

#: Method → field name → stacked array over seeds (:func:`load_method`), the results of one case.
Results = dict[str, dict[str, np.ndarray]]

#: Episodes at the end of a run whose mean is its final reward (:func:`final_reward`).
FINAL_EPISODES = 10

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


def _name_numbers(path: Path) -> tuple[int, int]:
    """Seed and episode budget from a ``seed_<seed>_ep<episodes>.npz`` name."""
    try:
        seed, episodes = path.stem.removeprefix("seed_").split("_ep")
        return int(seed), int(episodes)
    except ValueError as exc:
        raise InvalidResult(f"{path}: not a seed_<seed>_ep<episodes>.npz result name") from exc


def _seed_of(path: Path) -> int:
    return _name_numbers(path)[0]


def _episodes_of(path: Path) -> int:
    return _name_numbers(path)[1]


def check_record(arrays: Mapping[str, np.ndarray], episodes: int, final_fields: Iterable[str] = ()) -> None:
    """Check that ``arrays`` are the complete records of one run of ``episodes`` episodes.

    :param arrays: field name → array, as a run's ``.npz`` holds them.
    :param episodes: the run's episode budget.
    :param final_fields: the :data:`FINAL_FIELDS` the run must have (they depend on the method).
    :raises ValueError: saying what is missing or wrong.
    """
    missing = [key for key in (*EPISODE_FIELDS, *final_fields) if key not in arrays]
    if missing:
        raise ValueError(f"missing fields {missing}")
    for key in EPISODE_FIELDS:
        values = np.asarray(arrays[key])
        if values.shape != (episodes,):
            raise ValueError(f"{key!r} has shape {values.shape}, expected ({episodes},)")
        if not (np.issubdtype(values.dtype, np.number) or values.dtype == bool):
            raise ValueError(f"{key!r} is not numeric (dtype {values.dtype})")
    bad = np.flatnonzero(~np.isfinite(np.asarray(arrays["reward"], dtype=float)))
    if bad.size:
        raise ValueError(f"'reward' is not finite in episodes {(bad + 1).tolist()}")


def read_record(path: Path) -> dict[str, np.ndarray]:
    """One run's records, checked (:func:`check_record`) against the episode budget in the file name.

    :param path: ``OUT/<case>/<method>/seed_<seed>_ep<episodes>.npz``.
    :raises InvalidResult: naming ``path``, if it cannot be read or is not a complete record.
    """
    arrays = read_result(path)
    try:
        check_record(arrays, _episodes_of(Path(path)))
    except ValueError as exc:
        raise InvalidResult(f"{path}: {exc}") from exc
    return arrays


def load_method(
    folder: Path, episodes: int | None = None, seeds: Sequence[int] | None = None
) -> dict[str, np.ndarray]:
    """Stack the seed files of one method: per-episode fields as (n_seeds, episodes), finals stacked.

    :param folder: ``OUT/<case>/<method>``.
    :param episodes: only runs with this episode budget (default: any, but all files must share one).
    :param seeds: only these seeds (default: all found).
    :return: field name → array; ``"seeds"`` holds the seeds loaded.
    :raises InvalidResult: naming the file, if a file is unreadable or incomplete (:func:`read_record`),
        or naming the folder and budgets, if the files found have different episode budgets.
    """
    pattern = f"seed_*_ep{episodes}.npz" if episodes is not None else "seed_*_ep*.npz"
    files = sorted(Path(folder).glob(pattern))
    if seeds is not None:
        wanted = set(seeds)
        files = [p for p in files if _seed_of(p) in wanted]
    if not files:
        raise FileNotFoundError(f"no {pattern} results in {folder} for seeds {seeds}")
    budgets = sorted({_episodes_of(p) for p in files})
    if len(budgets) > 1:
        raise InvalidResult(
            f"{folder}: seed files of different episode budgets {budgets} cannot be stacked; choose one"
        )
    runs = [read_record(path) for path in files]
    out: dict[str, np.ndarray] = {"seeds": np.array([_seed_of(p) for p in files])}
    for key in EPISODE_FIELDS:
        out[key] = np.stack([np.asarray(run[key], dtype=float) for run in runs])
    for key in FINAL_FIELDS:
        if all(key in run for run in runs):
            out[key] = np.stack([run[key] for run in runs])
    return out


def load_case(
    out: Path, case: str, episodes: int | None = None, seeds: Sequence[int] | None = None
) -> Results:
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


def final_episodes(episodes: int, last: int = FINAL_EPISODES, n_bootstrap: int = N_BOOTSTRAP) -> int:
    """How many episodes the final reward averages: the last ``last``, never a bootstrap one.

    :param episodes: episodes of the run.
    :param last: the final episodes wanted.
    :param n_bootstrap: N_e, the GP bootstrap episodes at the start of every run.
    :return: ``min(last, episodes − n_bootstrap)``.
    :raises ValueError: if no episode follows the bootstrap.
    """
    if episodes <= n_bootstrap:
        raise ValueError(f"no episode after the {n_bootstrap} bootstrap episodes ({episodes} episodes)")
    return min(last, episodes - n_bootstrap)


def final_reward(
    reward: np.ndarray, last: int = FINAL_EPISODES, n_bootstrap: int = N_BOOTSTRAP
) -> np.ndarray:
    """Per-seed mean reward of the last ``last`` post-bootstrap episodes (:func:`final_episodes`: fewer
    when the run has fewer than ``last`` episodes after the N_e bootstrap ones).

    The same window for every method of a case: the first N_e episodes of every method but an ablation
    without bootstrap are GP bootstrap episodes, which say nothing about what the method learned.

    :param reward: (n_seeds, episodes).
    :param last: number of final episodes.
    :param n_bootstrap: N_e, the episodes never counted.
    """
    n = final_episodes(reward.shape[1], last, n_bootstrap)
    return np.mean(reward[:, -n:], axis=1)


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
