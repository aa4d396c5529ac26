"""The runner under injected faults: Ctrl-C, a killed worker, an unwritable result folder, corrupt or
short result files on resume, and the thread settings of the workers and of the caller."""

from __future__ import annotations

import functools
import os
import signal
import subprocess
import sys
import time
import types
from pathlib import Path

import numpy as np
import pytest
import runner_jobs
import torch

from sb3_twinning.experiments.runner import (
    Job,
    JobsFailed,
    WorkerDied,
    pending_jobs,
    read_result,
    run_jobs,
    write_npz_atomic,
)

TESTS = Path(__file__).resolve().parent


def check_episodes(job: Job, arrays) -> None:
    """A ResultCheck: the reward has one value per episode."""
    if np.shape(arrays["reward"]) != (job.budget,):
        raise ValueError(f"reward has shape {np.shape(arrays['reward'])}, expected ({job.budget},)")


def temporary_files(folder: Path) -> list[Path]:
    return [p for p in folder.rglob("*") if p.name.endswith(".tmp")]


def spawned_workers(pid: int) -> set[int]:
    """Pids of the live multiprocessing workers (``spawn_main``) whose parent is ``pid``."""
    found = set()
    for proc in Path("/proc").glob("[0-9]*"):
        try:
            fields = (proc / "stat").read_text().rsplit(")", 1)[1].split()
            cmdline = (proc / "cmdline").read_bytes()
        except OSError:
            continue
        if int(fields[1]) == pid and fields[0] != "Z" and b"spawn_main" in cmdline:
            found.add(int(proc.name))
    return found


def wait_for(path: Path, proc: subprocess.Popen, timeout: float = 60) -> None:
    deadline = time.monotonic() + timeout
    while not path.exists():
        assert proc.poll() is None, proc.communicate()[1]
        assert time.monotonic() < deadline, f"{path} not written within {timeout} s"
        time.sleep(0.05)


