"""Per-episode statistics of a training run, collected during ``learn`` (the records of :mod:`sb3_twinning.experiments.records`).

Works for ``RTDDPG`` (its referee writes one logger row per episode, captured by :class:`RowCapture`)
and for the plain baselines (DDPG, TD3, SAC) alike; the mean critic Q is measured the same way for all, and
the same way as RTDDPG's ``rt/mean_q`` log (:class:`~sb3_twinning.common.critic_q.MeanQMonitor`: the
critic-loss forward passes over the mini-batches).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import KVWriter

from sb3_twinning.common.critic_q import MeanQMonitor
from sb3_twinning.experiments.records import EPISODE_FIELDS

#: Logger tag → record field (RTDDPG's referee and twin callbacks).
TAGS = {
    "rt/switch": "switch",
    "rt/clone": "clone",
    "twin/buffer_changed": "buffer_updated",
    "twin/assimilation_cost": "assimilation_cost",
    "twin/j_live": "j_live",
    "twin/j_idle": "j_idle",
}


class RowCapture(KVWriter):
    """An SB3 logger output that keeps every dumped row that closes an RT episode (has ``rt/episode``)."""

    def __init__(self) -> None:
        self.rows: list[dict[str, Any]] = []

    def write(self, key_values: dict[str, Any], key_excluded: dict[str, Any], step: int = 0) -> None:
        """Keep the row if it is an RT episode row.

        :param key_values: the logged values.
        :param key_excluded: SB3's per-key excluded formats (unused).
        :param step: the logger step.
        """
        if "rt/episode" in key_values:
            self.rows.append(dict(key_values))

    def close(self) -> None:
        """Nothing to release."""


class EpisodeStatsCallback(BaseCallback):
    """Per learned episode: wall time and mean critic Q; reports each finished episode to ``sink``.

    :param sink: object with ``put(1)`` called per finished episode (progress), or None.
    """

    def __init__(self, sink: Any = None) -> None:
        super().__init__()
        self.sink = sink
        self.wall_time: list[float] = []
        self.mean_q: list[float] = []
        self._q: MeanQMonitor | None = None
        self._mark: float | None = None

    def _on_training_start(self) -> None:
        self._q = MeanQMonitor(self.model.critic)

    def _on_rollout_start(self) -> None:
        self._close_episode()
        self._mark = time.perf_counter()

    def _on_training_end(self) -> None:
        self._close_episode()
        if self._q is not None:
            self._q.remove()

    def _close_episode(self) -> None:
        if self._mark is None:
            return
        assert self._q is not None  # attached in _on_training_start, before the first rollout
        self.wall_time.append(time.perf_counter() - self._mark)
        self.mean_q.append(self._q.pop_mean())
        self._mark = None

    def _on_step(self) -> bool:
        if self.sink is not None and np.any(self.locals.get("dones", False)):
            self.sink.put(1)
        return True


def episode_arrays(
    rewards: np.ndarray,
    recorder: EpisodeStatsCallback,
    rows: list[dict[str, Any]],
    initially_model_free: bool,
) -> dict[str, np.ndarray]:
    """Assemble the :data:`EPISODE_FIELDS` arrays, aligned on the Monitor's episodes.

    Episodes before the recorder started (the DDPG baseline's pre-filled bootstrap) get NaN timings and Q.

    :param rewards: Monitor episode returns, all episodes.
    :param recorder: the callback used during ``learn``.
    :param rows: RT logger rows (empty for plain DDPG).
    :param initially_model_free: whether the model-free actor is live before the first referee decision.
    """
    n = len(rewards)
    out = {key: np.full(n, np.nan) for key in EPISODE_FIELDS}
    out["reward"] = np.asarray(rewards, dtype=float)
    learned = len(recorder.wall_time)
    out["wall_time"][n - learned :] = recorder.wall_time[:n]
    out["mean_q"][n - learned :] = recorder.mean_q[:n]
    if not rows:
        out["live_model_free"][:] = 1.0
        return out
    for row in rows:
        k = int(row["rt/episode"]) - 1
        if not 0 <= k < n:
            continue
        for tag, field in TAGS.items():
            if tag in row:
                out[field][k] = float(row[tag])
        out["model_failure"][k] = float(max(row.get("rt/rvet_fail", 0.0), row.get("rt/model_failure", 0.0)))
    # The row of episode k holds the live policy chosen *after* it: shift by one episode.
    after = np.full(n, np.nan)
    for row in rows:
        k = int(row["rt/episode"]) - 1
        if 0 <= k < n:
            after[k] = 1.0 - float(row["rt/live_model_based"])
    out["live_model_free"] = np.concatenate([[float(initially_model_free)], after[:-1]])
    return out
