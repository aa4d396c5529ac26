"""FWMAV-v0 physics throughput: flapping cycles per second, scalar env vs the batched kernel.

Run: ``python benchmarks/bench_env.py``. Prints medians over repeats, measured side by side.
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym
import numpy as np

import sb3_twinning  # noqa: F401
from sb3_twinning.common.gp_actions import gp_action_sequences
from sb3_twinning.envs.fwmav.config import FWMAVConfig
from sb3_twinning.envs.fwmav.dynamics import PhysicsParams, integrate_open_loop


def median_rate(fn, n_cycles: int, repeats: int) -> float:
    """Median cycles per second of ``fn`` over ``repeats`` runs (after one warm-up)."""
    fn()
    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        rates.append(n_cycles / (time.perf_counter() - start))
    return statistics.median(rates)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes", type=int, default=64, help="episodes per measurement")
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    cfg = FWMAVConfig()
    low, high = np.array(cfg.action_low), np.array(cfg.action_high)
    actions = gp_action_sequences(np.random.default_rng(0), args.episodes, cfg.n_cycles, low, high)
    n_cycles = args.episodes * cfg.n_cycles
    env = gym.make("FWMAV-v0")

    def scalar() -> None:
        for episode in actions:
            env.reset()
            for action in episode:
                env.step(action)

    physics = PhysicsParams(cfg)

    def batched() -> None:
        integrate_open_loop(actions, physics.vector, physics.radii, physics.weights, cfg.substeps)

    rate_scalar = median_rate(scalar, n_cycles, args.repeats)
    rate_batched = median_rate(batched, n_cycles, args.repeats)
    print(f"substeps per cycle: {cfg.substeps}, blade elements per wing: {cfg.n_blade}")
    rows = (("gym.make('FWMAV-v0').step ", rate_scalar), ("batched integrate_open_loop", rate_batched))
    for label, rate in rows:
        print(f"{label}: {rate:10.0f} cycles/s  ({rate / cfg.n_cycles:7.1f} episodes/s)")
    print(f"speed-up batched / scalar  : {rate_batched / rate_scalar:10.2f}x")
    physics_s = 25 * 250 * cfg.n_cycles / rate_scalar
    print(f"physics time of 25 seeds x 250 episodes through env.step: {physics_s:.1f} s")


if __name__ == "__main__":
    main()
