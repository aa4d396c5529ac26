"""The multi-seed runner: results per seed, atomic writes, resume, backends."""

from __future__ import annotations

import numpy as np
import pytest

from sb3_twinning.experiments.runner import Job, JobsFailed, pending_jobs, run_jobs, write_npz_atomic


def fake_training(job: Job, sink) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(job.seed)
    for _ in range(job.budget):
        if sink is not None:
            sink.put(1)
    return {"reward": rng.normal(size=job.budget), "seed": np.array(job.seed)}


def failing_training(job: Job, sink) -> dict[str, np.ndarray]:
    if job.seed == 1:
        raise RuntimeError("boom")
    return fake_training(job, sink)


JOBS = [Job("caseX", "rt", seed, 4) for seed in range(3)]


@pytest.mark.parametrize("backend", ["serial", "process"])
def test_results_written_per_seed(tmp_path, backend):
    paths = run_jobs(JOBS, fake_training, tmp_path, workers=2, backend=backend, progress=False)
    for job, path in zip(JOBS, paths, strict=True):
        with np.load(path) as data:
            assert int(data["seed"]) == job.seed
            np.testing.assert_array_equal(data["reward"], np.random.default_rng(job.seed).normal(size=4))
    assert path.parent == tmp_path / "caseX" / "rt"


def test_results_go_to_a_new_output_folder_whose_parents_are_made(tmp_path):
    out = tmp_path / "new" / "dir"  # neither exists yet
    paths = run_jobs(JOBS, fake_training, out, workers=1, backend="serial", progress=False)
    assert paths == [job.path(out) for job in JOBS] and all(path.is_file() for path in paths)


@pytest.mark.parametrize("backend", ["serial", "process"])
def test_a_failing_seed_keeps_the_others(tmp_path, backend):
    with pytest.raises(JobsFailed, match="seed 1: RuntimeError: boom") as caught:
        run_jobs(JOBS, failing_training, tmp_path, workers=2, backend=backend, progress=False)
    assert list(caught.value.failures) == [JOBS[1]]
    assert [j.seed for j in pending_jobs(JOBS, tmp_path)] == [1]  # seeds 0 and 2 were written


def test_resume_skips_finished_and_failure_keeps_others(tmp_path):
    with pytest.raises(JobsFailed, match="boom"):
        run_jobs(JOBS, failing_training, tmp_path, workers=1, backend="serial", progress=False)
    assert [j.seed for j in pending_jobs(JOBS, tmp_path)] == [1]
    marker = JOBS[0].path(tmp_path).stat().st_mtime_ns
    run_jobs(JOBS, fake_training, tmp_path, workers=1, backend="serial", progress=False)
    assert pending_jobs(JOBS, tmp_path) == []
    assert JOBS[0].path(tmp_path).stat().st_mtime_ns == marker  # not re-run


def test_atomic_write_leaves_no_partial_file(tmp_path):
    target = tmp_path / "a" / "r.npz"

    class Unsaveable:
        def __array__(self, *args, **kwargs):
            raise RuntimeError("cannot convert")

    with pytest.raises(RuntimeError):
        write_npz_atomic(target, {"x": Unsaveable()})
    assert not target.exists() and list(target.parent.iterdir()) == []


def test_bad_arguments(tmp_path):
    with pytest.raises(ValueError, match="backend"):
        run_jobs(JOBS, fake_training, tmp_path, workers=2, backend="threads", progress=False)
    for workers in (0, -1):
        with pytest.raises(ValueError, match="workers"):
            run_jobs(JOBS, fake_training, tmp_path, workers=workers, progress=False)


def test_budget_is_part_of_the_result(tmp_path):
    run_jobs(JOBS, fake_training, tmp_path, workers=1, backend="serial", progress=False)
    longer = [Job(j.study, j.method, j.seed, 8) for j in JOBS]
    assert pending_jobs(longer, tmp_path) == longer  # a different budget is not a finished job


def test_ray_backend(tmp_path):
    pytest.importorskip("ray")
    import sys

    from ray import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # test module is not importable by workers
    paths = run_jobs(JOBS[:2], fake_training, tmp_path, workers=2, backend="ray", progress=False)
    assert all(p.exists() for p in paths)
