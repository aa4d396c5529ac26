"""A results folder someone sent (``reproduce --out DIR``) is data to check, never to trust: forged, unsafe or
stray files are refused, named, moved aside and redone; nothing is read or written through a symlink; one
bad file never blocks a rerun (issue 19, items 3 and 4)."""

from __future__ import annotations

import os
import re
import shutil
import signal
import zipfile
from pathlib import Path

import numpy as np
import pytest
import runner_jobs

from sb3_twinning.common.atomic import real_folder
from sb3_twinning.experiments import cli, figures
from sb3_twinning.experiments.paper import CASES, PAPER_JOBS
from sb3_twinning.experiments.records import MAX_MAGNITUDE, check_record, load_case, load_method
from sb3_twinning.experiments.runner import (
    MAX_ARRAY_BYTES,
    InvalidResult,
    Job,
    read_result,
    resume_jobs,
    run_jobs,
    write_npz_atomic,
)

EPISODES = 6


@pytest.fixture()
def no_hang():
    """Fail (instead of hanging forever) if the test blocks for 20 s, e.g. opening a FIFO."""

    def hung(signum, frame):
        raise TimeoutError("blocked for 20 s")

    previous = signal.signal(signal.SIGALRM, hung)
    signal.alarm(20)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, previous)


def forged(job: Job, **fields: np.ndarray) -> dict[str, np.ndarray]:
    """Valid records of ``job`` with ``fields`` replaced."""
    return {**runner_jobs.records(job), **fields}


