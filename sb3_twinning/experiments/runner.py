"""Run many (case, method, seed) jobs in parallel, resumably: Ray if installed, else a process pool.

Each finished job's arrays are written atomically (:mod:`sb3_twinning.common.atomic`) to
``OUT/<study>/<method>/seed_<seed>_<unit><budget>.npz`` by the driver, so an interrupted run resumes by
skipping the valid files that exist (a different episode budget is a different file), and a worker on a
remote Ray cluster needs no shared file system. A file that cannot be read, or that the caller's ``check``
rejects, is moved aside to ``<name>.invalid`` (said on stderr) and its job runs again; so is anything but a
real folder in place of a study or method folder (a symlink, a file, a FIFO: renamed, never followed or
opened, so what a link points to is never read or written).

A result folder may come from someone else, so a result file is data to check, never to trust
(:func:`read_result`): it is read only if it is a regular file (not a symlink, FIFO or device: checked with
``lstat`` before it is opened) in real folders below ``OUT``; the zip archive may hold at most
:data:`MAX_ARRAYS` arrays, stored or deflated, in a file of at most :data:`MAX_RESULT_BYTES`; and the size
every array declares (its zip entry and its ``.npy`` header: shape × item size) is checked against
:data:`MAX_ARRAY_BYTES` and :data:`MAX_RESULT_BYTES` before anything is decompressed. Results are
written only into real folders (:func:`~sb3_twinning.common.atomic.real_folder`).

A job that fails does not stop the others: a job that raises, returns records that ``check`` rejects, or
whose result cannot be written is a failure; the others' results are still written, and the failures are
raised together at the end (:class:`JobsFailed`, which says how many results exist). In the process
backend a job whose worker process dies (killed, out of memory, a crash in native code) is not a failure:
it is resubmitted to a fresh worker, at most ``retries`` times. Ctrl-C (SIGINT) stops within seconds: the
workers ignore SIGINT, the driver writes the results already finished, terminates the workers, cancels
the rest and re-raises :class:`KeyboardInterrupt`.

Workers run with one torch and one numba thread (the parallelism is across seeds); the serial backend
does the same for the duration of the run and restores the caller's settings afterwards. Worker processes
are started with ``spawn`` (never ``fork``, which is unsafe once OpenMP threads exist in the driver).

A local Ray instance (no ``address``) is started for this machine only: its node is bound to the loopback
interface 127.0.0.1 (Ray would otherwise listen on all interfaces), and Ray's token authentication is
enabled (``RAY_AUTH_MODE=token`` while it starts, unless the user set ``RAY_AUTH_MODE``; Ray then creates
a token in ``~/.ray/auth_token`` if none exists). Workers report finished episodes through a queue; the
driver shows two progress bars (seeds, episodes).
"""

from __future__ import annotations

import math
import multiprocessing
import os
import queue as queue_module
import signal
import stat
import struct
import sys
import threading
import time
import warnings
import zipfile
from collections import Counter, deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from multiprocessing.connection import Connection
from multiprocessing.connection import wait as wait_for
from multiprocessing.context import SpawnContext, SpawnProcess
from pathlib import Path
from typing import IO, Any, Protocol

import numpy as np
from numpy.lib import format as npy_format
from tqdm.auto import tqdm

from sb3_twinning.common.atomic import atomic_write, entry_kind, non_folder_entry, real_folder

#: Largest result file read [bytes], and the most its arrays may declare in all (a paper-scale record is
#: below 1 MB; a forged archive cannot make the reader allocate more than this).
MAX_RESULT_BYTES = 64 * 2**20
#: Largest array of a result file, as its ``.npy`` header declares it, checked before it is read [bytes].
MAX_ARRAY_BYTES = 32 * 2**20
#: Most arrays a result file may hold (a record has 17).
MAX_ARRAYS = 256
#: Flags of the one ``open`` of a result file: never through a symlink, never blocking (a FIFO that slipped
#: past the ``lstat`` check is refused by ``fstat``, not waited on).
_OPEN_FLAGS = (
    os.O_RDONLY
    | getattr(os, "O_NOFOLLOW", 0)
    | getattr(os, "O_NONBLOCK", 0)
    | getattr(os, "O_CLOEXEC", 0)
    | getattr(os, "O_BINARY", 0)
)
#: Room for an ``.npy`` header in a zip entry (numpy reads headers of at most 10 000 bytes).
_HEADER_BYTES = 2**16
#: The end record of a zip archive without a comment, as ``np.savez`` writes it (22 bytes).
_END_RECORD = struct.Struct("<4s4H2LH")


