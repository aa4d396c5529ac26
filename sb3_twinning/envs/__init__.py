"""Environments: ``FWMAV-v0``, the flapping-wing drone of the paper (:mod:`sb3_twinning.envs.fwmav`)."""
