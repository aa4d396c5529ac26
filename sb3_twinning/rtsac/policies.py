"""The policy of RTSAC: :class:`~sb3_twinning.rt.policies.RTSACPolicy` (two SAC actors, one live)."""

from sb3_twinning.rt.policies import RTSACPolicy

#: SB3's habitual policy name: ``RTSAC("MlpPolicy", env)`` builds an :class:`RTSACPolicy`.
MlpPolicy = RTSACPolicy

__all__ = ["MlpPolicy", "RTSACPolicy"]