def bomb(path: Path, nbytes: int) -> Path:
    """A small .npz whose 'reward' array is ``nbytes`` of deflated zeros (a declared size, honestly stored)."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive, archive.open("reward.npy", "w") as f:
        np.lib.format.write_array_header_1_0(
            f, {"descr": "<f8", "fortran_order": False, "shape": (nbytes // 8,)}
        )
        for _ in range(nbytes // 2**20):
            f.write(bytes(2**20))
    return path


# --- item 3: forged results are never trusted ------------------------------------------------------------


def test_a_result_symlinked_outside_out_is_refused_moved_aside_and_redone(tmp_path, capsys):
    out, outside = tmp_path / "out", tmp_path / "elsewhere"
    job = Job("c", "m", 0, 4)
    forgery = write_npz_atomic(outside / "forged.npz", forged(job, reward=np.full(4, 123.0)))
    job.path(out).parent.mkdir(parents=True)
    job.path(out).symlink_to(forgery)
    with pytest.raises(InvalidResult, match=re.escape(f"{job.path(out)}: a symlink, not a regular file")):
        read_result(job.path(out), out)
    run_jobs([job], runner_jobs.records, out, workers=1, progress=False)
    assert "moved it to seed_000_ep4.npz.invalid" in capsys.readouterr().err
    assert not job.path(out).is_symlink() and read_result(job.path(out), out)["reward"].max() < 0
    assert read_result(forgery)["reward"][0] == 123.0  # what the link pointed to is left untouched


def test_a_symlinked_method_folder_is_moved_aside_and_nothing_written_through_it(tmp_path, capsys):
    out, outside = tmp_path / "out", tmp_path / "elsewhere"
    job = Job("c", "m", 0, 4)
    write_npz_atomic(outside / job.path(out).name, forged(job, reward=np.full(4, 123.0)))
    (out / "c").mkdir(parents=True)
    (out / "c" / "m").symlink_to(outside, target_is_directory=True)
    run_jobs([job], runner_jobs.records, out, workers=1, progress=False)
    err = capsys.readouterr().err
    assert f"{out / 'c' / 'm'} is a symlink; results are read only from real folders" in err
    assert f"moved {out / 'c' / 'm'} to m.invalid" in err
    assert (out / "c" / "m.invalid").is_symlink() and not (out / "c" / "m").is_symlink()
    assert [p.name for p in outside.iterdir()] == [job.path(out).name]  # nothing new written there
    assert read_result(outside / job.path(out).name)["reward"][0] == 123.0
    assert read_result(job.path(out), out)["reward"].max() < 0


@pytest.mark.parametrize("kind", ["a file", "a FIFO"])
@pytest.mark.parametrize("level", ["study", "method"])
def test_a_file_or_fifo_in_place_of_a_folder_is_moved_aside_and_redone(
    tmp_path, no_hang, capsys, kind, level
):
    job = Job("c", "m", 0, 4)
    entry = tmp_path / "c" if level == "study" else tmp_path / "c" / "m"
    entry.parent.mkdir(parents=True, exist_ok=True)
    if kind == "a file":
        entry.write_bytes(b"junk")
    else:
        os.mkfifo(entry)
    run_jobs([job], runner_jobs.records, tmp_path, workers=1, progress=False)
    err = capsys.readouterr().err
    assert f"{entry} is {kind}; results are read only from real folders" in err
    assert f"moved {entry} to {entry.name}.invalid" in err
    assert entry.is_dir() and entry.with_name(f"{entry.name}.invalid").exists()
    assert read_result(job.path(tmp_path), tmp_path)["reward"].shape == (4,)
    run_jobs([job], runner_jobs.records, tmp_path, workers=1, progress=False)  # a rerun finds it valid
    assert "invalid" not in capsys.readouterr().err


def test_real_folder_makes_the_root_and_moves_what_is_not_a_folder_aside(tmp_path, no_hang):
    assert real_folder(tmp_path / "new" / "out", "case", "figures").is_dir()  # --out and its parents made
    os.mkfifo(tmp_path / "new" / "out" / "other")
    with pytest.warns(
        UserWarning, match="other was a FIFO; moved it to other.invalid and made a real folder"
    ):
        folder = real_folder(tmp_path / "new" / "out", "other", "figures")
    assert folder.is_dir() and (tmp_path / "new" / "out" / "other.invalid").is_fifo()


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        (
            "reward",
            np.full(EPISODES, 1e308),
            "'reward' is outside [-1e+12, 1e+12] in episodes [1, 2, 3, 4, 5, 6]",
        ),
        ("reward", np.full(EPISODES, -np.inf), "'reward' is not finite in episodes [1, 2, 3, 4, 5, 6]"),
        ("reward", np.zeros(EPISODES, complex), "'reward' has dtype complex128"),
        ("wall_time", np.array(["3"] * EPISODES), "'wall_time' has dtype <U1"),
        ("clone", np.full(EPISODES, 2.0), "'clone' is outside [0, 1]"),
        ("flight_state", np.zeros((31, 6), complex), "'flight_state' has dtype complex128"),
        (
            "buffer_real",
            np.full((5, 31, 6), 1e300),
            "'buffer_real' is outside [-1e+12, 1e+12] in 930 entries",
        ),
        ("flight_state", np.zeros(5), "'flight_state' has shape (5,), expected (T, d) with T=31"),
        (
            "buffer_virtual",
            np.zeros((5, 30, 6)),
            "'buffer_virtual' has shape (5, 30, 6), expected (n, L, d) with n=5, L=31, d=6",
        ),
        (
            "buffer_real",
            np.zeros((5, 31, 4)),  # the flight's states have 6 entries
            "'buffer_real' has shape (5, 31, 4), expected (n, L, d) with n=5, L=31, d=6",
        ),
    ],
)
def test_values_beyond_the_bound_complex_or_misshapen_fields_are_refused(field, value, message):
    job = Job("case2", "rt_min_error", 0, EPISODES)
    with pytest.raises(ValueError, match=re.escape(message)):
        PAPER_JOBS.check(job, forged(job, **{field: value}))


def test_what_a_record_may_hold_by_design_passes():
    arrays = runner_jobs.records(Job("c", "m", 0, EPISODES))
    arrays["j_live"][:] = np.inf  # a twin rollout that diverged
    arrays["mean_q"][:] = -np.inf  # a critic that diverged
    arrays["assimilation_cost"][:2] = 1e300  # a twin fit that diverged
    arrays["assimilation_cost"][2:] = np.nan  # plain DDPG has no twin
    arrays["buffer_virtual"][1] = np.nan  # a replay that diverged
    arrays["reward"][:] = -MAX_MAGNITUDE
    arrays["switch"] = np.zeros(EPISODES, bool)
    check_record(arrays, EPISODES, ("buffer_real", "flight_time"))
    del arrays["flight_actions"]
    with pytest.raises(ValueError, match=re.escape("missing fields ['flight_actions']")):
        check_record(arrays, EPISODES)  # a final group is whole or absent


@pytest.mark.filterwarnings("error::RuntimeWarning")  # no overflow drawing it either
def test_a_run_whose_critic_or_twin_diverged_is_kept_and_drawn(tmp_path):
    """A diverged critic or twin is the run's result (every rerun gives it again): never refused."""
    job = Job("case2", "rt_min_error", 0, EPISODES)
    diverged = np.array([np.inf, -np.inf, 1e308, -1e308, np.nan, 2.0])
    arrays = forged(
        job,
        mean_q=diverged,
        j_live=-diverged,
        j_idle=diverged,
        assimilation_cost=diverged,
        live_model_free=np.array([1.0, 1.0, 0.0, 0.0, 1.0, 1.0]),
    )
    write_npz_atomic(job.path(tmp_path), arrays)
    assert resume_jobs([job], tmp_path, PAPER_JOBS.check) == []
    paths = figures.case_figures(CASES["case2"], load_case(tmp_path, "case2", EPISODES), tmp_path)
    assert {"q_value.png", "assimilation.png", "twin_rewards_rt_min_error.png"} <= {p.name for p in paths}


