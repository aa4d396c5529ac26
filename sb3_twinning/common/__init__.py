"""The drone-free core of reinforcement twinning that every RT algorithm shares (paper §3).

- :mod:`~sb3_twinning.common.twin`: the :class:`DigitalTwin` interface and the eq.-(6) policy;
  :mod:`~sb3_twinning.common.trajectories`: the recorded-episode batch;
  :mod:`~sb3_twinning.common.twin_start`: which twin, and what its weights start from;
- :mod:`~sb3_twinning.common.assimilation_buffer` (D_A, eq. 7), :mod:`~sb3_twinning.common.referee`
  (§3.4), :mod:`~sb3_twinning.common.adam` (both twin loops), :mod:`~sb3_twinning.common.reward`
  (eqs. 2–3), :mod:`~sb3_twinning.common.gp_actions` (bootstrap actions, §5.1);
- :mod:`~sb3_twinning.common.episode`, :mod:`~sb3_twinning.common.rt_model` (the view the callbacks use),
  :mod:`~sb3_twinning.common.defaults` (Table 1), :mod:`~sb3_twinning.common.baseline` (plain DDPG);
- :mod:`sb3_twinning.common.envs`: a toy env and its exact twin, the template for a new environment.
"""

from sb3_twinning.common.assimilation_buffer import AssimilationBuffer
from sb3_twinning.common.referee import Referee, RefereeConfig, RefereeDecision
from sb3_twinning.common.trajectories import Trajectories
from sb3_twinning.common.twin import DigitalTwin, OptimizationReport
from sb3_twinning.common.twin_policies import LinearTanhPolicy, SquashedMLP, TwinPolicy

__all__ = [
    "AssimilationBuffer",
    "DigitalTwin",
    "LinearTanhPolicy",
    "OptimizationReport",
    "Referee",
    "RefereeConfig",
    "RefereeDecision",
    "SquashedMLP",
    "Trajectories",
    "TwinPolicy",
]
