"""Quickstart: train the flapping-wing drone with reinforcement twinning and watch it in TensorBoard.

    python examples/quickstart.py --episodes 60
    tensorboard --logdir runs/quickstart

``RTDDPG("FWMAV-v0")`` is the paper's algorithm with Table 1 settings (250 episodes by default) and an
M3 digital twin learnt online from scratch (paper case 2).
"""

from __future__ import annotations

import argparse

import numpy as np

from sb3_twinning import RTDDPG


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--episodes", type=int, default=60, help="real episodes of 30 flapping cycles")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--logdir", default="runs/quickstart")
    args = parser.parse_args()

    model = RTDDPG("FWMAV-v0", seed=args.seed, tensorboard_log=args.logdir, device="cpu")
    config = model.env.get_attr("config")[0]  # the drone's FWMAVConfig
    model.learn(total_timesteps=args.episodes * config.n_cycles, progress_bar=True)
    returns = np.array(model.env.envs[0].get_episode_rewards())
    print(
        f"episode return: first {returns[0]:.2f}, best {returns.max():.2f}, last-10 mean {returns[-10:].mean():.2f}"
    )
    print(f"live policy at the end: {model.policy.live}")

    env = model.env.envs[0].unwrapped
    obs, _ = env.reset()
    for _ in range(config.n_cycles):
        action, _ = model.predict(obs, deterministic=True)
        obs, *_ = env.step(action)
    x, z, theta = obs[3], obs[4] + 1.0, np.degrees(obs[5])
    print(
        f"trained flight after {config.episode_duration:.1f} s: x = {x:+.3f} m, z = {z:.3f} m (target 1 m), θ = {theta:+.1f}°"
    )
    print(f"TensorBoard: tensorboard --logdir {args.logdir}")


if __name__ == "__main__":
    main()
