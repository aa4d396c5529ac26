"""``sb3-twinning reproduce`` resumes safely: invalid per-seed files are redone, never trusted or truncated;
a stopped rerun leaves no report that looks current; the report counts the training of resumed results;
Ctrl-C keeps the finished seeds and exits with status 130."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import runner_jobs

from sb3_twinning.experiments import cli, figures
from sb3_twinning.experiments.cli import copy_shared, main
from sb3_twinning.experiments.paper import CASES, PAPER_JOBS
from sb3_twinning.experiments.records import check_record, load_method
from sb3_twinning.experiments.runner import InvalidResult, Job, read_result, write_npz_atomic

TESTS = Path(__file__).resolve().parent
EPISODES = 6


def write_seeds(out: Path, episodes: int = 10, seeds: int = 3) -> list[Path]:
    jobs = [Job("c", "m", seed, episodes) for seed in range(seeds)]
    return [write_npz_atomic(job.path(out), runner_jobs.records(job)) for job in jobs]


def test_a_short_seed_file_raises_naming_it_instead_of_truncating_all_seeds(tmp_path):
    paths = write_seeds(tmp_path)
    write_npz_atomic(paths[1], runner_jobs.records(Job("c", "m", 1, 4)))  # 4 episodes under the ep10 name
    with pytest.raises(
        InvalidResult, match=re.escape(f"{paths[1]}: 'reward' has shape (4,), expected (10,)")
    ):
        load_method(tmp_path / "c" / "m", 10)


def test_a_corrupt_seed_file_raises_naming_it(tmp_path):
    paths = write_seeds(tmp_path)
    paths[2].write_bytes(paths[2].read_bytes()[:300])
    with pytest.raises(InvalidResult, match=re.escape(f"{paths[2]}: cannot be read (BadZipFile")):
        load_method(tmp_path / "c" / "m", 10)


def test_mixed_budgets_are_not_stacked(tmp_path):
    write_seeds(tmp_path, episodes=10, seeds=2)
    write_seeds(tmp_path, episodes=12, seeds=1)
    with pytest.raises(InvalidResult, match=r"different episode budgets \[10, 12\]"):
        load_method(tmp_path / "c" / "m")
    assert load_method(tmp_path / "c" / "m", 12)["reward"].shape == (1, 12)


def test_which_fields_must_be_finite():
    arrays = runner_jobs.records(Job("c", "m", 0, 5))
    arrays["j_live"][:] = np.nan  # NaN by design: e.g. plain DDPG has no twin
    arrays["mean_q"][:2] = np.nan  # NaN by design: the baseline's bootstrap episodes
    check_record(arrays, 5)
    arrays["reward"][2] = np.nan
    with pytest.raises(ValueError, match=re.escape("'reward' is not finite in episodes [3]")):
        check_record(arrays, 5)
    del arrays["clone"]
    with pytest.raises(ValueError, match="missing fields \\['clone'\\]"):
        check_record(arrays, 5)


def test_the_final_fields_depend_on_the_method():
    arrays = runner_jobs.records(Job("case2", "model_free", 0, EPISODES))
    del arrays["buffer_real"], arrays["buffer_virtual"]
    PAPER_JOBS.check(Job("case2", "model_free", 0, EPISODES), arrays)  # plain DDPG has no buffer
    with pytest.raises(ValueError, match="buffer_real"):
        PAPER_JOBS.check(Job("case2", "rt_min_error", 0, EPISODES), arrays)
    with pytest.raises(ValueError, match="expected \\(7,\\)"):
        PAPER_JOBS.check(Job("case2", "model_free", 0, 7), arrays)


@pytest.fixture()
def fake_training(monkeypatch):
    """``reproduce`` with :func:`runner_jobs.records` instead of RT training."""
    monkeypatch.setattr(cli, "JOB_FUNCTION", runner_jobs.records)


def reproduce_case2(out: Path) -> list[str]:
    return f"reproduce case2 --seeds 1 --episodes {EPISODES} --out {out} --workers 1".split()


def test_resume_redoes_invalid_files_and_reports_the_training_time(tmp_path, fake_training, capsys):
    argv = reproduce_case2(tmp_path)
    main(argv)
    minutes = len(CASES["case2"].methods) * EPISODES * runner_jobs.EPISODE_SECONDS / 60  # 1.2 min
    assert f"Training time of these results: {minutes:.1f} min" in (tmp_path / "report.md").read_text()
    corrupt = Job("case2", "model_free", 0, EPISODES).path(tmp_path)
    short = Job("case2", "rt_min_error", 0, EPISODES).path(tmp_path)
    kept = Job("case2", "model_based", 0, EPISODES).path(tmp_path)
    corrupt.write_bytes(corrupt.read_bytes()[:100])
    write_npz_atomic(short, runner_jobs.records(Job("case2", "rt_min_error", 0, EPISODES - 1)))
    mtime = kept.stat().st_mtime_ns
    capsys.readouterr()
    main(argv)  # resumes: only the two invalid files are redone
    err = capsys.readouterr().err
    for path in (corrupt, short):
        assert f"invalid result {path}:" in err and path.with_name(path.name + ".invalid").exists()
        assert read_result(path)["reward"].shape == (EPISODES,)
    assert kept.stat().st_mtime_ns == mtime
    text = (tmp_path / "report.md").read_text()
    assert f"Training time of these results: {minutes:.1f} min" in text  # not the resumed run's 0.0 min
    assert "| model_free | 1 | 6 |" in text


def test_a_rerun_that_stops_early_leaves_no_current_looking_report(tmp_path, fake_training, monkeypatch):
    main(reproduce_case2(tmp_path))
    before = (tmp_path / "report.md").read_text()

    def broken_figures(case, results, folder):
        raise RuntimeError("the figures crashed")

    monkeypatch.setattr(figures, "case_figures", broken_figures)
    with pytest.raises(RuntimeError, match="the figures crashed"):
        main(reproduce_case2(tmp_path))
    assert not (tmp_path / "report.md").exists()
    assert (tmp_path / "report.previous.md").read_text() == before
    assert [p.name for p in tmp_path.glob(".*")] == []  # no temporary file left


def test_a_failed_seed_exits_1_saying_what_was_written(tmp_path, fake_training, monkeypatch, capsys):
    def fail_model_based(job, sink):
        if job.method == "model_based":
            raise RuntimeError("diverged")
        return runner_jobs.records(job, sink)

    monkeypatch.setattr(cli, "JOB_FUNCTION", fail_model_based)
    with pytest.raises(SystemExit) as caught:
        main(reproduce_case2(tmp_path))
    err = capsys.readouterr().err
    assert caught.value.code == 1
    n = len(CASES["case2"].run_methods(side_studies=True))  # reproduce runs the side studies by default
    assert (
        f"{n - 1} of {n} results written; 1 failed:\ncase2/model_based/seed 0: RuntimeError: diverged" in err
    )
    assert not (tmp_path / "report.md").exists()


REPRODUCE_SLEEPY = """
import sys
from pathlib import Path
import runner_jobs
from sb3_twinning.experiments import cli
cli.JOB_FUNCTION = runner_jobs.only_seed_zero_is_fast
cli.main(f"reproduce case1 --seeds 2 --episodes 6 --out {sys.argv[1]} --workers 1".split())
"""


def test_ctrl_c_in_reproduce_exits_130_with_one_line(tmp_path):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.Popen(
        [sys.executable, "-c", REPRODUCE_SLEEPY, str(tmp_path)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    first = Job("case1", "rt", 0, 6).path(tmp_path)
    try:
        deadline = time.monotonic() + 60
        while not first.exists():
            assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGINT)
        sent = time.monotonic()
        _, err = proc.communicate(timeout=20)
        seconds = time.monotonic() - sent
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130 and seconds < 5, err
    message = [line for line in err.splitlines() if "interrupted" in line or "Traceback" in line]
    n = 2 * len(CASES["case1"].run_methods(side_studies=True))  # two seeds, the side studies on
    assert message == [f"interrupted: 1 of {n} seeds written; rerun the same command to resume"], err
    assert [p.name for p in tmp_path.rglob("*.npz")] == [first.name]


def test_a_shared_result_is_copied_and_an_invalid_copy_replaced(tmp_path):
    source, copy = Job("case1", "ddpg", 0, EPISODES), Job("case2", "model_free", 0, EPISODES)
    orphan = Job("case2", "model_free", 1, EPISODES)  # its source was not trained (yet)
    write_npz_atomic(source.path(tmp_path), runner_jobs.records(source))
    write_npz_atomic(copy.path(tmp_path), runner_jobs.records(Job("case2", "model_free", 0, 2)))  # too short
    copy_shared({copy: source, orphan: Job("case1", "ddpg", 1, EPISODES)}, tmp_path, PAPER_JOBS)
    assert copy.path(tmp_path).read_bytes() == source.path(tmp_path).read_bytes()
    assert copy.path(tmp_path).with_name(copy.path(tmp_path).name + ".invalid").exists()
    assert not orphan.path(tmp_path).exists()


def test_a_rerun_says_what_it_reused_and_fresh_trains_every_run_again(tmp_path, fake_training, capsys):
    from sb3_twinning.experiments.study import canonical_jobs

    argv = reproduce_case2(tmp_path)
    case = CASES["case2"]
    n = len(canonical_jobs(case.study.jobs(1, EPISODES, case.run_methods(True)), {"case2": case.study})[0])
    main(argv)
    assert f"ran all {n} runs now (none reused from {tmp_path})" in capsys.readouterr().out
    dropped = Job("case2", "model_based", 0, EPISODES).path(tmp_path)
    dropped.unlink()
    main(argv)
    said = f"reused {n - 1} of {n} runs from {tmp_path} (from an earlier invocation); ran 1"
    out = capsys.readouterr().out
    assert f"reusing {n - 1} of {n} runs from {tmp_path}" in out and said in out
    assert f"Runs: {said}." in (tmp_path / "report.md").read_text()
    kept = Job("case2", "model_free", 0, EPISODES).path(tmp_path)
    before = kept.read_bytes()
    main([*argv, "--fresh"])
    out = capsys.readouterr().out
    (aside,) = tmp_path.glob("earlier-*")
    assert f"--fresh: moved {n} earlier results to {aside}" in out  # moved, never deleted
    assert (aside / kept.relative_to(tmp_path)).read_bytes() == before
    assert (
        f"ran all {n} runs now" in out
        and f"Runs: ran all {n} runs now" in (tmp_path / "report.md").read_text()
    )
    assert kept.exists() and load_method(tmp_path / "case2" / "model_free", EPISODES)["reward"].shape == (
        1,
        EPISODES,
    )
