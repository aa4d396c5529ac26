"""Per-episode records of one training run, their file layout, and the statistics over seeds.

A run's ``.npz`` (written by :mod:`sb3_twinning.experiments.runner`) holds one array of length
``episodes`` per name in :data:`EPISODE_FIELDS`, plus optional end-of-training arrays
(:data:`FINAL_FIELDS`). Fields a method does not have (e.g. the assimilation cost of plain DDPG) are NaN,
and so are the timings and Q of episodes no learner saw (the baseline's bootstrap episodes): only the
reward is finite in every episode. :func:`check_record` checks exactly that, and every field's shape, dtype
(real numbers) and values (:data:`EPISODE_VALUES`, :data:`FINAL_VALUES`: finite values within
±:data:`MAX_MAGNITUDE`, except the learner's diagnostics, which may be any real value, ±inf or NaN: a
diverged critic or twin is a result, not a forgery); the runner's resume check and the loader both apply it,
so a record that was kept can always be reported. Files are read by :func:`~sb3_twinning.experiments.runner.read_result` (regular
files in real folders only, sizes checked before anything is decompressed); an entry of a case folder that
is not a study's method folder, or a file in a method folder that is not named as the runner names results,
is ignored and named in a warning (:func:`load_case`, :func:`load_method`).
"""

from __future__ import annotations

import os
import re
import stat
import warnings
from collections import Counter
from collections.abc import Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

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

#: End-of-training arrays (evaluation flight of the final live policy, assimilation buffer); d is the env's
#: state dimension (the drone's 6: [ẋ, ż, θ̇, x, z, θ]), m its action dimension (the drone's 3).
FINAL_FIELDS: dict[str, str] = {
    "flight_time": "(T,) times of the within-cycle evaluation flight",
    "flight_state": "(T, d) within-cycle reported state",
    "flight_cycle_state": "(N_c + 1, d) cycle-averaged states of the evaluation flight",
    "flight_actions": "(N_c, m) actions of the evaluation flight",
    "buffer_real": "(n_e, N_c + 1, d) real trajectories in the assimilation buffer",
    "buffer_virtual": "(n_e, N_c + 1, d) the twin's replay of them",
}


#: Largest magnitude of any finite value of a record [reward, cost, seconds, state units]: far beyond what a
#: run produces (the drone's rewards and twin costs stay below 1e4 per episode), and small enough that no
#: sum, mean or spread over seeds and episodes of them can overflow.
MAX_MAGNITUDE = 1e12


@dataclass(frozen=True)
class Values:
    """What the values of one record field may be: real numbers (float, int or bool), finite and within
    [:attr:`low`, :attr:`high`], NaN only if :attr:`missing`, ±inf only if :attr:`infinite`.

    :param low: smallest finite value.
    :param high: largest finite value.
    :param missing: NaN is allowed (the method has no such value, e.g. the baseline's twin cost).
    :param infinite: +inf and -inf are allowed (a quantity that diverged, e.g. a failed twin rollout's cost).
    """

    low: float = -MAX_MAGNITUDE
    high: float = MAX_MAGNITUDE
    missing: bool = False
    infinite: bool = False

    def __str__(self) -> str:
        marks = [m for m, on in (("NaN", self.missing), ("±inf", self.infinite)) if on]
        return f"real numbers in [{self.low:g}, {self.high:g}]" + "".join(f" or {m}" for m in marks)

    def check(self, key: str, values: np.ndarray, per_episode: bool = False) -> None:
        """ValueError naming ``key`` and where, unless every value of ``values`` is allowed.

        :param key: the field's name.
        :param values: its array.
        :param per_episode: name bad entries as 1-based episodes (a per-episode field).
        """
        if values.dtype.kind not in "biuf":
            raise ValueError(f"{key!r} has dtype {values.dtype}; allowed: {self}")
        x = values.astype(np.float64)
        finite = np.isfinite(x)
        allowed = (np.isnan(x) & self.missing) | (np.isinf(x) & self.infinite)
        for bad, what in (
            (~finite & ~allowed, "is not finite"),
            (finite & ((x < self.low) | (x > self.high)), f"is outside [{self.low:g}, {self.high:g}]"),
        ):
            if np.any(bad):
                where = (
                    f"episodes {(np.flatnonzero(bad) + 1)[:10].tolist()}"
                    if per_episode
                    else f"{np.count_nonzero(bad)} entries (the first at {tuple(np.argwhere(bad)[0].tolist())})"
                )
                raise ValueError(f"{key!r} {what} in {where}; allowed: {self}")