class ProgressSink(Protocol):
    """Where a worker reports finished episodes (anything with ``put``)."""

    def put(self, item: Any) -> None: ...


@dataclass(frozen=True)
class Job:
    """One training run.

    :param study: the study's name, e.g. ``"case2"``.
    :param method: method name within the study, e.g. ``"rt_max_variance"``.
    :param seed: random seed.
    :param budget: what the run trains for, in :attr:`unit`.
    :param unit: ``"ep"`` (real-environment episodes) or ``"steps"`` (env steps); part of the file name.
    """

    study: str
    method: str
    seed: int
    budget: int
    unit: str = "ep"

    def path(self, out: Path) -> Path:
        """Result file of this job below ``out``: ``OUT/<study>/<method>/seed_<seed>_<unit><budget>.npz``.

        :param out: experiment output folder.
        """
        return Path(out) / self.study / self.method / f"seed_{self.seed:03d}_{self.unit}{self.budget}.npz"


JobFunction = Callable[[Job, ProgressSink | None], dict[str, np.ndarray]]
#: ``check(job, arrays)`` raises ``ValueError`` (saying what is wrong) if ``arrays`` are not a valid result
#: of ``job``; it judges both the results read back on resume and those a job returns.
ResultCheck = Callable[[Job, Mapping[str, np.ndarray]], None]


class JobsFailed(RuntimeError):
    """Some jobs failed; the results of all the others were written.

    :param failures: job → the exception it raised (or why its result could not be written).
    :param written: how many of the run's jobs have a result file now.
    :param total: how many jobs the run was given.
    """

    def __init__(self, failures: dict[Job, BaseException], written: int, total: int) -> None:
        self.failures = failures
        self.written = written
        self.total = total
        lines = [
            f"{job.study}/{job.method}/seed {job.seed}: {type(exc).__name__}: {exc}"
            for job, exc in failures.items()
        ]
        super().__init__(
            f"{written} of {total} results written; {len(failures)} failed:\n" + "\n".join(lines)
        )


class WorkerDied(RuntimeError):
    """The worker process running a job died every time it was run (it never raised).

    :param attempts: how many times the job was run.
    :param exitcode: the last worker's exit code (negative: killed by that signal).
    """

    def __init__(self, attempts: int, exitcode: int | None) -> None:
        how = (
            f"killed by signal {-exitcode}"
            if exitcode is not None and exitcode < 0
            else f"exit code {exitcode}"
        )
        super().__init__(f"its worker process died on each of {attempts} attempts (last: {how})")


class InvalidResult(ValueError):
    """A result file cannot be read or does not hold a valid result; the message names the file."""


def write_npz_atomic(path: Path, arrays: dict[str, np.ndarray]) -> Path:
    """Write ``arrays`` to ``path`` so that readers see either nothing or the whole file.

    :param path: destination ``.npz`` (its folder is created).
    :param arrays: named arrays.
    :return: the destination path.
    """
    return atomic_write(path, lambda handle: np.savez(handle, **arrays))


