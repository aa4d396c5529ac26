"""Twin assimilation callback: Algorithm 1 steps 3–4 after each real episode (``on_rollout_end``).

Step 3 offers the finished episode to the assimilation buffer D_A (max-variance eq. 7 or min-error rule);
step 4 runs n_G ADAM iterations of the twin's closure weights w_p on D_A (adjoint gradient, eqs. 10–12).
A fit that diverges or leaves non-finite weights is undone (the twin's state before the fit is restored)
and flagged as a model failure for the referee. Every finite episode is offered to D_A, one that ended early
too (J_p uses the windows it has), except one whose env flagged a step ``info["diverged"]`` (its data stand
in for a lost state: not the system's). Writes ``pending.assimilation``
(:class:`~sb3_twinning.common.episode.AssimilationOutcome`); logs ``twin/assimilation_cost``,
``twin/buffer_changed``, ``twin/buffer_size``, ``twin/episode_length``, ``twin/episode_skipped``,
``twin/fit_rejected`` and ``twin/fit_diverged``.
"""

from __future__ import annotations

import numpy as np

from sb3_twinning.callbacks.base import RTStepCallback
from sb3_twinning.common.episode import AssimilationOutcome


class TwinAssimilationCallback(RTStepCallback):
    """Steps 3–4 of Algorithm 1 for an RT model (:class:`~sb3_twinning.common.rt_model.RTModel`).

    :param verbose: SB3 verbosity.
    """

    def _on_rollout_end(self) -> None:
        pending, model = self.pending, self.rt
        if pending is None or pending.record is None:
            return
        record, buffer, twin = pending.record, model.assimilation_buffer, model.twin
        offered = not record.diverged  # an early-ended episode too, but not stand-in data
        changed = buffer.add(record.trajectory, record.cost) if offered else False
        self.logger.record("twin/episode_length", record.trajectory.actions.shape[1])
        self.logger.record("twin/episode_skipped", float(not offered))
        self.logger.record("twin/buffer_changed", float(changed))
        self.logger.record("twin/buffer_size", len(buffer))
        if len(buffer) == 0:
            pending.assimilation = AssimilationOutcome(changed, fitted=False, fit_failed=False)
            return
        data = buffer.trajectories()
        before = twin.get_state()
        report = twin.fit(data, model.n_twin_iterations)
        failed = bool(report.diverged) or not np.all(np.isfinite(twin.get_weights()))
        if failed:
            twin.set_state(before)
        pending.assimilation = AssimilationOutcome(changed, fitted=True, fit_failed=failed)
        cost = float(report.costs[-1]) if len(report.costs) else twin.assimilation_cost(data)
        self.logger.record(
            "twin/assimilation_cost", cost if np.isfinite(cost) and not failed else float("inf")
        )
        self.logger.record("twin/fit_rejected", int(report.n_rejected))
        self.logger.record("twin/fit_diverged", float(failed))