_INDICATOR = Values(0.0, 1.0, missing=True)
#: A learner's diagnostic (the critic's Q, the twin's costs J_p and J_a): what a critic or twin that diverged
#: gives is a run's result, the same on every rerun, so any real value, ±inf and NaN are kept (the report
#: and figures pass over what is not finite).
_DIAGNOSTIC = Values(-np.inf, np.inf, missing=True, infinite=True)
#: What each :data:`EPISODE_FIELDS` array may hold (NaN: the method or the episode has no such value).
EPISODE_VALUES: dict[str, Values] = {
    "reward": Values(),
    "live_model_free": _INDICATOR,
    "switch": _INDICATOR,
    "clone": _INDICATOR,
    "model_failure": _INDICATOR,
    "buffer_updated": _INDICATOR,
    "assimilation_cost": _DIAGNOSTIC,
    "mean_q": _DIAGNOSTIC,
    "j_live": _DIAGNOSTIC,
    "j_idle": _DIAGNOSTIC,
    "wall_time": Values(0.0, MAX_MAGNITUDE, missing=True),
}
#: The shape of each :data:`FINAL_FIELDS` array: each letter is a length ≥ 1, the same in every field of one
#: file (d, the state dimension, is the flight's and the buffer's alike).
FINAL_SHAPES: dict[str, tuple[str, ...]] = {
    "flight_time": ("T",),
    "flight_state": ("T", "d"),
    "flight_cycle_state": ("C", "d"),
    "flight_actions": ("A", "m"),
    "buffer_real": ("n", "L", "d"),
    "buffer_virtual": ("n", "L", "d"),
}
#: What each :data:`FINAL_FIELDS` array may hold (NaN: the twin's replays that diverged).
FINAL_VALUES: dict[str, Values] = {
    **{key: Values() for key in FINAL_FIELDS},
    "buffer_virtual": Values(missing=True),
}
#: The final fields a run has all of or none of, and that are stacked over the same seeds.
FINAL_GROUPS: tuple[tuple[str, ...], ...] = (
    ("flight_time", "flight_state", "flight_cycle_state", "flight_actions"),
    ("buffer_real", "buffer_virtual"),
)
_RESULT_NAME = re.compile(r"seed_(\d+)_ep(\d+)\.npz")


def _name_numbers(path: Path) -> tuple[int, int] | None:
    """Seed and episode budget of a ``seed_<seed:03d>_ep<episodes>.npz`` name as the runner writes it, or None."""
    match = _RESULT_NAME.fullmatch(path.name)
    if match is None:
        return None
    seed, episodes = int(match[1]), int(match[2])
    return (seed, episodes) if path.name == f"seed_{seed:03d}_ep{episodes}.npz" else None


def _episodes_of(path: Path) -> int:
    numbers = _name_numbers(path)
    if numbers is None:
        raise InvalidResult(f"{path}: not a seed_<seed>_ep<episodes>.npz result name")
    return numbers[1]


def _check_shapes(arrays: Mapping[str, np.ndarray], keys: Iterable[str]) -> None:
    """ValueError unless the ``keys`` arrays have their :data:`FINAL_SHAPES`, each letter one length in all."""
    lengths: dict[str, int] = {}
    for key in keys:
        shape, pattern = np.shape(arrays[key]), FINAL_SHAPES[key]
        ok = len(shape) == len(pattern)
        for n, letter in zip(shape, pattern, strict=False):
            ok = ok and n >= 1 and n == lengths.setdefault(letter, n)
        if not ok:
            known = ", ".join(f"{k}={lengths[k]}" for k in pattern if k in lengths)
            raise ValueError(
                f"{key!r} has shape {shape}, expected ({', '.join(pattern)}) with {known or 'every length >= 1'}"
            )


