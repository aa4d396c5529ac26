"""sb3_twinning.callbacks."""
