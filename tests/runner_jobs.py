"""Tiny picklable job functions for the runner tests, importable by spawned workers (no RT training).

Every function returns complete records (:func:`records`): all per-episode fields with one value per
episode and every end-of-training field, so they pass the paper's check (``PAPER_JOBS.check``) for any method.
"""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import numpy as np

from sb3_twinning.experiments.records import EPISODE_FIELDS
from sb3_twinning.experiments.runner import Job, ProgressSink

#: Seconds of training per episode in :func:`records` (its ``wall_time``).
EPISODE_SECONDS = 3.0
#: Set by a test in the driver before a run; a forked worker would see the new value, a spawned one not.
DRIVER_STATE = "imported"


def records(job: Job, sink: ProgressSink | None = None) -> dict[str, np.ndarray]:
    """Complete synthetic records of ``job``: a reward curve that depends on the seed, NaN-free timings.

    :param job: the job.
    :param sink: progress sink (one ``put(1)`` per episode).
    """
    for _ in range(job.budget):
        if sink is not None:
            sink.put(1)
    rng = np.random.default_rng(job.seed)
    arrays = {key: np.zeros(job.budget) for key in EPISODE_FIELDS}
    arrays["reward"] = -10.0 + np.arange(job.budget) + rng.normal(0, 0.1, job.budget)
    arrays["wall_time"] = np.full(job.budget, EPISODE_SECONDS)
    arrays["live_model_free"] = np.ones(job.budget)
    state = np.zeros((31, 6))
    arrays.update(
        flight_time=np.linspace(0, 1.5, 31),
        flight_state=state,
        flight_cycle_state=state,
        flight_actions=np.full((30, 3), 0.5),
        buffer_real=np.zeros((5, 31, 6)),
        buffer_virtual=np.zeros((5, 31, 6)),
    )
    return arrays


def only_seed_zero_is_fast(job: Job, sink: ProgressSink | None) -> dict[str, np.ndarray]:
    """Seed 0 of the first method finishes at once; every other job sleeps for a minute.

    :param job: the job.
    :param sink: progress sink.
    """
    if (job.seed, job.method) not in ((0, "m"), (0, "rt")):
        time.sleep(60)
    return records(job, sink)


def dies_or_raises(
    job: Job,
    sink: ProgressSink | None,
    marker_dir: str,
    kill_once: int = -1,
    kill_always: int = -1,
    raise_for: int = -1,
) -> dict[str, np.ndarray]:
    """Records, except that one seed's worker process is SIGKILLed the first time it runs (a marker file
    remembers it), one seed's is killed every time, and one seed raises.

    :param job: the job.
    :param sink: progress sink.
    :param marker_dir: folder of the marker files.
    :param kill_once: the seed whose first run kills its worker.
    :param kill_always: the seed whose every run kills its worker.
    :param raise_for: the seed that raises.
    """
    marker = Path(marker_dir) / f"killed_seed_{job.seed}"
    if job.seed == kill_always or (job.seed == kill_once and not marker.exists()):
        marker.touch()
        os.kill(os.getpid(), signal.SIGKILL)
    if job.seed == raise_for:
        raise RuntimeError(f"seed {job.seed} fails on its own")
    time.sleep(0.2)
    return records(job, sink)


def wrong_length(job: Job, sink: ProgressSink | None) -> dict[str, np.ndarray]:
    """Records of one episode fewer than asked for, for seed 1.

    :param job: the job.
    :param sink: progress sink.
    """
    if job.seed == 1:
        return records(Job(job.study, job.method, job.seed, job.budget - 1), sink)
    return records(job, sink)


def thread_counts(job: Job, sink: ProgressSink | None) -> dict[str, np.ndarray]:
    """Records plus the torch and numba thread counts and :data:`DRIVER_STATE` seen by the job.

    :param job: the job.
    :param sink: progress sink.
    """
    import numba
    import torch

    arrays = records(job, sink)
    arrays.update(
        torch_threads=np.array(torch.get_num_threads()),
        numba_threads=np.array(numba.get_num_threads()),
        driver_state=np.array(DRIVER_STATE),
    )
    return arrays


def _listening(ports: set[int]) -> list[str]:
    """``ip:port`` of the listening TCP sockets on ``ports`` (psutil, else ``ss -ltn``)."""
    try:
        import psutil  # shipped with ray (ray/thirdparty_files), importable once ray is

        return [
            f"{c.laddr.ip}:{c.laddr.port}"
            for c in psutil.net_connections("tcp")
            if c.status == psutil.CONN_LISTEN and c.laddr.port in ports
        ]
    except ImportError:
        import subprocess

        lines = subprocess.run(
            ["ss", "-ltnH"], capture_output=True, text=True, check=True
        ).stdout.splitlines()
        local = [line.split()[3] for line in lines if line.strip()]
        return [addr for addr in local if int(addr.rsplit(":", 1)[1]) in ports]


def ray_node(job: Job, sink: ProgressSink | None) -> dict[str, np.ndarray]:
    """Records plus, seen from inside a Ray task: the node's IP, the listening addresses of its GCS, raylet
    and object manager, and whether token authentication is on.

    :param job: the job.
    :param sink: progress sink.
    """
    import ray
    from ray._raylet import AuthenticationMode, get_authentication_mode

    node = next(n for n in ray.nodes() if n["Alive"])
    gcs_port = int(ray.get_runtime_context().gcs_address.rsplit(":", 1)[1])
    ports = {gcs_port, int(node["NodeManagerPort"]), int(node["ObjectManagerPort"])}
    arrays = records(job, sink)
    arrays.update(
        node_ip=np.array(ray.util.get_node_ip_address()),
        node_manager_address=np.array(node["NodeManagerAddress"]),
        gcs_port=np.array(gcs_port),
        listening=np.array(_listening(ports) or ["none"]),
        token_auth=np.array(get_authentication_mode() == AuthenticationMode.TOKEN),
    )
    return arrays


class TickSink:
    """A progress sink that keeps what it was given (``put(n)`` per episode or batch)."""

    def __init__(self) -> None:
        self.ticks: list[int] = []

    def put(self, n: int) -> None:
        self.ticks.append(n)
