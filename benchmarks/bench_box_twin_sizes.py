"""The generic polynomial twin at any size: build time cold and warm, gradient time per twin step, torch.

Run: ``python benchmarks/bench_box_twin_sizes.py`` (``--sizes 3x1 10x2 17x6``). For Box envs of (d, m)
observation/action dimensions and the default twin of an env without one (degree 2, J_p on 10-step windows,
the fitted polynomial reward, H = 50 from 5 recorded starts), it prints:

- **build**: construction + first fit (one J_p iteration on 5 recorded episodes of 50 steps) + first
  model-based gradient (J_a of a 64-64 ReLU actor), each in a fresh process: *cold* with an empty kernel
  cache (``SB3_TWINNING_CACHE_DIR`` a new folder: numba compiles), *warm* with the cache of the cold run;
  the import of the package is timed apart;
- **per twin step**: the median time of one J_p gradient divided by its RK4 steps, and of one J_a gradient
  divided by its steps, and both divided by features × state dimension (flat: the cost is linear in it);
- **torch**: the median time of the same J_a gradient by torch autograd through the same discrete rollout,
  and the ratio.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time


def episodes(d: int, m: int, n: int = 5, steps: int = 50, seed: int = 0):
    """Recorded episodes of a stable linear system x' = 0.95 x + 0.1 B a under random actions, r = −‖x‖².

    :param d: state dimension.
    :param m: action dimension.
    :param n: episodes.
    :param steps: steps per episode.
    :param seed: seed.
    """
    import numpy as np

    from sb3_twinning.common.trajectories import Trajectories

    rng = np.random.default_rng(seed)
    b = rng.normal(0, 1, (d, m)) / np.sqrt(m)
    x = np.zeros((n, steps + 1, d))
    x[:, 0] = rng.uniform(-0.5, 0.5, (n, d))
    a = rng.uniform(-1, 1, (n, steps, m))
    for k in range(steps):
        x[:, k + 1] = 0.95 * x[:, k] + 0.1 * a[:, k] @ b.T
    return Trajectories(x, a, -np.sum(x[:, 1:] ** 2, axis=2))


PROBE = r"""
import json, sys, time
t0 = time.perf_counter()
import numpy as np
from gymnasium import spaces
from sb3_twinning.common.twin_policies import SquashedMLP
from sb3_twinning.twins.box import box_twin
t_import = time.perf_counter() - t0
sys.path.insert(0, sys.argv[3])
from bench_box_twin_sizes import episodes
d, m = int(sys.argv[1]), int(sys.argv[2])
rng = np.random.default_rng(0)
data = episodes(d, m)
sizes = (d, 64, 64, m)
policy = SquashedMLP(sizes, "ReLU", rng.normal(0, 0.1, SquashedMLP.n_params(sizes)), -np.ones(m), np.ones(m))
t1 = time.perf_counter()
twin = box_twin(spaces.Box(-1.0, 1.0, (d,)), spaces.Box(-1.0, 1.0, (m,)), dt=0.05, horizon=50, fit_window=10)
twin.fit(data, 1)
twin.policy_gradient(policy)
print(json.dumps({"import": t_import, "build": time.perf_counter() - t1}))
"""


def probe(d: int, m: int, cache: str) -> dict[str, float]:
    """Import and build times of one fresh process with the kernel cache ``cache``."""
    env = dict(os.environ, SB3_TWINNING_CACHE_DIR=cache)
    here = os.path.dirname(os.path.abspath(__file__))
    command = [sys.executable, "-c", PROBE, str(d), str(m), here]
    out = subprocess.run(command, env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def median_seconds(fn, repeats: int) -> float:
    fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def torch_cost(twin, policy, params, starts):
    """J_a of the same discrete rollout (RK4, end-of-step reporting, the fitted reward), in torch."""
    import numpy as np
    import torch as th

    from sb3_twinning.common.envs.toy import torch_policy

    d, m = twin.state_dim, twin.action_dim
    c = th.as_tensor(twin.system_constants)
    weights = th.as_tensor(twin.get_weights()).reshape(d, -1)
    exps = th.as_tensor(np.array(twin.model.monomials), dtype=th.float64)
    model = twin._reward_model
    rp = th.as_tensor(twin.reward.params)
    r_exps = th.as_tensor(model.exponents, dtype=th.float64)
    n_r = len(model.exponents)

    def rhs(s, a):
        z = th.cat([s * c[:d], a * c[d : d + m]], dim=1)
        return (th.prod(z[:, None, :] ** exps[None], dim=2) @ weights.T) * c[d + m :]

    def reward(y, a, y1):
        z = th.cat([y / rp[n_r : n_r + d], a / rp[n_r + d : n_r + d + m], y1 / rp[n_r + d + m :]], dim=1)
        return th.prod(z[:, None, :] ** r_exps[None], dim=2) @ rp[:n_r]

    s = th.as_tensor(starts)
    h = twin.dt / twin.substeps
    cost = th.zeros((), dtype=th.float64)
    for _ in range(twin.horizon):
        a = torch_policy(policy, params, s)
        before = s
        for _ in range(twin.substeps):
            k1 = rhs(s, a)
            k2 = rhs(s + 0.5 * h * k1, a)
            k3 = rhs(s + 0.5 * h * k2, a)
            k4 = rhs(s + h * k3, a)
            s = s + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        cost = cost - reward(before, a, s).mean()
    return cost


def gradients(d: int, m: int) -> dict[str, float]:
    """Per-step gradient times of one size, and torch autograd's J_a (warm kernels, this process)."""
    import numpy as np
    import torch as th
    from gymnasium import spaces

    from sb3_twinning.common.twin_policies import SquashedMLP
    from sb3_twinning.twins.box import box_twin

    th.set_num_threads(1)
    rng = np.random.default_rng(0)
    data = episodes(d, m)
    twin = box_twin(
        spaces.Box(-1.0, 1.0, (d,)), spaces.Box(-1.0, 1.0, (m,)), dt=0.05, horizon=50, fit_window=10
    )
    twin.fit(data, 1)
    sizes = (d, 64, 64, m)
    policy = SquashedMLP(
        sizes, "ReLU", rng.normal(0, 0.1, SquashedMLP.n_params(sizes)), -np.ones(m), np.ones(m)
    )
    t_jp = median_seconds(lambda: twin.assimilation_gradient(data), 10)
    t_ja = median_seconds(lambda: twin.policy_gradient(policy), 10)

    def autograd():
        params = th.as_tensor(policy.params).requires_grad_(True)
        torch_cost(twin, policy, params, twin._recorded_starts).backward()
        return params.grad

    cost, grad = twin.policy_gradient(policy)
    if grad is None:
        raise RuntimeError(f"the twin's J_a diverges at ({d}, {m}): no gradient to time")
    difference = float(np.max(np.abs(autograd().numpy() - grad)) / np.max(np.abs(grad)))
    t_torch = median_seconds(autograd, 3)
    jp_steps = data.actions.shape[0] * data.actions.shape[1]
    ja_steps = len(twin._recorded_starts) * twin.horizon
    size = twin.model.n_features * d
    return {
        "features": twin.model.n_features,
        "jp_us_per_step": 1e6 * t_jp / jp_steps,
        "ja_us_per_step": 1e6 * t_ja / ja_steps,
        "jp_ns_per_step_per_feature_dim": 1e9 * t_jp / jp_steps / size,
        "ja_ms": 1e3 * t_ja,
        "torch_ja_ms": 1e3 * t_torch,
        "torch_ratio": t_torch / t_ja,
        "torch_gradient_difference": difference,
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--sizes", nargs="+", default=["3x1", "10x2", "17x6"], help="d x m")
    args = parser.parse_args()
    rows = []
    for text in args.sizes:
        d, m = (int(v) for v in text.split("x"))
        with tempfile.TemporaryDirectory() as cache:
            cold = probe(d, m, cache)
            warm = probe(d, m, cache)
        rows.append({"d": d, "m": m, "cold": cold, "warm": warm, **gradients(d, m)})
        r = rows[-1]
        print(
            f"({d}, {m}) {r['features']} features: build cold {r['cold']['build']:.1f} s (+ import "
            f"{r['cold']['import']:.1f} s), warm {r['warm']['build']:.2f} s (+ import {r['warm']['import']:.1f} s); "
            f"J_p {r['jp_us_per_step']:.2f} µs / step ({r['jp_ns_per_step_per_feature_dim']:.2f} ns per step per "
            f"feature × d), J_a {r['ja_us_per_step']:.2f} µs / step; J_a gradient {r['ja_ms']:.2f} ms vs torch "
            f"autograd {r['torch_ja_ms']:.1f} ms: {r['torch_ratio']:.0f}× (gradients agree to "
            f"{r['torch_gradient_difference']:.1e})",
            flush=True,
        )
    print(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
