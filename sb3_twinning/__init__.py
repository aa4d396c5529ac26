"""sb3-twinning: reinforcement twinning for Stable-Baselines3 and the flapping-wing drone FWMAV-v0."""

from gymnasium.envs.registration import register, registry

__version__ = "0.1.0"

if "FWMAV-v0" not in registry:
    register(id="FWMAV-v0", entry_point="sb3_twinning.envs.fwmav:FWMAVEnv")

from sb3_twinning.rtddpg import RTDDPG, RTPolicy  # noqa: E402

__all__ = ["RTDDPG", "RTPolicy", "__version__"]
