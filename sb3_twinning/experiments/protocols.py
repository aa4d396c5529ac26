"""The evaluation protocols of :class:`~sb3_twinning.experiments.study.Study`: how runs are trained, what is
recorded.

- :class:`EpisodeRecords` (the paper's cases): one ``learn`` for the budget in episodes; every episode's
  return, the referee's and the twin's signals and timings (:data:`~sb3_twinning.experiments.records.EPISODE_FIELDS`,
  from the episode's log row), then end-of-training records (:class:`FinalRecord`, e.g. the drone's
  evaluation flight).
- :class:`PeriodicEvaluation` (a comparison with peers on a benchmark env): ``learn`` in chunks of
  ``every`` env steps up to the budget, each followed by a deterministic evaluation on fixed-seed
  episodes (the same for every method and seed); the training wall time excludes the evaluations.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.logger import Logger

from sb3_twinning.common.baseline import episode_length
from sb3_twinning.common.policy_types import MODEL_FREE
from sb3_twinning.experiments.episode_stats import EpisodeStatsCallback, RowCapture, episode_arrays
from sb3_twinning.experiments.records import MAX_MAGNITUDE, Values, check_record
from sb3_twinning.experiments.runner import ProgressSink
from sb3_twinning.experiments.study import Budget, EvaluationProtocol, Method


@dataclass(frozen=True)
class FinalRecord:
    """End-of-training records of the methods it applies to.

    :param fields: the fields it writes (:data:`~sb3_twinning.experiments.records.FINAL_FIELDS` names).
    :param record: ``(model, method) -> field → array``.
    :param rt_only: only the RT methods have it (e.g. the assimilation buffer).
    """

    fields: tuple[str, ...]
    record: Callable[[BaseAlgorithm, Method], dict[str, np.ndarray]]
    rt_only: bool = False

    def applies(self, method: Method) -> bool:
        """Whether ``method``'s runs have these records.

        :param method: the method.
        """
        return method.entry.is_rt or not self.rt_only


@dataclass(frozen=True)
class EpisodeRecords(EvaluationProtocol):
    """Per-episode records of one ``learn`` over the budget, then :attr:`final` records (module docstring).

    A plain algorithm whose method starts from bootstrap episodes played them into its buffer when it was
    built (:func:`~sb3_twinning.common.baseline.make_baseline`): they count in the budget and in its
    Monitor's episodes, so it learns for the rest.

    :param final: the end-of-training records.
    """

    final: tuple[FinalRecord, ...] = ()
    unit = "episodes"

    def train(
        self, model: BaseAlgorithm, method: Method, budget: Budget, sink: ProgressSink | None
    ) -> dict[str, np.ndarray]:
        """One ``learn`` of the budget's episodes (see the class docstring); one ``put(1)`` per episode.

        :param model: the freshly built model.
        :param method: its method.
        :param budget: episodes, bootstrap included.
        :param sink: progress sink, or None.
        """
        prefilled = 0 if method.entry.is_rt else int(method.bootstrap_episodes or 0)
        if budget.amount <= prefilled:
            raise ValueError(f"episodes must exceed the {prefilled} bootstrap episodes, got {budget.amount}")
        capture = RowCapture()
        model.set_logger(Logger(folder=None, output_formats=[capture]))
        recorder = EpisodeStatsCallback(sink)
        initially_model_free = getattr(model.policy, "live", MODEL_FREE) == MODEL_FREE
        if sink is not None and prefilled:
            sink.put(prefilled)  # played while the model was built
        length = int(getattr(model, "episode_steps", 0)) or episode_length(model)  # RT knows its own
        model.learn((budget.amount - prefilled) * length, callback=recorder)
        rewards = np.array(model.env.envs[0].get_episode_rewards())[: budget.amount]
        arrays = episode_arrays(rewards, recorder, capture.rows, initially_model_free)
        for final in self.final:
            if final.applies(method):
                arrays.update(final.record(model, method))
        return arrays

    def check(self, arrays: Mapping[str, np.ndarray], method: Method, budget: Budget) -> None:
        """Every per-episode field with one value per episode, a finite reward, and the final fields of the
        method (:func:`~sb3_twinning.experiments.records.check_record`).

        :param arrays: the records.
        :param method: the run's method.
        :param budget: the run's budget.
        """
        fields = tuple(f for final in self.final if final.applies(method) for f in final.fields)
        check_record(arrays, budget.amount, fields)


#: Fields of one run of :class:`PeriodicEvaluation`.
EVALUATION_FIELDS = ("eval_points", "eval_steps", "eval_return", "eval_std", "train_seconds")
#: What each of them may hold: finite real numbers within ±MAX_MAGNITUDE (counts and times not negative).
EVALUATION_VALUES = {
    "eval_points": Values(0.0, MAX_MAGNITUDE),
    "eval_steps": Values(0.0, MAX_MAGNITUDE),
    "eval_return": Values(),
    "eval_std": Values(0.0, MAX_MAGNITUDE),
    "train_seconds": Values(0.0, MAX_MAGNITUDE),
}


@dataclass(frozen=True)
class PeriodicEvaluation(EvaluationProtocol):
    """Deterministic evaluations every ``every`` env steps of training (module docstring).

    Records per evaluation: ``eval_points`` (the point of the :meth:`grid` it belongs to), ``eval_steps``
    (env steps trained), ``eval_return`` (mean over the evaluation episodes), ``eval_std`` and
    ``train_seconds`` (cumulative training wall time).

    :param every: env steps between two evaluations (an RT algorithm learns whole episodes, so it may
        overshoot a point of the :meth:`grid` to its episode's end; the next chunk still ends at the next point).
    :param episodes: deterministic episodes per evaluation.
    :param seed: the evaluation episodes' seeds are ``seed``, ``seed + 1``, …
    """

    every: int = 500
    episodes: int = 10
    seed: int = 10_000
    unit = "steps"

    def grid(self, budget: int) -> np.ndarray:
        """The env steps after which a run is evaluated: ``every``, ``2 every``, …, and the budget.

        Each chunk of training ends at the first of these points it reaches (an RT algorithm at the end of
        that episode), so an overshoot never carries into the next chunk and every run of a budget has the
        same number of evaluations, the k-th after at least ``grid[k]`` steps (a point an episode longer than
        ``every`` overshot is evaluated again without training).

        :param budget: env steps of the run.
        """
        points = np.arange(self.every, budget, self.every, dtype=np.int64)
        return np.append(points, budget)

    def evaluate(self, model: BaseAlgorithm, env: object) -> tuple[float, float]:
        """Mean and std of the return of :attr:`episodes` deterministic episodes with fixed seeds.

        :param model: the model.
        :param env: an evaluation env of the model's method.
        """
        returns = []
        for i in range(self.episodes):
            obs, _ = env.reset(seed=self.seed + i)
            done, total = False, 0.0
            while not done:
                action, _ = model.predict(obs, deterministic=True)
                obs, reward, terminated, truncated, _ = env.step(action)
                total += float(reward)
                done = terminated or truncated
            returns.append(total)
        return float(np.mean(returns)), float(np.std(returns))

    def train(
        self, model: BaseAlgorithm, method: Method, budget: Budget, sink: ProgressSink | None
    ) -> dict[str, np.ndarray]:
        """Train up to the budget's steps in chunks, evaluating after each; ``put`` of the steps learnt.

        :param model: the freshly built model.
        :param method: its method (the evaluation env is a fresh one of it).
        :param budget: env steps.
        :param sink: progress sink, or None.
        """
        env = method.make_env()
        steps, returns, stds, seconds = [], [], [], []
        trained, grid = 0.0, self.grid(budget.amount)
        for target in grid:
            before = model.num_timesteps
            if before < target:  # else an episode longer than ``every`` overshot this point too
                start = time.perf_counter()
                model.learn(target - before, reset_num_timesteps=False)
                trained += time.perf_counter() - start
            mean, std = self.evaluate(model, env)
            steps.append(model.num_timesteps)
            returns.append(mean)
            stds.append(std)
            seconds.append(trained)
            if sink is not None:
                sink.put(model.num_timesteps - before)
        return {
            "eval_points": grid.astype(float),
            "eval_steps": np.array(steps, dtype=float),
            "eval_return": np.array(returns),
            "eval_std": np.array(stds),
            "train_seconds": np.array(seconds),
        }

    def check(self, arrays: Mapping[str, np.ndarray], method: Method, budget: Budget) -> None:
        """Every field, one finite real value per evaluation (:data:`EVALUATION_VALUES`), one evaluation per
        point of the :meth:`grid` (``eval_points``), each made at or after its point.

        :param arrays: the records.
        :param method: the run's method.
        :param budget: the run's budget.
        """
        missing = [f for f in EVALUATION_FIELDS if f not in arrays]
        if missing:
            raise ValueError(f"missing fields {missing}")
        n = np.shape(arrays["eval_steps"])[:1] or (0,)  # a 0-d array is as wrong as an empty one
        if any(np.shape(arrays[f]) != n for f in EVALUATION_FIELDS) or n == (0,):
            raise ValueError(
                f"fields of unequal length or empty: { {f: np.shape(arrays[f]) for f in EVALUATION_FIELDS} }"
            )
        for f in EVALUATION_FIELDS:
            EVALUATION_VALUES[f].check(f, np.asarray(arrays[f]))
        points, grid = np.asarray(arrays["eval_points"]), self.grid(budget.amount)
        if not np.array_equal(points, grid):
            raise ValueError(
                f"evaluated after the points {points.astype(int).tolist()}, the protocol's for a budget of "
                f"{budget.amount} steps are {grid.tolist()}"
            )
        steps = np.asarray(arrays["eval_steps"])
        early = np.flatnonzero(steps < grid)
        if early.size:
            k = int(early[0])
            raise ValueError(f"evaluation {k} at {int(steps[k])} steps, before its point {int(grid[k])}")
