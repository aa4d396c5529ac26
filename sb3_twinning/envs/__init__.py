"""FWMAV-v0: the flapping-wing drone (paper §2, §4.1) as a gymnasium environment."""
