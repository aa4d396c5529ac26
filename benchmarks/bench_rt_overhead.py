"""RT's own cost: wall time per env step of RTDDPG, RTTD3 and RTSAC against their model-free algorithm with
the *same* settings (networks, batch, learning rate, update schedule, GP bootstrap), side by side in one run.

Run: ``python benchmarks/bench_rt_overhead.py --env MountainCarContinuous-v0 --algos rtsac --seeds 2
--learned-steps 6000 --out out/bench_rt_overhead.json``.

The suite (``reproduce suite``) reports RT's time per env step against rl-zoo3's tuned peer, whose networks
and schedule are the zoo's (e.g. SAC on MountainCarContinuous-v0: two 64 × 64 critics, a batch of 512), so
its ratio mixes RT's own work (twin assimilation, the model-based update, the referee's twin rollouts) with
the difference of the settings. Here the peer is :func:`~sb3_twinning.common.baseline.make_baseline` of
the SB3 algorithm with every setting of RT's model-free branch copied from the built RT model, so the
ratio is RT's overhead alone.

Per seed, RT and its peer run one after the other in this process (the order alternates with the seed);
the clock starts at the first env step after the GP bootstrap (RT's bootstrap runs inside ``learn``, the
peer's before it) and stops at the end of ``learn``: seconds per learned env step, their median over the
seeds, and the ratio of the medians. Both use one torch thread (``--torch-threads``).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from stable_baselines3 import DDPG, SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

import sb3_twinning  # noqa: F401
from sb3_twinning import RTDDPG, RTSAC, RTTD3
from sb3_twinning.common.baseline import make_baseline

#: RT algorithm, its model-free SB3 algorithm, by the name ``--algos`` takes.
PAIRS: dict[str, tuple[type[OffPolicyAlgorithm], type[OffPolicyAlgorithm]]] = {
    "rtddpg": (RTDDPG, DDPG),
    "rttd3": (RTTD3, TD3),
    "rtsac": (RTSAC, SAC),
}


class LearnedStepClock(BaseCallback):
    """Seconds and env steps from the first step after the GP bootstrap to the end of ``learn``."""

    def __init__(self) -> None:
        super().__init__()
        self.start: tuple[float, int] | None = None
        self.end: tuple[float, int] | None = None

    def _on_step(self) -> bool:
        if self.start is None and not getattr(self.model, "in_bootstrap", False):
            self.start = (time.perf_counter(), self.model.num_timesteps)
        return True

    def _on_training_end(self) -> None:
        self.end = (time.perf_counter(), self.model.num_timesteps)

    @property
    def seconds_per_step(self) -> float:
        if self.start is None or self.end is None or self.end[1] <= self.start[1]:
            raise RuntimeError("no learned env step was timed: raise --learned-steps")
        return (self.end[0] - self.start[0]) / (self.end[1] - self.start[1])


def model_free_settings(rt: OffPolicyAlgorithm) -> dict[str, Any]:
    """Every setting of the built RT model's model-free branch, as constructor arguments of its SB3 peer.

    :param rt: the RT model.
    """
    policy_kwargs = {
        "net_arch": {key: list(value) for key, value in rt.policy_kwargs["net_arch"].items()},
        "n_critics": rt.policy_kwargs.get("n_critics", 1),
    }
    settings: dict[str, Any] = {
        "learning_rate": rt.learning_rate,
        "buffer_size": rt.buffer_size,
        "learning_starts": rt.learning_starts,
        "batch_size": rt.batch_size,
        "tau": rt.tau,
        "gamma": rt.gamma,
        "train_freq": (rt.train_freq.frequency, rt.train_freq.unit.value),
        "gradient_steps": rt.gradient_steps,
        "policy_kwargs": policy_kwargs,
        "n_bootstrap_episodes": rt.n_bootstrap_episodes,
    }
    if isinstance(rt, SAC):
        settings.update(ent_coef=rt.ent_coef, target_entropy=rt.target_entropy)
    return settings


def timed_learn(model: BaseAlgorithm, steps: int) -> float:
    """Seconds per learned env step of ``model.learn(steps)``.

    :param model: the model (RT runs its bootstrap inside ``learn``).
    :param steps: env steps of ``learn``.
    """
    clock = LearnedStepClock()
    model.learn(steps, callback=clock)
    return clock.seconds_per_step


def run_pair(name: str, env_id: str, seed: int, learned_steps: int) -> dict[str, float]:
    """One seed of RT and its peer; seconds per learned env step of each.

    :param name: a key of :data:`PAIRS`.
    :param env_id: the env.
    :param seed: the seed of both.
    :param learned_steps: env steps after the bootstrap.
    """
    rt_class, peer_class = PAIRS[name]
    kwargs: dict[str, Any] = {"seed": seed, "device": "cpu"}
    rt = rt_class(env_id, **kwargs)
    settings = model_free_settings(rt)
    peer = make_baseline(peer_class, env_id, **kwargs, **settings)
    bootstrap_steps = int(peer.replay_buffer.size())  # the peer's bootstrap, the same GP episodes as RT's
    runs = {
        name: lambda: timed_learn(rt, bootstrap_steps + learned_steps),
        peer_class.__name__.lower(): lambda: timed_learn(peer, learned_steps),
    }
    order = list(runs) if seed % 2 == 0 else list(runs)[::-1]
    return {key: runs[key]() for key in order}


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--env", default="MountainCarContinuous-v0")
    parser.add_argument("--algos", default="rtsac", help=f"comma-separated, of {', '.join(PAIRS)}")
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--learned-steps", type=int, default=6000)
    parser.add_argument("--torch-threads", type=int, default=1)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    names = [name.strip() for name in args.algos.split(",")]
    unknown = [name for name in names if name not in PAIRS]
    if unknown:
        parser.error(f"unknown --algos {unknown}; allowed: {sorted(PAIRS)}")
    th.set_num_threads(args.torch_threads)
    results: dict[str, Any] = {"env": args.env, "learned_steps": args.learned_steps, "pairs": {}}
    for name in names:
        per_seed = [run_pair(name, args.env, seed, args.learned_steps) for seed in range(args.seeds)]
        medians = {key: float(np.median([run[key] for run in per_seed])) for key in per_seed[0]}
        peer = PAIRS[name][1].__name__.lower()
        ratio = medians[name] / medians[peer]
        results["pairs"][name] = {"per_seed": per_seed, "median_s_per_step": medians, "ratio": ratio}
        print(
            f"{args.env} {name}: {1e3 * medians[name]:.2f} ms per learned env step, {peer} with the same "
            f"settings {1e3 * medians[peer]:.2f} ms: {ratio:.2f}x (median of {args.seeds} seeds, "
            f"{args.learned_steps} steps after the bootstrap)"
        )
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
