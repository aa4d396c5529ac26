"""Run many (case, method, seed) jobs in parallel, resumably: Ray if installed, else a process pool.

Each finished job's arrays are written atomically (temporary file + ``os.replace``) to
``OUT/<case>/<method>/seed_<seed>_ep<episodes>.npz`` by the driver, so an interrupted run resumes by
skipping the files that exist (a different episode budget is a different file), and a worker on a remote
Ray cluster needs no shared file system. A job that fails does not stop the others: their results are
still written, and the failures are raised together at the end. Workers report finished episodes through
a queue; the driver shows two progress bars (seeds, episodes).
"""

from __future__ import annotations

import os
import queue as queue_module
import tempfile
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from multiprocessing import Manager
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from tqdm.auto import tqdm


class ProgressSink(Protocol):
    """Where a worker reports finished episodes (anything with ``put``)."""

    def put(self, item: Any) -> None: ...


@dataclass(frozen=True)
class Job:
    """One training run.

    :param case: experiment name, e.g. ``"case2"``.
    :param method: method name within the case, e.g. ``"rt_max_variance"``.
    :param seed: random seed.
    :param episodes: real-environment episodes to train for.
    """

    case: str
    method: str
    seed: int
    episodes: int

    def path(self, out: Path) -> Path:
        """Result file of this job below ``out``.

        :param out: experiment output folder.
        """
        return Path(out) / self.case / self.method / f"seed_{self.seed:03d}_ep{self.episodes}.npz"


JobFunction = Callable[[Job, ProgressSink | None], dict[str, np.ndarray]]


class JobsFailed(RuntimeError):
    """Some jobs raised; the results of all the others were written.

    :param failures: job → the exception it raised.
    """

    def __init__(self, failures: dict[Job, BaseException]) -> None:
        self.failures = failures
        lines = [
            f"{job.case}/{job.method}/seed {job.seed}: {type(exc).__name__}: {exc}"
            for job, exc in failures.items()
        ]
        super().__init__(f"{len(failures)} job(s) failed (the others were written):\n" + "\n".join(lines))


def write_npz_atomic(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Write ``arrays`` to ``path`` so that readers see either nothing or the whole file.

    :param path: destination ``.npz``.
    :param arrays: named arrays.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=".tmp.npz")
    try:
        with os.fdopen(fd, "wb") as handle:
            np.savez(handle, **arrays)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def pending_jobs(jobs: Sequence[Job], out: Path) -> list[Job]:
    """The jobs whose result file does not exist yet.

    :param jobs: all jobs.
    :param out: experiment output folder.
    """
    return [job for job in jobs if not job.path(out).exists()]


def _resolve_backend(backend: str, workers: int) -> str:
    if backend not in ("auto", "ray", "process", "serial"):
        raise ValueError(f"backend must be one of auto, ray, process, serial; got {backend!r}")
    if backend == "auto":
        if workers == 1:
            return "serial"
        try:
            import ray  # noqa: F401
        except ImportError:
            return "process"
        return "ray"
    return backend


def run_jobs(
    jobs: Sequence[Job],
    fn: JobFunction,
    out: str | Path,
    workers: int | None = None,
    backend: str = "auto",
    address: str | None = None,
    progress: bool = True,
) -> list[Path]:
    """Run the jobs that have no result yet and write each result atomically as it finishes.

    :param jobs: the jobs.
    :param fn: picklable top-level function ``fn(job, sink) -> arrays``; it calls ``sink.put(1)`` per
        finished episode when ``sink`` is not None.
    :param out: experiment output folder.
    :param workers: parallel workers (default: all cores; on a Ray cluster, the cluster decides).
    :param backend: ``"auto"`` (Ray if installed, else processes; serial for one worker), ``"ray"``,
        ``"process"`` or ``"serial"``.
    :param address: address of an existing Ray cluster (implies the Ray backend).
    :param progress: show progress bars.
    :return: the result paths of all ``jobs``.
    """
    out = Path(out)
    workers = (os.cpu_count() or 1) if workers is None else workers
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    todo = pending_jobs(jobs, out)
    resolved = "ray" if address else _resolve_backend(backend, workers)
    hide = not progress
    seeds_bar = tqdm(total=len(jobs), initial=len(jobs) - len(todo), desc="seeds", disable=hide, position=0)
    episodes_bar = tqdm(total=sum(j.episodes for j in todo), desc="episodes", disable=hide, position=1)

    failures: dict[Job, BaseException] = {}

    def finished(job: Job, result: Callable[[], dict[str, np.ndarray]]) -> None:
        try:
            arrays = result()
        except Exception as exc:  # keep going: the other seeds' results must not be lost
            failures[job] = exc
            return
        write_npz_atomic(job.path(out), arrays)
        seeds_bar.update(1)

    try:
        if resolved == "serial":
            sink = _BarSink(episodes_bar)
            for job in todo:
                finished(job, lambda job=job: fn(job, sink))
        elif resolved == "process":
            _run_process_pool(todo, fn, workers, finished, episodes_bar)
        else:
            _run_ray(todo, fn, workers, address, finished, episodes_bar)
    finally:
        seeds_bar.close()
        episodes_bar.close()
    if failures:
        raise JobsFailed(failures)
    return [job.path(out) for job in jobs]


class _BarSink:
    def __init__(self, bar: tqdm) -> None:
        self.bar = bar

    def put(self, item: Any) -> None:
        self.bar.update(int(item))


def _drain(q: Any, bar: tqdm) -> None:
    while True:
        try:
            bar.update(int(q.get_nowait()))
        except (queue_module.Empty, EOFError):
            return
        except Exception as exc:  # ray.util.queue.Empty is not a queue.Empty subclass
            if type(exc).__name__ == "Empty":
                return
            raise


def _run_process_pool(
    jobs: Sequence[Job], fn: JobFunction, workers: int, finished: Callable, bar: tqdm
) -> None:
    with Manager() as manager, ProcessPoolExecutor(max_workers=workers, initializer=_worker_init) as pool:
        q = manager.Queue()
        futures = {pool.submit(fn, job, q): job for job in jobs}
        while futures:
            done, _ = wait(futures, timeout=0.5, return_when=FIRST_COMPLETED)
            _drain(q, bar)
            for future in done:
                finished(futures.pop(future), future.result)
        _drain(q, bar)


def _worker_init() -> None:
    """One torch and one numba thread per worker process: the parallelism is across seeds."""
    import numba
    import torch

    torch.set_num_threads(1)
    numba.set_num_threads(1)


def _run_ray(
    jobs: Sequence[Job], fn: JobFunction, workers: int, address: str | None, finished: Callable, bar: tqdm
) -> None:
    try:
        import ray
        from ray.util.queue import Queue
    except ImportError as exc:
        raise ImportError("the Ray backend needs the extra: pip install 'sb3-twinning[ray]'") from exc
    started_here = not ray.is_initialized()
    if started_here:
        kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
        if address:
            kwargs["address"] = address
        else:
            kwargs["num_cpus"] = workers
        ray.init(**kwargs)
    try:
        q = Queue()

        @ray.remote(num_cpus=1)
        def remote(job: Job) -> dict[str, np.ndarray]:
            _worker_init()
            return fn(job, q)

        refs = {remote.remote(job): job for job in jobs}
        while refs:
            done, _ = ray.wait(list(refs), num_returns=1, timeout=0.5)
            _drain(q, bar)
            for ref in done:
                finished(refs.pop(ref), lambda ref=ref: ray.get(ref))
            time.sleep(0.01)
        _drain(q, bar)
    finally:
        if started_here:
            ray.shutdown()