def interrupt_after_first_result(script: str, out: Path, first: Path) -> tuple[int, str, float, set[int]]:
    """Run ``script`` in a new process group, SIGINT the group (a terminal's Ctrl-C) once ``first`` exists.

    :return: exit status, stderr, seconds from SIGINT to exit, and the pids of its workers at SIGINT.
    """
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.Popen(
        [sys.executable, "-c", script, str(out)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        wait_for(first, proc)
        workers = spawned_workers(proc.pid)
        os.killpg(proc.pid, signal.SIGINT)
        sent = time.monotonic()
        _, err = proc.communicate(timeout=20)
        return proc.returncode, err, time.monotonic() - sent, workers
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


RUN_SLEEPY_JOBS = """
import sys
from runner_jobs import only_seed_zero_is_fast
from sb3_twinning.experiments.runner import Job, run_jobs
jobs = [Job("c", "m", seed, 3) for seed in range(4)]
run_jobs(jobs, only_seed_zero_is_fast, sys.argv[1], workers=2, backend="process", progress=False)
"""


def test_ctrl_c_stops_within_seconds_and_keeps_the_finished_seed(tmp_path):
    first = Job("c", "m", 0, 3).path(tmp_path)
    code, err, seconds, workers = interrupt_after_first_result(RUN_SLEEPY_JOBS, tmp_path, first)
    assert seconds < 5, f"took {seconds:.1f} s to stop"
    assert code in (-signal.SIGINT, 1, 130) and "KeyboardInterrupt" in err
    assert sorted(p.name for p in tmp_path.rglob("*.npz")) == [first.name]
    assert read_result(first)["reward"].shape == (3,) and temporary_files(tmp_path) == []
    assert workers and not any(Path(f"/proc/{pid}").exists() for pid in workers), "workers left running"


def test_a_killed_worker_loses_no_job(tmp_path):
    jobs = [Job("c", "m", seed, 3) for seed in range(5)]
    fn = functools.partial(runner_jobs.dies_or_raises, marker_dir=str(tmp_path), kill_once=1)
    paths = run_jobs(jobs, fn, tmp_path, workers=2, backend="process", progress=False)
    assert (tmp_path / "killed_seed_1").exists()  # the fault really happened
    assert all(read_result(p)["reward"].shape == (3,) for p in paths)


def test_only_a_job_that_raises_fails_and_the_message_counts_the_results(tmp_path):
    jobs = [Job("c", "m", seed, 3) for seed in range(5)]
    fn = functools.partial(runner_jobs.dies_or_raises, marker_dir=str(tmp_path), kill_once=1, raise_for=3)
    with pytest.raises(JobsFailed) as caught:
        run_jobs(jobs, fn, tmp_path, workers=2, backend="process", progress=False)
    assert list(caught.value.failures) == [jobs[3]]
    message = str(caught.value)
    assert message.startswith("4 of 5 results written; 1 failed:")
    assert "c/m/seed 3: RuntimeError: seed 3 fails on its own" in message
    assert pending_jobs(jobs, tmp_path) == [jobs[3]]


def test_a_job_that_always_kills_its_worker_fails_after_the_retries(tmp_path):
    jobs = [Job("c", "m", seed, 3) for seed in range(3)]
    fn = functools.partial(runner_jobs.dies_or_raises, marker_dir=str(tmp_path), kill_always=0)
    with pytest.raises(JobsFailed, match="2 of 3 results written") as caught:
        run_jobs(jobs, fn, tmp_path, workers=2, backend="process", progress=False, retries=1)
    (failure,) = caught.value.failures.values()
    assert isinstance(failure, WorkerDied)
    assert "died on each of 2 attempts (last: killed by signal 9)" in str(failure)
    assert pending_jobs(jobs, tmp_path) == [jobs[0]]


@pytest.mark.parametrize("backend", ["serial", "process"])
def test_an_unwritable_result_folder_fails_only_its_job(tmp_path, backend):
    jobs = [Job("c", method, 0, 3) for method in ("a", "blocked", "z")]
    (tmp_path / "c" / "blocked.invalid").mkdir(parents=True)
    (tmp_path / "c" / "blocked.invalid" / "kept").write_text("an earlier one, not empty")
    # a file where the method's folder should be, which cannot be moved aside (works as root too)
    (tmp_path / "c" / "blocked").write_text("a file where the method's folder should be")
    with pytest.raises(JobsFailed) as caught:
        run_jobs(jobs, runner_jobs.records, tmp_path, workers=2, backend=backend, progress=False)
    assert list(caught.value.failures) == [jobs[1]]
    assert str(caught.value).startswith("2 of 3 results written; 1 failed:\nc/blocked/seed 0:")
    assert isinstance(caught.value.failures[jobs[1]], OSError)
    assert pending_jobs(jobs, tmp_path) == [jobs[1]] and temporary_files(tmp_path) == []


def test_invalid_results_are_moved_aside_and_rerun(tmp_path, capsys):
    jobs = [Job("c", "m", seed, 4) for seed in range(4)]
    run_jobs(jobs, runner_jobs.records, tmp_path, workers=1, backend="serial", progress=False)
    truncated, garbage, short, good = (job.path(tmp_path) for job in jobs)
    truncated.write_bytes(truncated.read_bytes()[:200])
    garbage.write_text("not an archive")
    write_npz_atomic(short, runner_jobs.records(Job("c", "m", 2, 3)))
    kept = good.stat().st_mtime_ns
    assert pending_jobs(jobs, tmp_path, check_episodes) == jobs[:3]
    capsys.readouterr()
    run_jobs(jobs, runner_jobs.records, tmp_path, workers=1, progress=False, check=check_episodes)
    err = capsys.readouterr().err
    for path in (truncated, garbage, short):
        assert f"invalid result {path}:" in err and f"moved it to {path.name}.invalid" in err
        assert path.with_name(path.name + ".invalid").exists()
        assert read_result(path)["reward"].shape == (4,)
    assert "expected (4,)" in err and good.stat().st_mtime_ns == kept
    assert pending_jobs(jobs, tmp_path, check_episodes) == []


def test_a_result_the_check_rejects_is_a_failure_and_not_written(tmp_path):
    jobs = [Job("c", "m", seed, 4) for seed in range(3)]
    with pytest.raises(JobsFailed, match="2 of 3 results written") as caught:
        run_jobs(jobs, runner_jobs.wrong_length, tmp_path, workers=1, progress=False, check=check_episodes)
    assert "c/m/seed 1: ValueError: reward has shape (3,), expected (4,)" in str(caught.value)
    assert not jobs[1].path(tmp_path).exists()


def test_serial_jobs_run_single_threaded_and_the_callers_threads_survive(tmp_path):
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        (path,) = run_jobs(
            [Job("c", "m", 0, 2)], runner_jobs.thread_counts, tmp_path, backend="serial", progress=False
        )
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(before)
    seen = read_result(path)
    assert int(seen["torch_threads"]) == 1 and int(seen["numba_threads"]) == 1


def test_process_workers_are_spawned_single_threaded(tmp_path, monkeypatch):
    monkeypatch.setattr(runner_jobs, "DRIVER_STATE", "changed in the driver")  # a forked worker would see it
    jobs = [Job("c", "m", seed, 2) for seed in range(2)]
    for path in run_jobs(
        jobs, runner_jobs.thread_counts, tmp_path, workers=2, backend="process", progress=False
    ):
        seen = read_result(path)
        assert int(seen["torch_threads"]) == 1 and int(seen["numba_threads"]) == 1
        assert str(seen["driver_state"]) == "imported"


def test_workers_that_cannot_start_stop_the_run(tmp_path, monkeypatch):
    ghost = types.ModuleType("ghost_jobs")  # importable here, not by a new (spawned) Python process
    exec("def job(job, sink):\n    return {}", ghost.__dict__)
    monkeypatch.setitem(sys.modules, "ghost_jobs", ghost)
    jobs = [Job("c", "m", seed, 3) for seed in range(3)]
    with pytest.raises(RuntimeError, match="exit while starting .* import the job function"):
        run_jobs(jobs, ghost.job, tmp_path, workers=2, backend="process", progress=False, retries=0)
    assert pending_jobs(jobs, tmp_path) == jobs
