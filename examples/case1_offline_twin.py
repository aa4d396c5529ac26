"""Paper case 1 (§5.2): RT starting from an offline-calibrated M3 twin, against plain DDPG.

python examples/case1_offline_twin.py --episodes 60
"""

from __future__ import annotations

import argparse
from pathlib import Path

from _common import calibrate_offline_twin, summary

from sb3_twinning import RTDDPG
from sb3_twinning.common.baseline import baseline_timesteps, episode_length, make_ddpg_baseline
from sb3_twinning.common.defaults import N_BOOTSTRAP


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--episodes", type=int, default=60)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--calibration-iterations", type=int, default=10000)
    parser.add_argument("--out", type=Path, default=Path("out/case1"))
    args = parser.parse_args()
    twin_file = calibrate_offline_twin(args.out / "twin_M3.json", args.calibration_iterations)

    rt = RTDDPG("FWMAV-v0", twin_start=twin_file, seed=args.seed, device="cpu")
    rt.learn(args.episodes * episode_length(rt))  # N_ep · N_c
    summary("RT (offline twin)", rt)
    print(f"  live policy at the end: {rt.policy.live}")
    ddpg = make_ddpg_baseline("FWMAV-v0", seed=args.seed, device="cpu")
    ddpg.learn(baseline_timesteps(args.episodes, episode_length(ddpg), N_BOOTSTRAP))
    summary("DDPG", ddpg)


if __name__ == "__main__":
    main()
