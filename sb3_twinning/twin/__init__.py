"""Digital twins: the interface RT uses and the drone's NLTI polynomial surrogate (paper §3.3, §4.2)."""
