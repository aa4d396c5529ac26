"""sb3_twinning.rtddpg."""
