"""RT versus plain DDPG on a few seeds (paper case 1: offline-calibrated twin), with a reward plot.

    python examples/rt_vs_ddpg.py --seeds 3 --episodes 60 --out out/rt_vs_ddpg.png

Both methods see the same 5 GP bootstrap episodes; DDPG is ``make_ddpg_baseline`` (same actor, critic
and DDPG settings as RTDDPG's model-free branch).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from sb3_twinning import RTDDPG  # noqa: E402
from sb3_twinning.common.baseline import (  # noqa: E402
    baseline_timesteps,
    episode_length,
    make_ddpg_baseline,
)
from sb3_twinning.common.defaults import N_BOOTSTRAP  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--episodes", type=int, default=60)
    parser.add_argument("--out", type=Path, default=Path("out/rt_vs_ddpg.png"))
    args = parser.parse_args()

    curves: dict[str, list[np.ndarray]] = {"RT": [], "DDPG": []}
    for seed in range(args.seeds):
        print(f"seed {seed}: RT", flush=True)
        rt = RTDDPG("FWMAV-v0", twin_start="offline", seed=seed, device="cpu")
        rt.learn(args.episodes * episode_length(rt), progress_bar=True)  # N_ep · N_c
        curves["RT"].append(np.array(rt.env.envs[0].get_episode_rewards())[: args.episodes])
        print(f"seed {seed}: DDPG", flush=True)
        ddpg = make_ddpg_baseline("FWMAV-v0", seed=seed, device="cpu")
        ddpg.learn(baseline_timesteps(args.episodes, episode_length(ddpg), N_BOOTSTRAP), progress_bar=True)
        curves["DDPG"].append(np.array(ddpg.env.envs[0].get_episode_rewards())[: args.episodes])
        print(
            f"seed {seed}: RT last-10 {curves['RT'][-1][-10:].mean():.2f}, DDPG last-10 {curves['DDPG'][-1][-10:].mean():.2f}"
        )

    fig, ax = plt.subplots(figsize=(7, 4))
    for name, runs in curves.items():
        data = np.array(runs)
        mean, std = data.mean(axis=0), data.std(axis=0)
        episodes = np.arange(1, data.shape[1] + 1)
        ax.plot(episodes, mean, label=f"{name} (mean of {len(runs)} seeds)")
        ax.fill_between(episodes, mean - std, mean + std, alpha=0.2)
    ax.set(xlabel="episode", ylabel="episode return", title="FWMAV-v0: RT vs DDPG (offline twin)")
    ax.grid(alpha=0.3)
    ax.legend()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=120, bbox_inches="tight")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