def test_final_records_of_another_env_pass_when_their_fields_agree(tmp_path):
    """An env with 3 states and 1 action: its flight and buffer are kept; the buffer is drawn, the drone's
    flight figure is not."""
    job = Job("case2", "rt_min_error", 0, EPISODES)
    rng = np.random.default_rng(0)
    states = {
        "flight_state": np.zeros((31, 3)),
        "flight_cycle_state": np.zeros((31, 3)),
        "flight_actions": np.zeros((30, 1)),
        "buffer_real": rng.normal(size=(5, 31, 3)),
        "buffer_virtual": rng.normal(size=(5, 31, 3)),
    }
    write_npz_atomic(job.path(tmp_path), forged(job, **states))
    assert resume_jobs([job], tmp_path, PAPER_JOBS.check) == []
    paths = figures.case_figures(CASES["case2"], load_case(tmp_path, "case2", EPISODES), tmp_path)
    names = [p.name for p in paths]
    assert "buffer_rt_min_error.png" in names and not any(n.startswith("flight_") for n in names)


def test_a_fifo_named_like_a_result_is_refused_without_being_opened(tmp_path, no_hang, capsys):
    job = Job("c", "m", 0, 4)
    job.path(tmp_path).parent.mkdir(parents=True)
    os.mkfifo(job.path(tmp_path))
    assert resume_jobs([job], tmp_path) == [job]
    assert f"invalid result {job.path(tmp_path)}: a FIFO, not a regular file" in capsys.readouterr().err
    run_jobs([job], runner_jobs.records, tmp_path, workers=1, progress=False)
    assert read_result(job.path(tmp_path), tmp_path)["reward"].shape == (4,)


def test_a_compressed_array_too_large_to_be_a_result_is_refused_before_it_is_decompressed(tmp_path):
    path = bomb(tmp_path / "seed_000_ep6.npz", 2 * MAX_ARRAY_BYTES)
    assert path.stat().st_size < 2**20
    with pytest.raises(InvalidResult, match=f"entry 'reward.npy' declares {2 * MAX_ARRAY_BYTES + 128} bytes"):
        read_result(path)


def test_an_array_header_that_disagrees_with_its_entry_is_refused(tmp_path):
    path = tmp_path / "r.npz"
    with zipfile.ZipFile(path, "w") as archive, archive.open("reward.npy", "w") as f:
        np.lib.format.write_array_header_1_0(f, {"descr": "<f8", "fortran_order": False, "shape": (2**40,)})
        f.write(bytes(32))  # a header that claims 8 TiB over 32 bytes of data
    with pytest.raises(InvalidResult, match=re.escape(f"array 'reward' declares {2**43} bytes")):
        read_result(path)


def test_a_symlinked_figures_folder_is_replaced_by_a_real_one(tmp_path):
    out, outside = tmp_path / "out", tmp_path / "elsewhere"
    outside.mkdir()
    case = CASES["case2"]
    jobs = case.study.jobs(2, EPISODES, ["model_free", "rt_max_variance"])
    for job in jobs:
        write_npz_atomic(job.path(out), runner_jobs.records(job))
    folder = out / "case2" / "figures"
    folder.symlink_to(outside, target_is_directory=True)
    with pytest.warns(UserWarning, match="figures was a symlink; moved it to figures.invalid"):
        paths = figures.case_figures(case, load_case(out, "case2", EPISODES), out)
    assert paths and all(p.parent == folder and p.exists() for p in paths)
    assert list(outside.iterdir()) == [] and not folder.is_symlink()


