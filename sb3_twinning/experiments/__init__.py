"""sb3_twinning.experiments."""