def check_record(arrays: Mapping[str, np.ndarray], episodes: int, final_fields: Iterable[str] = ()) -> None:
    """Check that ``arrays`` are the complete records of one run of ``episodes`` episodes, every field the
    report reads with its shape, a real dtype and allowed values (:data:`EPISODE_VALUES`,
    :data:`FINAL_SHAPES`, :data:`FINAL_VALUES`): a record that passes can always be reported.

    :param arrays: field name → array, as a run's ``.npz`` holds them.
    :param episodes: the run's episode budget.
    :param final_fields: the :data:`FINAL_FIELDS` the run must have (they depend on the method); the others
        are checked too if present, each :data:`FINAL_GROUPS` group whole or absent.
    :raises ValueError: saying what is missing or wrong.
    """
    missing = [key for key in (*EPISODE_FIELDS, *final_fields) if key not in arrays]
    missing += [
        key
        for group in FINAL_GROUPS
        if any(key in arrays for key in group)
        for key in group
        if key not in arrays and key not in missing
    ]
    if missing:
        raise ValueError(f"missing fields {missing}")
    for key in EPISODE_FIELDS:
        values = np.asarray(arrays[key])
        if values.shape != (episodes,):
            raise ValueError(f"{key!r} has shape {values.shape}, expected ({episodes},)")
        EPISODE_VALUES[key].check(key, values, per_episode=True)
    present = [key for group in FINAL_GROUPS for key in group if key in arrays]
    _check_shapes(arrays, present)
    for key in present:
        FINAL_VALUES[key].check(key, np.asarray(arrays[key]))


def read_record(path: Path) -> dict[str, np.ndarray]:
    """One run's records, checked (:func:`check_record`) against the episode budget in the file name.

    :param path: ``OUT/<case>/<method>/seed_<seed>_ep<episodes>.npz``.
    :raises InvalidResult: naming ``path``, if it cannot be read or is not a complete record.
    """
    episodes = _episodes_of(Path(path))
    arrays = read_result(path)
    try:
        check_record(arrays, episodes)
    except ValueError as exc:
        raise InvalidResult(f"{path}: {exc}") from exc
    return arrays


def _stack_finals(
    folder: Path, files: Sequence[Path], runs: Sequence[Mapping[str, np.ndarray]]
) -> dict[str, np.ndarray]:
    """Each :data:`FINAL_GROUPS` group stacked over the seeds whose arrays have the shapes most seeds have
    (the first seed's on a tie), a seed left out named in a warning; absent if most seeds do not have it."""
    out: dict[str, np.ndarray] = {}
    for group in FINAL_GROUPS:
        shapes = [tuple(np.shape(run[k]) for k in group) if group[0] in run else None for run in runs]
        common = Counter(shapes).most_common(1)[0][0]
        if common is None:
            continue
        kept = [i for i, shape in enumerate(shapes) if shape == common]
        if len(kept) < len(runs):
            left = ", ".join(files[i].name for i in range(len(runs)) if i not in kept)
            warnings.warn(
                f"{folder}: {left} left out of the {'/'.join(group)} arrays: their shapes differ from those "
                f"of the other seeds, {common}",
                stacklevel=3,
            )
        for key in group:
            out[key] = np.stack([np.asarray(runs[i][key], dtype=float) for i in kept])
    return out