def test_the_figures_never_write_through_a_symlinked_case_folder(tmp_path):
    """The case's figures are made below OUT, as the runner's results are: OUT/<case> itself is checked."""
    out, outside = tmp_path / "out", tmp_path / "elsewhere"
    case = CASES["case1"]
    for job in case.study.jobs(1, EPISODES, ["rt", "ddpg"]):
        write_npz_atomic(job.path(out), runner_jobs.records(job))
    results = load_case(out, "case1", EPISODES)
    (out / "case1").rename(outside)
    (out / "case1").symlink_to(outside, target_is_directory=True)
    with pytest.warns(UserWarning, match="case1 was a symlink; moved it to case1.invalid"):
        paths = figures.case_figures(case, results, out)
    assert paths and all(p.parent == out / "case1" / "figures" for p in paths)
    assert not (outside / "figures").exists() and not (out / "case1").is_symlink()


# --- item 4: one bad file never blocks a rerun -----------------------------------------------------------


def test_a_wrong_final_field_fails_the_resume_check_and_is_redone(tmp_path, capsys):
    job = Job("case2", "rt_min_error", 0, EPISODES)
    write_npz_atomic(job.path(tmp_path), forged(job, flight_actions=np.zeros((30, 3, 1))))
    assert resume_jobs([job], tmp_path, PAPER_JOBS.check) == [job]
    err = capsys.readouterr().err
    assert "'flight_actions' has shape (30, 3, 1), expected (A, m)" in err and "moved it to" in err
    assert not job.path(tmp_path).exists()


def test_seeds_whose_final_arrays_differ_in_shape_still_stack(tmp_path):
    jobs = [Job("c", "m", seed, EPISODES) for seed in range(3)]
    for job in jobs:
        write_npz_atomic(job.path(tmp_path), runner_jobs.records(job))
    other = forged(jobs[2], flight_time=np.linspace(0, 1.5, 11), flight_state=np.zeros((11, 6)))
    write_npz_atomic(jobs[2].path(tmp_path), other)
    with pytest.warns(UserWarning, match="seed_002_ep6.npz left out of the flight_time/flight_state/"):
        loaded = load_method(tmp_path / "c" / "m", EPISODES)
    assert loaded["reward"].shape == (3, EPISODES) and loaded["flight_state"].shape == (2, 31, 6)
    assert loaded["buffer_real"].shape == (3, 5, 31, 6)


def test_folders_and_files_the_study_does_not_know_are_ignored_and_named_once(tmp_path):
    job = Job("case1", "rt", 0, EPISODES)
    write_npz_atomic(job.path(tmp_path), runner_jobs.records(job))
    (tmp_path / "case1" / "oldmethod").mkdir()
    (tmp_path / "case1" / "oldmethod" / "seed_000_ep6.npz").write_bytes(b"junk")
    (tmp_path / "case1" / "notes.txt").write_text("stray")
    (tmp_path / "case1" / "rt" / "seed_0_ep6.npz").write_bytes(b"junk")  # not a name the runner writes
    with pytest.warns(UserWarning) as caught:
        loaded = load_case(tmp_path, "case1", EPISODES, range(1))
    assert list(loaded) == ["rt"]
    said = [str(w.message) for w in caught]
    assert len(said) == 2 and "ignored ['seed_0_ep6.npz']" in said[0]
    assert "ignored notes.txt (not a real folder); oldmethod (" in said[1] and "cannot be read" in said[1]
    with pytest.warns(UserWarning) as caught:
        assert list(load_case(tmp_path, "case1", EPISODES, range(1), methods=["rt"])) == ["rt"]
    said = [str(w.message) for w in caught]
    assert "ignored notes.txt (not a method of the study); oldmethod (not a method of the study)" in said[1]


@pytest.fixture()
def fake_training(monkeypatch):
    monkeypatch.setattr(cli, "JOB_FUNCTION", runner_jobs.records)