def read_result(path: Path, root: Path | None = None) -> dict[str, np.ndarray]:
    """All arrays of a result file, read only if it is safe to (module docstring).

    :param path: a file written by :func:`write_npz_atomic`.
    :param root: the folder it must be inside, every folder between them a real one (default: its folder).
    :raises InvalidResult: naming ``path``, if it is not a regular file in real folders inside ``root``
        (nothing is opened then), exceeds the size limits (nothing is decompressed then), or is not a
        readable ``.npz`` archive (e.g. truncated).
    """
    path = Path(path)
    try:
        expected = _regular_file(path, path.parent if root is None else Path(root))
        if expected.st_size > MAX_RESULT_BYTES:
            raise InvalidResult(
                f"{path}: {expected.st_size} bytes, more than the {MAX_RESULT_BYTES} a result file may have"
            )
        with _open_regular(path, expected) as handle:
            return _read_archive(path, handle, expected.st_size)
    except InvalidResult:
        raise
    except Exception as exc:  # whatever the bytes make the parser raise, the file holds no result
        raise InvalidResult(f"{path}: cannot be read ({type(exc).__name__}: {exc})") from exc


def _regular_file(path: Path, root: Path) -> os.stat_result:
    """``lstat`` of ``path`` if it is a regular file and every folder from ``root`` to it a real one.

    :raises InvalidResult: naming what is not (nothing is opened).
    """
    parts = path.relative_to(root).parts if path.is_relative_to(root) else ("..",)
    if ".." in parts:
        raise InvalidResult(f"{path}: not inside {root}; results are read only from inside it")
    folder = root
    for part in parts[:-1]:
        folder = folder / part
        mode = os.lstat(folder).st_mode
        if not stat.S_ISDIR(mode):
            raise InvalidResult(
                f"{path}: {folder} is {entry_kind(mode)}; results are read only from real folders inside {root}"
            )
    found = os.lstat(path)
    if not stat.S_ISREG(found.st_mode):
        raise InvalidResult(
            f"{path}: {entry_kind(found.st_mode)}, not a regular file; results are read only from regular files"
        )
    return found


@contextmanager
def _open_regular(path: Path, expected: os.stat_result) -> Iterator[IO[bytes]]:
    """``path`` opened for reading, if it is still the regular file ``expected`` (no symlink followed)."""
    with os.fdopen(os.open(path, _OPEN_FLAGS), "rb") as handle:
        opened = os.fstat(handle.fileno())
        if not stat.S_ISREG(opened.st_mode) or (opened.st_dev, opened.st_ino) != (
            expected.st_dev,
            expected.st_ino,
        ):
            raise InvalidResult(f"{path}: replaced while it was opened; not read")
        yield handle


def _read_archive(path: Path, handle: IO[bytes], size: int) -> dict[str, np.ndarray]:
    """The arrays of the zip archive ``handle``, each checked before it is read (module docstring)."""
    handle.seek(max(size - _END_RECORD.size, 0))
    end = _END_RECORD.unpack(handle.read(_END_RECORD.size).rjust(_END_RECORD.size, b"\0"))
    if end[0] != b"PK\x05\x06":
        raise zipfile.BadZipFile("no zip end record where np.savez writes it (the file's last 22 bytes)")
    if end[4] > MAX_ARRAYS:
        raise InvalidResult(f"{path}: {end[4]} arrays, more than the {MAX_ARRAYS} a result file may hold")
    handle.seek(0)
    with zipfile.ZipFile(handle) as archive:
        members = archive.infolist()
        _check_members(path, members)
        return {
            member.filename.removesuffix(".npy"): _read_member(path, archive, member) for member in members
        }


def _check_members(path: Path, members: list[zipfile.ZipInfo]) -> None:
    """InvalidResult unless every entry is a distinctly named ``.npy`` array, stored or deflated, and their
    declared sizes stay within the limits (checked before anything is decompressed)."""
    names = [m.filename for m in members]
    if len(members) > MAX_ARRAYS or len(set(names)) != len(names):
        raise InvalidResult(f"{path}: {len(members)} entries, some named twice or more than {MAX_ARRAYS}")
    for member in members:
        if member.file_size > MAX_ARRAY_BYTES + _HEADER_BYTES:
            raise InvalidResult(
                f"{path}: entry {member.filename!r} declares {member.file_size} bytes, more than a result "
                f"array may have ({MAX_ARRAY_BYTES} and its header)"
            )
        if not member.filename.endswith(".npy"):
            raise InvalidResult(f"{path}: entry {member.filename!r} is not an .npy array")
        if member.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
            raise InvalidResult(
                f"{path}: entry {member.filename!r} uses zip compression {member.compress_type}; "
                "results are stored or deflated"
            )
    declared = sum(m.file_size for m in members)
    if declared > MAX_RESULT_BYTES:
        raise InvalidResult(
            f"{path}: its arrays declare {declared} bytes, more than the {MAX_RESULT_BYTES} a result may hold"
        )


