"""Drone-free environments shipped with the core: the toy linear env and its exact twin (the template)."""

from sb3_twinning.common.envs.toy import ToyLinearEnv, ToyTwin

__all__ = ["ToyLinearEnv", "ToyTwin"]