def test_reproduce_redoes_every_forged_file_and_writes_a_sane_report(
    tmp_path, fake_training, no_hang, capsys
):
    out, outside = tmp_path / "out", tmp_path / "elsewhere"
    argv = f"reproduce case2 --seeds 1 --episodes {EPISODES} --out {out} --workers 1".split()
    cli.main(argv)
    path = {m: Job("case2", m, 0, EPISODES).path(out) for m in CASES["case2"].run_methods(True)}
    fresh = {m: read_result(p) for m, p in path.items()}
    job = Job("case2", "sac", 0, EPISODES)
    symlinked = write_npz_atomic(outside / "forged.npz", forged(job, reward=np.full(EPISODES, 123.0)))
    path["sac"].unlink()
    path["sac"].symlink_to(symlinked)
    write_npz_atomic(path["td3"], forged(job, reward=np.full(EPISODES, 1e308)))
    write_npz_atomic(path["model_based"], forged(job, reward=np.zeros(EPISODES, complex)))
    path["model_free"].unlink()
    os.mkfifo(path["model_free"])
    bomb(path["rt_min_error"].with_suffix(".tmp"), 2 * MAX_ARRAY_BYTES).replace(path["rt_min_error"])
    write_npz_atomic(path["rt_max_variance"], forged(job, buffer_virtual=np.zeros((5, 2, 6))))
    (out / "case2" / "oldmethod").mkdir()
    (out / "case2" / "oldmethod" / f"seed_000_ep{EPISODES}.npz").write_bytes(b"junk")
    (outside / "figures").mkdir()
    shutil.rmtree(out / "case2" / "figures")
    (out / "case2" / "figures").symlink_to(outside / "figures", target_is_directory=True)
    capsys.readouterr()
    with pytest.warns(UserWarning):
        cli.main(argv)
    err = capsys.readouterr().err
    for method in ("sac", "td3", "model_based", "model_free", "rt_min_error", "rt_max_variance"):
        assert f"invalid result {path[method]}:" in err
        again = read_result(path[method], out)
        assert all(np.array_equal(again[k], fresh[method][k]) for k in fresh[method])  # redone
    report = (out / "report.md").read_text()
    assert "123" not in report and "inf" not in report and "nan" not in report
    assert (
        list((outside / "figures").iterdir()) == [] and (out / "case2" / "figures" / "rewards.png").exists()
    )


def evaluations(steps: int = 1000) -> dict[str, np.ndarray]:
    """Periodic-evaluation records of a run of ``steps`` env steps (an evaluation every 500)."""
    n = steps // 500
    return {
        "eval_points": 500.0 * np.arange(1, n + 1),
        "eval_steps": 500.0 * np.arange(1, n + 1),
        "eval_return": np.linspace(-1500, -200, n),
        "eval_std": np.full(n, 10.0),
        "train_seconds": np.arange(1.0, n + 1),
    }


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("eval_return", np.array([-1e308, 1e308]), "'eval_return' is outside [-1e+12, 1e+12]"),
        ("eval_return", np.zeros(2, complex), "'eval_return' has dtype complex128"),
        ("eval_steps", np.array(1000.0), "fields of unequal length or empty"),
        ("eval_steps", np.array([500.0, np.inf]), "'eval_steps' is not finite"),
    ],
)
def test_a_forged_comparison_record_is_refused(field, value, message):
    from sb3_twinning.experiments.comparison import PENDULUM

    job = PENDULUM.study.jobs(1, 1000)[0]
    with pytest.raises(ValueError, match=re.escape(message)):
        PENDULUM.study.check_job(job, {**evaluations(), field: value})


def test_a_comparison_report_never_writes_through_a_symlinked_figures_folder(tmp_path):
    from sb3_twinning.experiments.comparison import PENDULUM, write_report

    out, outside = tmp_path / "out", tmp_path / "elsewhere"
    outside.mkdir()
    for job in PENDULUM.study.jobs(2, 1000):
        write_npz_atomic(job.path(out), evaluations())
    (out / "pendulum" / "figures").symlink_to(outside, target_is_directory=True)
    with pytest.warns(UserWarning, match="figures was a symlink"):
        write_report(PENDULUM, out, 2, 1000)
    assert list(outside.iterdir()) == [] and (out / "pendulum" / "figures" / "evaluation.png").exists()


def test_a_forged_model_selection_table_is_not_read(tmp_path):
    """A FIFO, a symlink or junk named like the model-selection table is passed over (and the study run
    again), never waited on or trusted."""
    import os

    import pytest

    from sb3_twinning.experiments.report import model_selection_markdown

    folder = tmp_path / "model-selection"
    folder.mkdir()
    os.mkfifo(folder / "table.csv")
    with pytest.warns(UserWarning, match="not a regular file"):
        assert model_selection_markdown(folder) is None  # returns at once: a FIFO is never opened
    os.remove(folder / "table.csv")
    outside = tmp_path / "elsewhere.csv"
    outside.write_text("model,n_weights,rho_x,rho_z,rho_theta,test_error\nM3,39,1,1,1,0\n")
    os.symlink(outside, folder / "table.csv")
    with pytest.warns(UserWarning, match="not a regular file"):
        assert model_selection_markdown(folder) is None
    os.remove(folder / "table.csv")
    (folder / "table.csv").write_text("model,n_weights\nM3,lots\n")
    with pytest.warns(UserWarning, match="not a model-selection table"):
        assert model_selection_markdown(folder) is None
    (folder / "table.csv").write_text(outside.read_text())
    assert "| M3 | 39 |" in model_selection_markdown(folder)
