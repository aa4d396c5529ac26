"""Digital-twin cost of RT (issue 3 targets): adjoint gradients, twin episodes, speed-up over finite diff.

Run: ``python benchmarks/bench_twin.py``. Every figure is the median of single calls after a warm-up.
Targets: one J_p gradient over 5 trajectories × 30 cycles ≤ 0.5 ms; one J_a gradient ≤ 0.3 ms; a twin
episode ≥ 100× cheaper than a ``FWMAV-v0`` episode (reset + 30 ``step`` calls under the same policy).
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import gymnasium as gym
import numpy as np

import sb3_twinning  # noqa: F401  (registers FWMAV-v0)
from sb3_twinning.common.twin_policies import LinearTanhPolicy
from sb3_twinning.envs.fwmav.config import FWMAVConfig
from sb3_twinning.envs.fwmav.database import generate_database
from sb3_twinning.envs.fwmav.twin import FWMAVTwin


def median_seconds(fn: Callable[[], object], repeats: int) -> float:
    """Median wall time of one call of ``fn`` over ``repeats`` calls, after 3 warm-up calls.

    :param fn: the call to time.
    :param repeats: number of timed calls.
    """
    for _ in range(3):
        fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def central_fd(cost: Callable[[np.ndarray], float], x: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    """Central finite-difference gradient (2 n cost evaluations), the baseline the adjoint replaces.

    :param cost: scalar function.
    :param x: point.
    :param eps: step.
    """
    grad = np.empty_like(x)
    for i in range(x.size):
        step = np.zeros_like(x)
        step[i] = eps
        grad[i] = (cost(x + step) - cost(x - step)) / (2 * eps)
    return grad


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=300)
    parser.add_argument("--model", default="M3")
    args = parser.parse_args()
    cfg = FWMAVConfig()
    low, high = np.array(cfg.action_low), np.array(cfg.action_high)
    data = generate_database(5, seed=0)
    twin = FWMAVTwin(args.model, cfg, seed=0)
    twin.fit(data, 300)  # realistic (calibrated) weights
    policy = LinearTanhPolicy(np.random.default_rng(0).normal(0, 0.3, (3, 6)), np.zeros(3), low, high)
    env = gym.make("FWMAV-v0")

    def env_episode() -> None:
        obs, _ = env.reset()
        for _ in range(cfg.n_cycles):
            obs, *_ = env.step(policy(obs))

    r = args.repeats
    t_jp = median_seconds(lambda: twin.assimilation_gradient(data), r)
    t_ja = median_seconds(lambda: twin.policy_gradient(policy), r)
    t_ep = median_seconds(lambda: twin.policy_cost(policy), r)
    t_roll = median_seconds(lambda: twin.rollout(policy), r)
    t_env = median_seconds(env_episode, max(20, r // 10))
    t_fd_p = median_seconds(
        lambda: central_fd(lambda w: twin.assimilation_gradient(data, w)[0], twin.get_weights()), 5
    )
    t_fd_a = median_seconds(
        lambda: central_fd(lambda p: twin.policy_cost(policy.with_params(p)), policy.params), 5
    )
    rt_episode = 50 * t_jp + 30 * t_ja + 2 * t_ep

    print(f"model {args.model} ({twin.model.n_weights} weights), {twin.substeps} sub-steps/cycle, medians:")
    rows = (
        ("J_p gradient, 5 traj x 30 cycles", t_jp, 0.5e-3),
        ("J_a gradient, one episode", t_ja, 0.3e-3),
        ("twin episode (policy_cost)", t_ep, t_env / 100),
        ("twin episode with trajectory (rollout)", t_roll, None),
        ("FWMAV-v0 episode (reset + 30 steps)", t_env, None),
        ("J_p by central finite differences", t_fd_p, None),
        ("J_a by central finite differences", t_fd_a, None),
        ("twin work of one RT episode (50+30 grads, 2 ep.)", rt_episode, 40e-3),
    )
    for label, seconds, target in rows:
        verdict = (
            ""
            if target is None
            else f"  target <= {target * 1e3:.3f} ms: {'ok' if seconds <= target else 'MISSED'}"
        )
        print(f"  {label:50s} {seconds * 1e3:9.4f} ms{verdict}")
    print(f"  FWMAV-v0 episode / twin episode: {t_env / t_ep:7.1f}x (target >= 100x)")
    print(f"  adjoint speed-up over finite differences: J_p {t_fd_p / t_jp:6.1f}x, J_a {t_fd_a / t_ja:6.1f}x")


if __name__ == "__main__":
    main()
