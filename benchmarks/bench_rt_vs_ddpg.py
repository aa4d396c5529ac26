"""Paper case 1 (offline-calibrated M3 twin): RTDDPG vs the plain-DDPG baseline, rewards and wall time.

Run: ``python benchmarks/bench_rt_vs_ddpg.py --seeds 5 --episodes 100 --out out/bench_rt_vs_ddpg.json``.

Per seed, RT (``RTDDPG("FWMAV-v0", twin_start="offline")``) and DDPG (``make_ddpg_baseline``, the same
5 GP bootstrap episodes, then ``learn``) run one after the other in this process. Reported:

- seed-mean episode return curves (``Monitor`` returns, eq. 4) of both;
- the first episode where each seed-mean curve closes 90 % of the gap between the first-episode return
  and DDPG's final return (mean of its last 10 episodes), i.e. reaches R_1 + 0.9 (R_DDPG,final − R_1);
- per-episode wall time (rollout + every update + referee), mean over the episodes after the bootstrap,
  and the ratio RT / DDPG. Both run with ``--torch-threads`` intra-op threads (default 1: on a 2-core
  machine torch's OpenMP pool makes the small 30-update DDPG step erratic under any concurrent load).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback

import sb3_twinning  # noqa: F401
from sb3_twinning import RTDDPG
from sb3_twinning.common.baseline import baseline_timesteps, episode_length, make_ddpg_baseline
from sb3_twinning.common.defaults import N_BOOTSTRAP
from sb3_twinning.envs.fwmav.config import FWMAVConfig
from sb3_twinning.envs.fwmav.default_twin import offline_weights


class EpisodeClock(BaseCallback):
    """Wall time of each learned episode: from one ``on_rollout_start`` to the next (or training end)."""

    def __init__(self) -> None:
        super().__init__()
        self.marks: list[float] = []

    def _on_rollout_start(self) -> None:
        self.marks.append(time.perf_counter())

    def _on_training_end(self) -> None:
        self.marks.append(time.perf_counter())

    def _on_step(self) -> bool:
        return True

    @property
    def durations(self) -> np.ndarray:
        return np.diff(self.marks)


def run_rt(seed: int, episodes: int) -> tuple[np.ndarray, np.ndarray, dict]:
    model = RTDDPG("FWMAV-v0", twin_start="offline", seed=seed, device="cpu")
    clock = EpisodeClock()
    model.learn(episodes * episode_length(model), callback=clock)  # N_ep · N_c
    returns = np.array(model.env.envs[0].get_episode_rewards())
    info = {"live_model_based_final": model.policy.live == "model_based"}
    return returns, clock.durations, info


def run_ddpg(seed: int, episodes: int) -> tuple[np.ndarray, np.ndarray]:
    model = make_ddpg_baseline("FWMAV-v0", seed=seed, device="cpu")
    clock = EpisodeClock()
    model.learn(baseline_timesteps(episodes, episode_length(model), N_BOOTSTRAP), callback=clock)
    return np.array(model.env.envs[0].get_episode_rewards()), clock.durations


def first_crossing(curve: np.ndarray, threshold: float) -> int | None:
    """1-based episode where ``curve`` first reaches ``threshold`` (returns are ≤ 0, higher is better)."""
    hits = np.nonzero(curve >= threshold)[0]
    return int(hits[0]) + 1 if hits.size else None


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--out", type=Path, default=Path("out/bench_rt_vs_ddpg.json"))
    parser.add_argument(
        "--torch-threads", type=int, default=1, help="torch intra-op threads for both methods (default 1)"
    )
    args = parser.parse_args()
    th.set_num_threads(args.torch_threads)

    start = time.perf_counter()
    offline_weights(FWMAVConfig())
    calibration_time = time.perf_counter() - start
    rt_returns, ddpg_returns, rt_times, ddpg_times, rt_info = [], [], [], [], []
    for seed in range(args.seeds):
        returns, durations, info = run_rt(seed, args.episodes)
        rt_returns.append(returns[: args.episodes])
        rt_times.append(durations[N_BOOTSTRAP:])
        rt_info.append(info)
        returns, durations = run_ddpg(seed, args.episodes)
        ddpg_returns.append(returns[: args.episodes])
        ddpg_times.append(durations)
        print(
            f"seed {seed}: RT last-10 {rt_returns[-1][-10:].mean():.3f}  DDPG last-10 {ddpg_returns[-1][-10:].mean():.3f}"
        )

    rt_mean, ddpg_mean = np.mean(rt_returns, axis=0), np.mean(ddpg_returns, axis=0)
    first = rt_mean[0]
    ddpg_final = float(ddpg_mean[-10:].mean())
    threshold = first + 0.9 * (ddpg_final - first)
    rt_time, ddpg_time = float(np.mean(np.concatenate(rt_times))), float(np.mean(np.concatenate(ddpg_times)))
    result = {
        "seeds": args.seeds,
        "episodes": args.episodes,
        "first_episode_return": float(first),
        "ddpg_final_return_last10": ddpg_final,
        "rt_final_return_last10": float(rt_mean[-10:].mean()),
        "threshold_90pct": float(threshold),
        "rt_episode_90pct": first_crossing(rt_mean, threshold),
        "ddpg_episode_90pct": first_crossing(ddpg_mean, threshold),
        "rt_seed_std_last10": float(np.std([r[-10:].mean() for r in rt_returns])),
        "ddpg_seed_std_last10": float(np.std([r[-10:].mean() for r in ddpg_returns])),
        "wall_time_per_episode_rt_s": rt_time,
        "wall_time_per_episode_ddpg_s": ddpg_time,
        "wall_time_ratio_rt_over_ddpg": rt_time / ddpg_time,
        "wall_time_median_ratio_rt_over_ddpg": float(
            np.median(np.concatenate(rt_times)) / np.median(np.concatenate(ddpg_times))
        ),
        "torch_threads": args.torch_threads,
        "offline_calibration_s": calibration_time,
        "rt_mean_curve": rt_mean.tolist(),
        "ddpg_mean_curve": ddpg_mean.tolist(),
        "rt_model_based_live_at_end": [i["live_model_based_final"] for i in rt_info],
        "rt_returns_per_seed": [r.tolist() for r in rt_returns],
        "ddpg_returns_per_seed": [r.tolist() for r in ddpg_returns],
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1))
    for key, value in result.items():
        if not key.endswith(("curve", "_per_seed")):
            print(f"{key}: {value}")
    marks = sorted({m for m in (1, 5, 6, 10, 20, 30, 50, 75) if m <= args.episodes} | {args.episodes})
    print("episode  " + "  ".join(f"{m:>7d}" for m in marks))
    print("RT       " + "  ".join(f"{rt_mean[m - 1]:7.2f}" for m in marks))
    print("DDPG     " + "  ".join(f"{ddpg_mean[m - 1]:7.2f}" for m in marks))


if __name__ == "__main__":
    main()
