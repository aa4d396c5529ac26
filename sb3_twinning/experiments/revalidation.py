"""Re-validation of a tuning study's best trials on seeds it never saw, before one is picked (docs/tuning.md).

rl-zoo3's Optuna study (``python -m sb3_twinning.zoo train -optimize``) ranks its trials on one unseeded run
each, and the best of many noisy single-seed values is optimistic. ``sb3-twinning revalidate`` takes the top
``k`` complete trials of a study (by the study's objective, rl-zoo3's last evaluation), trains each as the
paper's case-1 method it tunes (:data:`TUNED_METHODS`: the DDPG baseline for ``ddpg_bootstrap``, case 1's
RT for ``rtddpg``) with the trial's values on seeds ``first_seed …`` (the paper's runs use 0 … 24), and
ranks them on the case's final reward (the mean of the last 10 episodes,
:func:`~sb3_twinning.experiments.records.final_reward`), the figure the tuned settings are then judged
on at 25 seeds. It is a study of the experiment framework (:class:`~sb3_twinning.experiments.study.Study`
``revalidate-<study name>``, one method ``trial_<number>`` per trial): resumable, parallel over seeds;
``OUT/revalidate-<study name>/revalidation.md`` (and ``.json``) give every trial's values and results and
the pick.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sb3_twinning.common.atomic import atomic_write_text
from sb3_twinning.experiments.protocols import EpisodeRecords
from sb3_twinning.experiments.records import final_reward
from sb3_twinning.experiments.study import Budget, Method, Study

#: rl-zoo3 algorithm of a study → (case, method) of the paper's case it tunes: what a trial is re-run as.
TUNED_METHODS: dict[str, tuple[str, str]] = {"ddpg_bootstrap": ("case1", "ddpg"), "rtddpg": ("case1", "rt")}
#: The first seed of a re-validation: far from the paper's 0 … 24, which the tuned settings are reported on.
FIRST_SEED = 1000


@dataclass(frozen=True)
class Trial:
    """One complete trial of an Optuna study.

    :param number: the trial's number in the study (rl-zoo3's ``--trial-id``).
    :param value: its objective (rl-zoo3's last evaluation's mean return; one unseeded run).
    :param params: the sampled Optuna parameters (``one_minus_gamma``, ``batch_size_pow``, ...).
    """

    number: int
    value: float
    params: Mapping[str, Any]

    @property
    def method_name(self) -> str:
        """Its method's name in the re-validation study (``trial_18``)."""
        return f"trial_{self.number}"


def top_trials(storage: str, study_name: str, top: int) -> list[Trial]:
    """The ``top`` complete trials of an Optuna study, best first (rl-zoo3's studies maximise).

    :param storage: the Optuna storage URL (``sqlite:///tune.db``).
    :param study_name: the study's name.
    :param top: how many.
    :raises ImportError: naming the ``[zoo]`` extra if Optuna is missing.
    :raises ValueError: naming the study, if it does not exist or has no complete trial with a finite value.
    """
    try:
        import optuna
    except ImportError as exc:
        raise ImportError("re-validation reads an Optuna study: pip install 'sb3-twinning[zoo]'") from exc
    if top < 1:
        raise ValueError(f"top must be >= 1, got {top}")
    try:
        study = optuna.load_study(study_name=study_name, storage=storage)
    except KeyError as exc:
        raise ValueError(f"no study {study_name!r} in {storage}") from exc
    if study.direction != optuna.study.StudyDirection.MAXIMIZE:
        raise ValueError(f"study {study_name!r} minimises; rl-zoo3's studies maximise the mean return")
    done = [
        t
        for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))
        if t.value is not None and math.isfinite(t.value)
    ]
    if not done:
        raise ValueError(f"study {study_name!r} in {storage} has no complete trial with a finite value")
    done.sort(key=lambda t: (-t.value, t.number))
    return [Trial(t.number, float(t.value), dict(t.params)) for t in done[:top]]


def trial_method(base: Method, trial: Trial, study_name: str) -> Method:
    """``base`` with the trial's values (rl-zoo3's converted hyperparameters; the tuning keys of
    :mod:`sb3_twinning.tuning` included) replacing its settings.

    :param base: the case's method the study tunes (:data:`TUNED_METHODS`).
    :param trial: the trial.
    :param study_name: the study's name, for the description.
    """
    from sb3_twinning.zoo import convert_params

    values = convert_params(dict(trial.params))
    return dataclasses.replace(
        base,
        hyperparams={**base.hyperparams, **values},
        description=f"trial {trial.number} of the Optuna study {study_name!r} (value {trial.value:.3f})",
    )


