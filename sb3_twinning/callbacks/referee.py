"""Referee callback: Algorithm 1 step 7 once both policies are updated, and the per-episode log row.

Runs at ``on_rollout_start`` (SB3 calls it after ``train()``, i.e. after step 2 of the previous episode) and
at ``on_training_end`` (after the last episode's ``train()``), when an episode is pending. It evaluates both
actors for one twin episode (J_a,live, J_a,idle, eq. 13), computes the idle actor's normalised update
dw_a = ‖w_after − w_before‖ / max(‖w_before‖, 1e-12) over the episode, feeds the referee
(:class:`~sb3_twinning.common.referee.Referee`), applies its switch, clone (from the policy with the lower
twin cost into the other) and model-based reset (model-free → model-based) through the
dual-actor policy (:class:`~sb3_twinning.common.rt_model.DualActorPolicy`), and writes SB3's log row of the
episode (``dump_logs``, step = ``num_timesteps`` at the episode's end) every ``log_interval`` episodes of
``learn``. In ``mode="model_based"`` it only evaluates and logs (the model-based actor stays live).

Tags: ``rt/live_model_based``, ``rt/switch``, ``rt/clone``, ``rt/clone_into_model_based``, ``rt/mb_reset``,
``rt/rvet`` (only when defined), ``rt/rvet_fail``, ``rt/twin_error`` (the trust test's ε, once defined),
``rt/untrusted``, ``rt/model_failure``, ``rt/real_cost``, ``rt/bootstrap``,
``rt/dw_idle``, ``rt/switch_count``, ``rt/clone_count``, ``rt/real_episode_invalid``,
``twin/predicted_cost`` (the twin's prediction of the real episode, RVET's pair of ``rt/real_cost``), ``twin/j_live``,
``twin/j_idle``, ``twin/j_model_free``, ``twin/j_model_based``.
"""

from __future__ import annotations

import numpy as np

from sb3_twinning.callbacks.base import RTStepCallback
from sb3_twinning.common.policy_types import MODEL_BASED, MODEL_FREE, POLICY_TYPES, counterpart
from sb3_twinning.common.twin import safe_objective_cost


def normalised_update(before: np.ndarray, after: np.ndarray) -> float:
    """dw_a = ‖w_after − w_before‖ / max(‖w_before‖, 1e-12) (referee mechanism 3).

    :param before: flat weights at the end of the real episode.
    :param after: flat weights after the episode's updates.
    """
    return float(np.linalg.norm(after - before) / max(float(np.linalg.norm(before)), 1e-12))


class RefereeCallback(RTStepCallback):
    """Step 7 of Algorithm 1 for an RT model (:class:`~sb3_twinning.common.rt_model.RTModel`).

    :param verbose: SB3 verbosity.
    """

    def _on_rollout_start(self) -> None:
        self._close_episode()

    def _on_training_end(self) -> None:
        self._close_episode()

    def _close_episode(self) -> None:
        pending, model = self.pending, self.rt
        if pending is None:
            return
        model.pending_episode = None
        policy, record, log = model.policy, pending.record, self.logger.record
        objective = model.model_based_objective("referee")  # None: the paper's J_a from the twin's starts
        costs = {
            w: safe_objective_cost(model.twin, policy.get_twin_policy(w), objective) for w in POLICY_TYPES
        }
        live, idle = policy.live, policy.idle
        real = None if record is None or record.bootstrap else record.cost
        log("rt/bootstrap", float(record is not None and record.bootstrap))
        log("rt/real_episode_invalid", float(record is None))  # non-finite data: not used anywhere
        if record is not None:
            log("rt/real_cost", record.cost)
        if pending.predicted_cost is not None:
            log("twin/predicted_cost", pending.predicted_cost)
        log("twin/j_model_free", costs[MODEL_FREE])
        log("twin/j_model_based", costs[MODEL_BASED])
        log("twin/j_live", costs[live])
        log("twin/j_idle", costs[idle])
        if model.mode == "rt":
            dw_idle = normalised_update(pending.weights_before[idle], policy.flat_weights(idle))
            decision = model.referee.step(
                live,
                real,
                costs[live],
                costs[idle],
                dw_idle,
                pending.twin_failed,
                predicted_cost=pending.predicted_cost,
            )
            if decision.reset_model_based:
                policy.clone(source=MODEL_FREE)
            if decision.live != live:
                policy.set_live(decision.live)
            if decision.cloned_into is not None:
                policy.clone(source=counterpart(decision.cloned_into))
            log("rt/dw_idle", dw_idle)
            log("rt/switch", float(decision.switched))
            log("rt/clone", float(decision.cloned_into is not None))
            log("rt/clone_into_model_based", float(decision.cloned_into == MODEL_BASED))
            log("rt/mb_reset", float(decision.reset_model_based))
            if decision.rvet is not None:
                log("rt/rvet", decision.rvet)
            log("rt/rvet_fail", float(decision.rvet_fail))
            if decision.twin_error is not None:
                log("rt/twin_error", decision.twin_error)
            log("rt/untrusted", float(decision.untrusted))
            log("rt/model_failure", float(decision.model_failure))
            log("rt/switch_count", decision.switch_count)
            log("rt/clone_count", decision.clone_count)
        log("rt/live_model_based", float(policy.live == MODEL_BASED))
        log("rt/episode", model.n_real_episodes)
        if model.log_interval is not None and model.n_real_episodes % model.log_interval == 0:
            model.dump_logs()
