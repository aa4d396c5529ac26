"""The policy of RTDDPG: :class:`~sb3_twinning.rt.policies.RTPolicy` (shared with RTTD3), re-exported."""

from sb3_twinning.rt.policies import MlpPolicy, RTPolicy

__all__ = ["MlpPolicy", "RTPolicy"]