def _read_member(path: Path, archive: zipfile.ZipFile, member: zipfile.ZipInfo) -> np.ndarray:
    """One array, read as ``np.load`` reads it once its ``.npy`` header (shape, dtype) agrees with the entry's
    declared size and stays within :data:`MAX_ARRAY_BYTES`."""
    name = member.filename.removesuffix(".npy")
    with archive.open(member) as stream:
        version = npy_format.read_magic(stream)
        if version not in ((1, 0), (2, 0)):
            raise InvalidResult(
                f"{path}: array {name!r} has .npy format version {version}; 1.0 or 2.0 expected"
            )
        read_header = (
            npy_format.read_array_header_1_0 if version == (1, 0) else npy_format.read_array_header_2_0
        )
        shape, _, dtype = read_header(stream)
        header = stream.tell()
    if dtype.hasobject or dtype.kind == "V" or any(n < 0 for n in shape):
        raise InvalidResult(
            f"{path}: array {name!r} has dtype {dtype} and shape {shape}; plain arrays expected"
        )
    nbytes = math.prod(shape) * dtype.itemsize
    if nbytes > MAX_ARRAY_BYTES:
        raise InvalidResult(
            f"{path}: array {name!r} declares {nbytes} bytes (shape {shape}, dtype {dtype}), more than the "
            f"{MAX_ARRAY_BYTES} a result array may have"
        )
    if header + nbytes != member.file_size:
        raise InvalidResult(
            f"{path}: array {name!r} declares {nbytes} bytes of data, its entry holds {member.file_size - header}"
        )
    with archive.open(member) as stream:
        return npy_format.read_array(stream, allow_pickle=False)


def _why_invalid(job: Job, out: Path, check: ResultCheck | None) -> str | None:
    """What is wrong with ``job``'s existing result file (naming it), or None if it is valid."""
    path = job.path(out)
    try:
        arrays = read_result(path, out)
        if check is not None:
            check(job, arrays)
    except InvalidResult as exc:
        return str(exc)
    except ValueError as exc:
        return f"{path}: {exc}"
    return None


def _has_entry(job: Job, out: Path) -> bool:
    """Whether something is at ``job``'s result path or in place of one of its folders (links not followed)."""
    path = job.path(out)
    return os.path.lexists(path) or non_folder_entry(out, path) is not None


def pending_jobs(jobs: Sequence[Job], out: Path, check: ResultCheck | None = None) -> list[Job]:
    """The jobs without a valid result file: none yet, an unreadable or unsafe one (:func:`read_result`), or
    one ``check`` rejects.

    :param jobs: all jobs.
    :param out: experiment output folder.
    :param check: validates a readable result (default: any readable ``.npz`` is valid).
    """
    out = Path(out)
    return [job for job in jobs if not _has_entry(job, out) or _why_invalid(job, out, check) is not None]


