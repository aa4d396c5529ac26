"""Where the time of ``sb3-twinning reproduce all`` goes: one seed of every method it trains, timed by part.

Run: ``python benchmarks/bench_time_breakdown.py --episodes 250 --out out/time_breakdown.json``
(``--one-per-kind``: one method of each kind, see below).

Every distinct method of ``reproduce all`` (the jobs ``reproduce`` trains once: case 2's model-free baseline
is case 1's DDPG) runs one seed as the experiments' own job does (:func:`~sb3_twinning.experiments.study.build_model`,
then the paper's protocol, :data:`~sb3_twinning.experiments.paper.PAPER_PROTOCOL`), one after the other in this
process, with one torch and one numba thread (as the runner's workers). Its wall time is split into:

- ``sb3_updates``: the SB3 algorithm's ``train`` (DDPG/TD3/SAC gradient steps: the critic and actor losses,
  the optimiser steps, the target updates);
- ``twin``: every call into the digital twin (assimilation ``fit``, the model-based ``optimize_policy``, the
  referee's twin costs and episode predictions, the buffer replay of the records);
- ``env``: ``FWMAV-v0``'s ``step`` and ``reset`` (the blade-element flight simulation);
- ``setup``: building the model (the offline twin calibration of the matched-twin method, the baselines'
  bootstrap episodes, whose env steps count as setup);
- ``records``: the end-of-training evaluation flight (Fig. 7's trajectory; the buffer replay is ``twin``);
- ``io``: writing the job's result file (``write_npz_atomic``, as the runner does);
- ``other``: the rest — SB3's rollout loop (policy forward passes, replay-buffer writes, action noise,
  callbacks, logging) and the referee's bookkeeping.

Nested calls are counted once, in the outermost timed part. Each method is reported with its share of its
own time; the totals weight every method equally, as ``reproduce all`` runs every method for the same
number of seeds (the printed total is the per-seed time of the whole study, times the seeds for the run).
With ``--one-per-kind`` only the first method of each kind runs — a kind is the algorithm, the RT mode and
the DDPG settings (:func:`kind`): methods of one kind run the same code on other drones, twin starts or
buffer strategies — and the totals weight each kind by its number of methods.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import tempfile
import time
from collections import defaultdict
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import sb3_twinning  # noqa: F401  (registers FWMAV-v0)
from sb3_twinning.experiments.paper import BUFFER, CASES, FLIGHT, PAPER_PROTOCOL
from sb3_twinning.experiments.protocols import FinalRecord
from sb3_twinning.experiments.runner import Job, write_npz_atomic
from sb3_twinning.experiments.study import Budget, build_model, canonical_jobs

STUDIES = {name: case.study for name, case in CASES.items()}

PARTS = ("sb3_updates", "twin", "env", "setup", "records", "io", "other")
#: The twin's methods that do work (the interface of :class:`~sb3_twinning.common.twin.DigitalTwin`).
TWIN_METHODS = (
    "fit",
    "optimize_policy",
    "policy_cost",
    "predict_episode_cost",
    "assimilation_cost",
    "replay",
)


class PartClock:
    """Seconds per part; a call inside another timed call counts for the outer one only."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)
        self._depth = 0

    @contextmanager
    def part(self, name: str) -> Iterator[None]:
        """Time the enclosed code as ``name`` (unless it runs inside another timed part).

        :param name: one of :data:`PARTS`.
        """
        self._depth += 1
        start = time.perf_counter()
        try:
            yield
        finally:
            self._depth -= 1
            if self._depth == 0:
                self.seconds[name] += time.perf_counter() - start

    def wrap(self, name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        """``fn`` timed as ``name``.

        :param name: one of :data:`PARTS`.
        :param fn: the callable.
        """

        def timed(*args: Any, **kwargs: Any) -> Any:
            with self.part(name):
                return fn(*args, **kwargs)

        return timed


def instrument(model: Any, clock: PartClock) -> None:
    """Time the model's SB3 updates, its twin's work and its env's steps (instance attributes shadow the
    class methods, so SB3's and the callbacks' own calls go through the timers).

    :param model: a model built by :func:`~sb3_twinning.experiments.study.build_model`.
    :param clock: the clock.
    """
    model.train = clock.wrap("sb3_updates", model.train)
    twin = getattr(model, "twin", None)
    if twin is not None:
        for name in TWIN_METHODS:
            setattr(twin, name, clock.wrap("twin", getattr(twin, name)))
    env = model.env.envs[0].unwrapped
    env.step = clock.wrap("env", env.step)
    env.reset = clock.wrap("env", env.reset)


def kind(job: Job) -> tuple[str, str, str | None]:
    """The code path of a job's method: its algorithm, RT mode and DDPG settings file.

    :param job: the job.
    """
    method = STUDIES[job.study].method_of(job)
    settings = None if method.hyperparams_file is None else method.hyperparams_file.name
    return method.algorithm, method.hyperparams.get("mode", "rt"), settings


def time_job(job: Job) -> dict[str, float]:
    """Run one job as ``reproduce`` does, timed by part.

    :param job: the job.
    :return: part → seconds, and ``total``.
    """
    clock = PartClock()
    method = STUDIES[job.study].method_of(job)
    timed_flight = FinalRecord(FLIGHT.fields, clock.wrap("records", FLIGHT.record))
    protocol = dataclasses.replace(PAPER_PROTOCOL, final=(timed_flight, BUFFER))
    start = time.perf_counter()
    with clock.part("setup"):
        model = build_model(method, job.seed)
    instrument(model, clock)
    arrays = protocol.train(model, method, Budget(job.budget), None)
    with tempfile.TemporaryDirectory() as folder, clock.part("io"):
        write_npz_atomic(Path(folder) / "result.npz", arrays)
    total = time.perf_counter() - start
    seconds = {part: clock.seconds.get(part, 0.0) for part in PARTS if part != "other"}
    seconds["other"] = total - sum(seconds.values())
    seconds["total"] = total
    return seconds


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--episodes", type=int, default=250, help="episodes per method (reproduce: 250)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("out/time_breakdown.json"))
    parser.add_argument(
        "--one-per-kind", action="store_true", help="one method of each kind (module docstring)"
    )
    args = parser.parse_args()

    import numba
    import torch

    numba.set_num_threads(1)
    torch.set_num_threads(1)
    jobs = [Job(c.name, m, args.seed, args.episodes) for c in CASES.values() for m in c.run_methods(True)]
    unique, _ = canonical_jobs(jobs, STUDIES)
    count = {k: sum(kind(j) == k for j in unique) for k in {kind(j) for j in unique}}
    timed = (
        [j for i, j in enumerate(unique) if kind(j) not in map(kind, unique[:i])]
        if args.one_per_kind
        else unique
    )
    results, weights = {}, {}
    for job in timed:
        name = f"{job.study}/{job.method}"
        results[name] = seconds = time_job(job)
        weights[name] = count[kind(job)] if args.one_per_kind else 1
        shares = "  ".join(f"{p} {100 * seconds[p] / seconds['total']:4.1f}%" for p in PARTS)
        print(f"{name:<34} {seconds['total']:7.1f} s   {shares}   (x{weights[name]})", flush=True)
    total = {p: float(sum(weights[m] * r[p] for m, r in results.items())) for p in (*PARTS, "total")}
    print(
        f"\nall {len(unique)} methods ({len(timed)} timed), one seed of {args.episodes} episodes each: "
        f"{total['total'] / 60:.1f} min; "
        + ", ".join(f"{p} {100 * total[p] / total['total']:.1f} %" for p in PARTS)
    )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    summary = {"episodes": args.episodes, "methods": results, "weights": weights, "total": total}
    args.out.write_text(json.dumps(summary, indent=1))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
