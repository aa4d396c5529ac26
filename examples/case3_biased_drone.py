"""Paper case 3 (§5.4): the drone differs from the one the twin was calibrated on (mass +33 %, cop +3 mm).

    python examples/case3_biased_drone.py --episodes 60

The twin is calibrated offline on the unbiased drone; RT must correct it online.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
from _common import calibrate_offline_twin, summary

import sb3_twinning  # noqa: F401
from sb3_twinning import RTDDPG
from sb3_twinning.common.baseline import episode_length


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--episodes", type=int, default=60)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--calibration-iterations", type=int, default=10000)
    parser.add_argument("--out", type=Path, default=Path("out/case3"))
    args = parser.parse_args()
    twin_file = calibrate_offline_twin(args.out / "twin_M3_unbiased.json", args.calibration_iterations)

    for name, bias in {"RT mass bias": {"mass_scale": 1.33}, "RT cop bias": {"cop_shift": 0.003}}.items():
        env = gym.make("FWMAV-v0", **bias)
        model = RTDDPG("RTPolicy", env, twin_start=twin_file, seed=args.seed, device="cpu")
        model.learn(args.episodes * episode_length(model))  # N_ep · N_c
        summary(name, model)


if __name__ == "__main__":
    main()