def resume_jobs(jobs: Sequence[Job], out: Path, check: ResultCheck | None = None) -> list[Job]:
    """The jobs to (re)run, as :func:`pending_jobs`; what holds an invalid result is moved aside to
    ``<name>.invalid`` (replacing an older one) and reported on stderr: the file, or what is in place of its
    study or method folder if that is not a real folder (:func:`~sb3_twinning.common.atomic.non_folder_entry`:
    renamed; what a symlink points to is left untouched).

    :param jobs: all jobs.
    :param out: experiment output folder.
    :param check: validates a readable result.
    """
    out = Path(out)
    todo = []
    for job in jobs:
        path = job.path(out)
        problem = _why_invalid(job, out, check) if _has_entry(job, out) else None
        if problem is not None:
            entry = non_folder_entry(out, path) or path
            aside = entry.with_name(entry.name + ".invalid")
            try:
                os.replace(entry, aside)
                done = f"moved it to {aside.name}" if entry == path else f"moved {entry} to {aside.name}"
            except OSError as exc:  # then writing the new result fails too: that job's failure
                done = f"cannot move it aside ({exc.strerror})"
            print(f"sb3-twinning: invalid result {problem}; {done}; rerunning", file=sys.stderr)
        if problem is not None or not os.path.lexists(path):
            todo.append(job)
    return todo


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
    check: ResultCheck | None = None,
    retries: int = 2,
) -> list[Path]:
    """Run the jobs that have no valid result yet and write each result atomically as it finishes.

    :param jobs: the jobs.
    :param fn: picklable function ``fn(job, sink) -> arrays``; it calls ``sink.put(n)`` for every ``n``
        units of the job's budget done (episodes or steps) when ``sink`` is not None.
    :param out: experiment output folder.
    :param workers: parallel workers (default: all cores; on a Ray cluster, the cluster decides).
    :param backend: ``"auto"`` (Ray if installed, else processes; serial for one worker), ``"ray"``,
        ``"process"`` or ``"serial"``.
    :param address: address of an existing Ray cluster (implies the Ray backend).
    :param progress: show progress bars.
    :param check: validates results, those found on resume and those the jobs return (default: any
        readable ``.npz`` is valid).
    :param retries: how many times a job whose worker process died is run again (process and Ray
        backends); a job that raises is never retried.
    :return: the result paths of all ``jobs``.
    :raises JobsFailed: after all the other jobs' results were written, if some jobs failed.
    :raises KeyboardInterrupt: on Ctrl-C, after writing the results that had finished.
    """
    out = Path(out)
    workers = (os.cpu_count() or 1) if workers is None else workers
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    if retries < 0:
        raise ValueError(f"retries must be >= 0, got {retries}")
    resolved = "ray" if address else _resolve_backend(backend, workers)
    todo = resume_jobs(jobs, out, check)
    hide = not progress
    seeds_bar = tqdm(total=len(jobs), initial=len(jobs) - len(todo), desc="seeds", disable=hide, position=0)
    units = {j.unit for j in todo}
    what = (
        {"ep": "episodes", "steps": "steps"}.get(units.pop(), "progress") if len(units) == 1 else "progress"
    )
    episodes_bar = tqdm(total=sum(j.budget for j in todo), desc=what, disable=hide, position=1)

    failures: dict[Job, BaseException] = {}

    def finished(job: Job, result: Callable[[], dict[str, np.ndarray]]) -> None:
        try:
            arrays = result()
            if check is not None:
                check(job, arrays)
            real_folder(out, job.study, job.method)  # no result is written through a symlink
            write_npz_atomic(job.path(out), arrays)
        except Exception as exc:  # keep going: the other seeds' results must not be lost
            failures[job] = exc
            return
        seeds_bar.update(1)

    try:
        if resolved == "serial":
            sink = _BarSink(episodes_bar)
            with _single_threaded():
                for job in todo:
                    finished(job, lambda job=job: fn(job, sink))
        elif resolved == "process":
            _run_process_pool(todo, fn, workers, retries, finished, episodes_bar)
        else:
            _run_ray(todo, fn, workers, address, retries, finished, episodes_bar)
    finally:
        seeds_bar.close()
        episodes_bar.close()
    if failures:
        raise JobsFailed(failures, sum(job.path(out).exists() for job in jobs), len(jobs))
    return [job.path(out) for job in jobs]


class _BarSink:
    def __init__(self, bar: tqdm) -> None:
        self.bar = bar

    def put(self, item: Any) -> None:
        self.bar.update(int(item))


def _set_threads(numba_threads: int, torch_threads: int) -> None:
    """Numba first: with a shared OpenMP runtime, setting numba's threads can reset torch's."""
    import numba
    import torch

    numba.set_num_threads(numba_threads)
    torch.set_num_threads(torch_threads)