def revalidation_study(algorithm: str, study_name: str, trials: Sequence[Trial], episodes: int) -> Study:
    """The study that re-runs ``trials`` as the case method ``algorithm`` tunes.

    :param algorithm: the rl-zoo3 algorithm of the study (a key of :data:`TUNED_METHODS`).
    :param study_name: the Optuna study's name.
    :param trials: the trials (:func:`top_trials`).
    :param episodes: episodes per run, GP bootstrap included.
    :raises ValueError: naming the algorithm, if it has no case method here.
    """
    from sb3_twinning.experiments.paper import CASES

    if algorithm not in TUNED_METHODS:
        raise ValueError(f"re-validation knows the studies of {sorted(TUNED_METHODS)}, got {algorithm!r}")
    case, method = TUNED_METHODS[algorithm]
    base = CASES[case].methods[method]
    methods = {t.method_name: trial_method(base, t, study_name) for t in trials}
    return Study(f"revalidate-{study_name}", methods, EpisodeRecords(), Budget(episodes, "episodes"))


def revalidation_rows(trials: Sequence[Trial], results: Mapping[str, Mapping[str, np.ndarray]]) -> list[dict]:
    """Per trial (in ``trials`` order): the study's value, the seeds, the per-seed final rewards, their mean,
    sample std and worst, and the mean reward over all episodes.

    :param trials: the trials.
    :param results: method → stacked records (:func:`~sb3_twinning.experiments.records.load_method`).
    """
    rows = []
    for trial in trials:
        records = results[trial.method_name]
        finals = final_reward(records["reward"])
        rows.append(
            {
                "trial": trial.number,
                "study_value": trial.value,
                "params": dict(trial.params),
                "seeds": [int(s) for s in records["seeds"]],
                "final_rewards": [float(f) for f in finals],
                "final_mean": float(finals.mean()),
                "final_std": float(finals.std(ddof=1)) if finals.size > 1 else math.nan,
                "final_worst": float(finals.min()),
                "mean_reward": float(records["reward"].mean()),
            }
        )
    return rows


def pick(rows: Sequence[Mapping[str, Any]]) -> Mapping[str, Any]:
    """The trial picked: the highest seed-mean final reward (ties: the study's order).

    :param rows: :func:`revalidation_rows`.
    """
    return max(rows, key=lambda r: r["final_mean"])


def write_revalidation(
    folder: Path, study_name: str, storage: str, rows: Sequence[Mapping[str, Any]]
) -> Path:
    """``revalidation.md`` and ``revalidation.json`` in ``folder`` (atomic writes).

    :param folder: ``OUT/revalidate-<study name>``.
    :param study_name: the Optuna study's name.
    :param storage: its storage URL.
    :param rows: :func:`revalidation_rows`.
    :return: the Markdown file.
    """
    best = pick(rows)
    seeds = rows[0]["seeds"]
    lines = [
        f"# Re-validation of the Optuna study {study_name!r}\n",
        f"Storage `{storage}`. The top {len(rows)} complete trials by the study's value (one unseeded run "
        f"each), each trained again as the case method it tunes on seeds {seeds[0]} … {seeds[-1]} "
        f"({len(seeds)} seeds the study never saw), ranked on the final reward (mean of the last 10 "
        "episodes; mean ± sample std over seeds).\n",
        "| trial | study value | final reward | worst seed | mean reward |",
        "|---|---|---|---|---|",
    ]
    for row in rows:
        std = "—" if math.isnan(row["final_std"]) else f"{row['final_std']:.2f}"
        mark = " (picked)" if row is best else ""
        lines.append(
            f"| {row['trial']}{mark} | {row['study_value']:.2f} | {row['final_mean']:.2f} ± {std} | "
            f"{row['final_worst']:.2f} | {row['mean_reward']:.2f} |"
        )
    lines.append("")
    for row in rows:
        values = ", ".join(
            f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in row["params"].items()
        )
        lines.append(f"- trial {row['trial']}: {values}")
    lines.append(
        f"\nPicked: trial {best['trial']} (final reward {best['final_mean']:.2f} on seeds {seeds[0]} … "
        f"{seeds[-1]}; study value {best['study_value']:.2f})."
    )
    folder.mkdir(parents=True, exist_ok=True)
    data = {"study": study_name, "storage": storage, "picked": best["trial"], "trials": list(rows)}
    atomic_write_text(folder / "revalidation.json", json.dumps(data, indent=1, allow_nan=True) + "\n")
    return atomic_write_text(folder / "revalidation.md", "\n".join(lines) + "\n")
