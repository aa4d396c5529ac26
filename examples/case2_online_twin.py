"""Paper case 2 (§5.3): online twinning from a near-zero twin — model-free, model-based, RT (two buffers).

python examples/case2_online_twin.py --episodes 60
"""

from __future__ import annotations

import argparse

from _common import summary

from sb3_twinning import RTDDPG
from sb3_twinning.common.baseline import baseline_timesteps, episode_length, make_ddpg_baseline
from sb3_twinning.common.defaults import N_BOOTSTRAP


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--episodes", type=int, default=60)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    ddpg = make_ddpg_baseline("FWMAV-v0", seed=args.seed, device="cpu")
    ddpg.learn(baseline_timesteps(args.episodes, episode_length(ddpg), N_BOOTSTRAP))
    summary("model-free (DDPG)", ddpg)
    runs = {
        "model-based only": {"mode": "model_based"},
        "RT max-variance": {"assimilation_strategy": "max_variance"},
        "RT min-error": {"assimilation_strategy": "min_error"},
    }
    for name, kwargs in runs.items():
        model = RTDDPG("FWMAV-v0", seed=args.seed, device="cpu", **kwargs)  # default: near-zero M3 twin
        model.learn(args.episodes * episode_length(model))  # N_ep · N_c
        summary(name, model)


if __name__ == "__main__":
    main()