@contextmanager
def _single_threaded() -> Iterator[None]:
    """One torch and one numba thread inside, the caller's thread settings restored afterwards."""
    import numba
    import torch

    before = numba.get_num_threads(), torch.get_num_threads()
    _set_threads(1, 1)
    try:
        yield
    finally:
        _set_threads(*before)


def _worker_init() -> None:
    """One torch and one numba thread per worker process: the parallelism is across seeds."""
    _set_threads(1, 1)


# --- process backend: one spawned process per worker, each with its own pipe -------------------------
# A private pipe per worker (no shared queue or manager) means a worker that dies loses only its own job,
# never a lock or a message of another worker, and the driver knows exactly which job it was running.


class _PipeSink:
    """The worker's progress sink: episodes go to the driver through the worker's pipe."""

    def __init__(self, conn: Connection) -> None:
        self.conn = conn

    def put(self, item: Any) -> None:
        self.conn.send(("progress", int(item)))


def _worker_main(conn: Connection, fn: JobFunction) -> None:
    """Worker process: run the jobs the driver sends until it sends None."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the whole process group: the driver decides
    _worker_init()
    conn.send(("ready", None))
    sink = _PipeSink(conn)
    while (job := conn.recv()) is not None:
        try:
            reply: tuple[str, Any] = ("done", fn(job, sink))
        except Exception as exc:  # the job failed on its own: report it, stay available
            reply = ("raised", exc)
        try:
            conn.send(reply)
        except Exception as exc:  # e.g. an exception or result that cannot be pickled
            conn.send(("raised", RuntimeError(f"cannot send the job's outcome to the driver: {exc!r}")))


@dataclass
class _Worker:
    process: SpawnProcess
    conn: Connection
    job: Job | None = None
    ready: bool = False  # it started up (unpickled the job function, set its threads)


def _start_worker(ctx: SpawnContext, fn: JobFunction) -> _Worker:
    driver_end, worker_end = ctx.Pipe()
    process = ctx.Process(target=_worker_main, args=(worker_end, fn), name="sb3-twinning-worker")
    # An ignored SIGINT is inherited, so the worker ignores Ctrl-C from its start (while it imports);
    # off the main thread (or under a handler set outside Python) it does so from _worker_main on.
    previous = signal.getsignal(signal.SIGINT)
    swap = previous is not None and threading.current_thread() is threading.main_thread()
    if swap:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        process.start()
    finally:
        if swap:
            signal.signal(signal.SIGINT, previous)
    worker_end.close()
    return _Worker(process, driver_end)


def _stop_workers(pool: list[_Worker]) -> None:
    """Ask idle workers to exit, terminate busy ones, and reap all of them."""
    for worker in pool:
        try:
            if worker.job is None and worker.process.is_alive():
                worker.conn.send(None)
            else:
                worker.process.terminate()
        except OSError:  # its pipe is already closed
            worker.process.terminate()
    for worker in pool:
        worker.process.join(timeout=5)
        if worker.process.is_alive():
            worker.process.kill()
            worker.process.join()
        worker.conn.close()


def _run_process_pool(
    jobs: Sequence[Job], fn: JobFunction, workers: int, retries: int, finished: Callable, bar: tqdm
) -> None:
    ctx = multiprocessing.get_context("spawn")
    todo = deque(jobs)
    attempts: Counter[Job] = Counter()
    failed_starts = 0
    pool: list[_Worker] = []

    def handle(worker: _Worker, message: tuple[str, Any]) -> None:
        kind, payload = message
        if kind == "ready":
            worker.ready = True
            return
        if kind == "progress":
            bar.update(payload)
            return
        job, worker.job = worker.job, None
        if kind == "done":
            finished(job, lambda: payload)
        else:
            finished(job, lambda: _raise(payload))

    def receive(worker: _Worker, block: bool) -> bool:
        """Handle the worker's messages; False if its pipe is closed (the worker died)."""
        try:
            while worker.conn.poll(0.05 if block else 0):
                handle(worker, worker.conn.recv())
                block = False
        except (EOFError, OSError):
            return False
        return True

    try:
        while todo or any(w.job is not None for w in pool):
            while todo and len(pool) < workers:
                pool.append(_start_worker(ctx, fn))
            for worker in pool:
                if worker.job is None and todo:
                    worker.job = todo.popleft()
                    attempts[worker.job] += 1
                    try:
                        worker.conn.send(worker.job)
                    except OSError:  # died before it got the job: noticed below
                        pass
            wait_for([w.conn for w in pool] + [w.process.sentinel for w in pool], timeout=0.5)
            for worker in list(pool):
                alive = receive(worker, block=False) and worker.process.is_alive()
                if alive:
                    continue
                receive(worker, block=True)  # what it sent before it died
                worker.process.join()
                worker.conn.close()
                pool.remove(worker)
                job = worker.job
                if not worker.ready:  # died starting up: no job's fault
                    failed_starts += 1
                    if failed_starts > retries:
                        raise RuntimeError(
                            f"worker processes exit while starting (exit code {worker.process.exitcode}; "
                            "their error is on stderr): can a new Python process import the job function, "
                            "and does the main script guard its code with if __name__ == '__main__'?"
                        )
                    if job is not None:
                        attempts[job] -= 1
                        todo.appendleft(job)
                    continue
                if job is None:
                    continue
                if attempts[job] > retries:
                    code = worker.process.exitcode
                    finished(job, lambda n=attempts[job], code=code: _raise(WorkerDied(n, code)))
                else:
                    todo.appendleft(job)  # lost, not failed: run it again on a fresh worker
    except KeyboardInterrupt:
        for worker in pool:  # keep the results that had already arrived
            receive(worker, block=False)
        raise
    finally:
        _stop_workers(pool)


