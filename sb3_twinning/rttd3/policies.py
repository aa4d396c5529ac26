"""The policy of RTTD3: :class:`~sb3_twinning.rt.policies.RTPolicy` (shared with RTDDPG), re-exported."""

from sb3_twinning.rt.policies import MlpPolicy, RTPolicy

__all__ = ["MlpPolicy", "RTPolicy"]
