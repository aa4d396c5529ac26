"""A local Ray instance started by the runner listens on the loopback interface only and uses token auth."""

from __future__ import annotations

import os

import pytest
import runner_jobs

from sb3_twinning.experiments.runner import Job, _local_ray_settings, read_result, run_jobs

ray = pytest.importorskip("ray")

LOOPBACK = ("127.0.0.1", "::ffff:127.0.0.1", "::1", "[::ffff:127.0.0.1]", "[::1]")


def test_local_instance_is_bound_to_loopback_with_token_auth(tmp_path, monkeypatch):
    from ray import cloudpickle

    cloudpickle.register_pickle_by_value(runner_jobs)  # tests/ is not on the Ray workers' path
    monkeypatch.delenv("RAY_AUTH_MODE", raising=False)
    (path,) = run_jobs(
        [Job("c", "m", 0, 2)], runner_jobs.ray_node, tmp_path, workers=1, backend="ray", progress=False
    )
    seen = read_result(path)
    assert str(seen["node_ip"]) == str(seen["node_manager_address"]) == "127.0.0.1"
    listening = [str(a) for a in seen["listening"]]
    gcs = [a for a in listening if a.endswith(f":{int(seen['gcs_port'])}")]
    assert gcs, f"the GCS port is not among the listening sockets {listening}"  # the check saw the GCS
    assert all(a.rsplit(":", 1)[0] in LOOPBACK for a in listening), listening  # not 0.0.0.0 or ::
    assert bool(seen["token_auth"])
    assert "RAY_AUTH_MODE" not in os.environ  # set only while the instance started


def test_a_users_auth_mode_is_kept(monkeypatch):
    from ray._private import ray_constants

    monkeypatch.setenv("RAY_AUTH_MODE", "disabled")
    clusters = ray_constants.ENABLE_RAY_CLUSTER
    with _local_ray_settings():
        assert os.environ["RAY_AUTH_MODE"] == "disabled" and ray_constants.ENABLE_RAY_CLUSTER is False
    assert os.environ["RAY_AUTH_MODE"] == "disabled" and ray_constants.ENABLE_RAY_CLUSTER == clusters
