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
With the guard option (``ModelBasedConfig.guard``) an update is kept only if the twin's cost of a whole
episode from fresh replay-buffer states does not rise. Logs ``twin/mb_cost`` (the update's objective after
it; before it when the guard kept the old weights; inf for a rejected result), ``twin/mb_paused``,
``twin/mb_rejected`` (a diverged or non-finite result), ``twin/mb_guarded`` and ``twin/mb_guard_rise`` (the
guard's cost after − before), ``rt/mb_paused_streak`` and ``rt/degraded``.
"""

from __future__ import annotations

import warnings

import numpy as np

from sb3_twinning.callbacks.base import RTStepCallback
from sb3_twinning.common.policy_types import MODEL_BASED
from sb3_twinning.common.twin_policies import TwinPolicy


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
        self.logger.record("twin/mb_rejected", float(not accepted))
        cost = float(report.costs[-1]) if accepted and len(report.costs) else float("inf")
        if accepted and model.model_based.guard and not self._guard_keeps(policy, updated):
            accepted, cost = False, float(report.costs[0]) if len(report.costs) else float("inf")
        if accepted:
            model.policy.set_twin_policy(MODEL_BASED, updated)
        self.logger.record("twin/mb_cost", cost if np.isfinite(cost) else float("inf"))

    def _guard_keeps(self, policy: TwinPolicy, updated: TwinPolicy) -> bool:
        """Whether the twin's cost of a whole episode (the guard's objective) did not rise with the update.

        :param policy: the model-based actor before the update.
        :param updated: after it.
        """
        model = self.rt
        guard = model.model_based_objective("guard")
        before, after = model.twin.objective_cost(policy, guard), model.twin.objective_cost(updated, guard)
        rise = after - before
        self.logger.record("twin/mb_guard_rise", rise if np.isfinite(rise) else float("inf"))
        self.logger.record("twin/mb_guarded", float(not after <= before))
        return after <= before