def load_method(
    folder: Path, episodes: int | None = None, seeds: Sequence[int] | None = None
) -> dict[str, np.ndarray]:
    """Stack the seed files of one method: per-episode fields as (n_seeds, episodes), finals stacked.

    Only files named as the runner names them (``seed_007_ep50.npz``) are results; any other name is ignored
    (one warning names them).

    :param folder: ``OUT/<case>/<method>``.
    :param episodes: only runs with this episode budget (default: any, but all files must share one).
    :param seeds: only these seeds (default: all found).
    :return: field name → array; ``"seeds"`` holds the seeds loaded.
    :raises InvalidResult: naming the file, if a file is unreadable or incomplete (:func:`read_record`),
        or naming the folder and budgets, if the files found have different episode budgets.
    """
    pattern = f"seed_*_ep{episodes}.npz" if episodes is not None else "seed_*_ep*.npz"
    found = sorted(Path(folder).glob(pattern))
    named = {path: _name_numbers(path) for path in found}
    strays = [path.name for path, numbers in named.items() if numbers is None]
    if strays:
        warnings.warn(f"{folder}: ignored {strays}: not seed_<seed:03d>_ep<episodes>.npz names", stacklevel=2)
    wanted = None if seeds is None else set(seeds)
    files = [p for p, n in named.items() if n is not None and (wanted is None or n[0] in wanted)]
    if not files:
        raise FileNotFoundError(f"no {pattern} results in {folder} for seeds {seeds}")
    budgets = sorted({named[p][1] for p in files})
    if len(budgets) > 1:
        raise InvalidResult(
            f"{folder}: seed files of different episode budgets {budgets} cannot be stacked; choose one"
        )
    runs = [read_record(path) for path in files]
    out: dict[str, np.ndarray] = {"seeds": np.array([named[p][0] for p in files])}
    for key in EPISODE_FIELDS:
        out[key] = np.stack([np.asarray(run[key], dtype=float) for run in runs])
    out.update(_stack_finals(Path(folder), files, runs))
    return out


def load_case(
    out: Path,
    case: str,
    episodes: int | None = None,
    seeds: Sequence[int] | None = None,
    methods: Collection[str] | None = None,
) -> Results:
    """All methods of one case: the real folders of ``OUT/<case>`` (a symlink is never followed).

    What is not loaded is ignored and named in one warning: with ``methods``, every entry but those methods'
    folders; without, every entry that is not a method folder whose results load (:func:`load_method`). The
    figures folder and what the runner moved aside (``*.invalid``) are passed over silently.

    :param out: experiment output folder.
    :param case: case name (sub-folder).
    :param episodes: only runs with this episode budget (default: any).
    :param seeds: only these seeds (default: all found).
    :param methods: the study's methods (default: every folder with results); a method's folder that fails
        to load then raises (:func:`load_method`), as no other folder does.
    :raises FileNotFoundError: naming the folder, if no method's results were found.
    """
    root = Path(out) / case
    mode = os.lstat(root).st_mode if os.path.lexists(root) else None
    if mode is None or not stat.S_ISDIR(mode):
        why = (
            "" if mode is None else f" (not a real folder: results are read only from real folders in {out})"
        )
        raise FileNotFoundError(f"no results for {case!r} in {root}{why}")
    results: Results = {}
    ignored: list[str] = []
    for entry in sorted(root.iterdir()):
        if entry.name == "figures" or entry.name.endswith(".invalid"):
            continue
        if methods is not None and entry.name not in methods:
            ignored.append(f"{entry.name} (not a method of the study)")
            continue
        if not stat.S_ISDIR(os.lstat(entry).st_mode):
            ignored.append(f"{entry.name} (not a real folder)")
            continue
        try:
            results[entry.name] = load_method(entry, episodes, seeds)
        except FileNotFoundError:
            if methods is None:
                ignored.append(f"{entry.name} (no results of this budget and these seeds)")
        except InvalidResult as exc:
            if methods is not None:
                raise
            ignored.append(f"{entry.name} ({exc})")
    if ignored:
        warnings.warn(f"{root}: ignored " + "; ".join(ignored), stacklevel=2)
    if not results:
        raise FileNotFoundError(f"no results for {case!r} in {root}")
    return results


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
