"""Which part of RT helps or limits it on Pendulum-v1: RT against its own two branches alone.

Run: ``python benchmarks/bench_pendulum_ablation.py --seeds 3 --steps 6000``. With the shipped Pendulum-v1
settings (``hyperparams/rtddpg.yml``) it trains, per seed and side by side:

- ``rt``: RTDDPG (both branches and the referee);
- ``model_free``: the same DDPG alone (``make_ddpg_baseline`` with RT's DDPG settings and the same 5 GP
  bootstrap episodes, one update per env step);
- ``model_based``: RTDDPG with ``mode="model_based"`` (the twin-optimised actor always live);

evaluating every 600 steps on the study's fixed deterministic episodes
(the study's protocol, :data:`sb3_twinning.experiments.comparison.PENDULUM`), and for ``rt`` counts the referee's switches and
RVET fails. Prints the seed-mean curves and the steps at which each first reaches −200.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.logger import Logger

from sb3_twinning import RTDDPG, make_ddpg_baseline
from sb3_twinning.experiments.comparison import PENDULUM, first_crossing
from sb3_twinning.experiments.episode_stats import RowCapture
from sb3_twinning.hyperparams import default_path
from sb3_twinning.hyperparams.reader import load_hyperparams

ENV_ID = "Pendulum-v1"
EVERY = 600
#: RT-only settings the model-free baseline does not take.
RT_ONLY = ("n_twin_iterations", "n_mb_iterations", "twin_kwargs", "assimilation_size", "n_bootstrap_episodes")


def build(method: str, seed: int, params: dict) -> tuple:
    """The model of ``method`` and, for RT, the capture of its referee rows.

    :param method: ``rt``, ``model_free`` or ``model_based``.
    :param seed: seed.
    :param params: the shipped RTDDPG Pendulum-v1 settings.
    """
    if method == "model_free":
        settings = {k: v for k, v in params.items() if k not in RT_ONLY}
        return make_ddpg_baseline(gym.make(ENV_ID), seed=seed, device="cpu", **settings), None
    mode = "model_based" if method == "model_based" else "rt"
    model = RTDDPG("RTPolicy", gym.make(ENV_ID), seed=seed, device="cpu", mode=mode, **params)
    capture = RowCapture()
    model.set_logger(Logger(folder=None, output_formats=[capture]))
    return model, capture


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--steps", type=int, default=6000)
    args = parser.parse_args()
    th.set_num_threads(1)
    params = load_hyperparams(default_path("rtddpg"), ENV_ID, 1)
    params.pop("n_timesteps")
    params.pop("policy")
    env = gym.make(ENV_ID)
    curves: dict[str, list[list[float]]] = {"rt": [], "model_free": [], "model_based": []}
    events = []
    for seed in range(args.seeds):
        for method in curves:
            model, capture = build(method, seed, params)
            curve = []
            while model.num_timesteps < args.steps:
                model.learn(EVERY, reset_num_timesteps=False)
                curve.append(PENDULUM.protocol.evaluate(model, env)[0])
            curves[method].append(curve)
            if capture is not None and method == "rt":
                rows = capture.rows
                events.append(
                    (
                        sum(r.get("rt/switch", 0) for r in rows),
                        sum(r.get("rt/rvet_fail", 0) for r in rows),
                        sum(r.get("rt/live_model_based", 0) for r in rows) / max(len(rows), 1),
                    )
                )
            print(f"seed {seed} {method:<12} " + " ".join(f"{v:6.0f}" for v in curve), flush=True)
    steps = np.arange(1, len(curves["rt"][0]) + 1) * EVERY
    print(f"\nsteps        {' '.join(f'{s:6d}' for s in steps)}")
    for method, runs in curves.items():
        mean = np.mean(runs, axis=0)
        print(
            f"{method:<12} {' '.join(f'{v:6.0f}' for v in mean)}   -200 first at {first_crossing(steps, mean, -200.0)}"
        )
    switches, fails, live = np.mean(events, axis=0)
    print(
        f"rt referee per run: {switches:.1f} switches, {fails:.1f} episodes in RVET fail, model-based live "
        f"{100 * live:.0f} % of the episodes"
    )


if __name__ == "__main__":
    main()
