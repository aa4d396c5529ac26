"""Model-based policy update callback: Algorithm 1 steps 5–6 after each real episode (``on_rollout_end``).

Runs after the twin assimilation: the model-based actor π_mb is rolled out in the twin and updated with
n_mb ADAM iterations on the adjoint gradient of J_a (eqs. 13–14), or of the objective the algorithm's
model-based options make (:mod:`sb3_twinning.common.model_based`: start states from the replay buffer, the
critic's terminal value). Paused while the referee's RVET fail is
active (§3.4), after a failed twin fit of this episode (``pending.assimilation``) and while D_A is empty; a
model-based policy whose twin cost is non-finite is reset to the model-free weights by the referee
(mechanism 0), so that the fail can clear and the pause end. A result with non-finite weights or a diverged
report is discarded, so the actor's weights are never corrupted. A pause that lasts
(:class:`~sb3_twinning.common.health.ModelBasedHealth`) gives one ``RuntimeWarning`` naming the reason.
Logs ``twin/mb_cost`` (J_a after the update), ``twin/mb_paused``, ``twin/mb_rejected``,
``rt/mb_paused_streak`` and ``rt/degraded``.
"""

from __future__ import annotations

import warnings

import numpy as np

from sb3_twinning.callbacks.base import RTStepCallback
from sb3_twinning.common.policy_types import MODEL_BASED


class ModelBasedUpdateCallback(RTStepCallback):
    """Steps 5–6 of Algorithm 1 for an RT model (:class:`~sb3_twinning.common.rt_model.RTModel`).

    :param verbose: SB3 verbosity.
    """

    def _pause_reason(self) -> str | None:
        """Why the update does not run this episode, or None."""
        model, pending = self.rt, self.pending
        if len(model.assimilation_buffer) == 0:
            return "the assimilation buffer is empty: no finite real episode has been recorded"
        if pending is not None and pending.twin_failed:
            return "the twin fit diverged"
        if model.referee.rvet_fail:
            return (
                "the referee's RVET fail is active: the twin's predictions do not follow the real costs, or its "
                "policy episodes diverge"
            )
        return None

    def _on_rollout_end(self) -> None:
        pending, model = self.pending, self.rt
        if pending is None:
            return
        reason = self._pause_reason()
        message = model.mb_health.update(reason)
        if message is not None:
            warnings.warn(message, RuntimeWarning, stacklevel=2)
        self.logger.record("twin/mb_paused", float(reason is not None))
        self.logger.record("rt/mb_paused_streak", model.mb_health.paused_streak)
        self.logger.record("rt/degraded", float(model.mb_health.degraded))
        if reason is not None or model.n_mb_iterations == 0:
            return
        policy = model.policy.get_twin_policy(MODEL_BASED)
        objective = model.model_based_objective("update")  # None: the paper's J_a (eqs. 13-14)
        if objective is None:
            updated, report = model.twin.optimize_policy(policy, model.n_mb_iterations)
        else:
            updated, report = model.twin.optimize_objective(policy, model.n_mb_iterations, objective)
        accepted = not report.diverged and bool(np.all(np.isfinite(updated.params)))
        if accepted:
            model.policy.set_twin_policy(MODEL_BASED, updated)
        self.logger.record("twin/mb_rejected", float(not accepted))
        cost = float(report.costs[-1]) if len(report.costs) else float("inf")
        self.logger.record("twin/mb_cost", cost if accepted and np.isfinite(cost) else float("inf"))