def _raise(exc: BaseException) -> dict[str, np.ndarray]:
    raise exc


# --- Ray backend --------------------------------------------------------------------------------------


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


@contextmanager
def _local_ray_settings() -> Iterator[None]:
    """While a local Ray instance starts: its node on 127.0.0.1 and token authentication.

    Ray replaces a loopback ``_node_ip_address`` by the machine's routable address unless Ray clusters
    are disabled (``ray_constants.ENABLE_RAY_CLUSTER``, read from ``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER``
    when ray is imported); a local instance is a single-node cluster, so it is disabled while it starts.
    """
    try:
        from ray._private import ray_constants
    except ImportError:  # another Ray layout: _node_ip_address alone, checked after ray.init
        ray_constants = None
    set_auth = "RAY_AUTH_MODE" not in os.environ
    if set_auth:
        os.environ["RAY_AUTH_MODE"] = "token"
    clusters = getattr(ray_constants, "ENABLE_RAY_CLUSTER", None)
    if clusters is not None:
        ray_constants.ENABLE_RAY_CLUSTER = False
    try:
        yield
    finally:
        if clusters is not None:
            ray_constants.ENABLE_RAY_CLUSTER = clusters
        if set_auth:
            os.environ.pop("RAY_AUTH_MODE", None)


def _run_ray(
    jobs: Sequence[Job],
    fn: JobFunction,
    workers: int,
    address: str | None,
    retries: int,
    finished: Callable,
    bar: tqdm,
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
            ray.init(address=address, **kwargs)
        else:
            with _local_ray_settings():
                ray.init(num_cpus=workers, _node_ip_address="127.0.0.1", **kwargs)
            node_ip = ray.util.get_node_ip_address()
            if node_ip != "127.0.0.1":
                warnings.warn(
                    f"the local Ray instance could not be bound to 127.0.0.1; it uses {node_ip}", stacklevel=3
                )
    refs: dict[Any, Job] = {}
    try:
        q = Queue()

        @ray.remote(num_cpus=1, max_retries=retries)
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
    except KeyboardInterrupt:
        done, _ = ray.wait(list(refs), num_returns=len(refs), timeout=0) if refs else ([], [])
        for ref in done:  # keep the results that had already finished
            finished(refs.pop(ref), lambda ref=ref: ray.get(ref))
        for ref in refs:
            ray.cancel(ref, force=True)
        raise
    finally:
        if started_here:
            ray.shutdown()
