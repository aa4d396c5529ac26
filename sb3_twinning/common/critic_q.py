"""The mean critic value q(e, a; w_q) over DDPG's mini-batches, measured without changing the update.

A forward hook on the critic sees every pass; the critic-loss passes over the mini-batches are those with
gradients enabled (the target computation runs under ``no_grad``) on the replay buffer's actions, which need
no gradient (SAC's actor loss calls the critic on the actor's output, which does), so their mean is the
batch mean Q. DDPG and TD3 make their actor-loss pass through ``q1_forward``, which the hook never sees.
:class:`MeanQMonitor` is the one definition used by RTDDPG's ``rt/mean_q`` log and by the experiments'
per-episode records.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th


class MeanQMonitor:
    """Collects the mean Q of each critic-loss forward pass while attached to a critic.

    :param critic: the SB3 ``ContinuousCritic``.
    """

    def __init__(self, critic: th.nn.Module) -> None:
        self.values: list[float] = []
        self._handle = critic.register_forward_hook(self._record)

    def _record(self, _module: th.nn.Module, inputs: Any, outputs: tuple[th.Tensor, ...]) -> None:
        actions = inputs[1] if len(inputs) > 1 else None
        from_actor = isinstance(actions, th.Tensor) and actions.requires_grad  # SAC's actor loss
        if th.is_grad_enabled() and not from_actor:  # critic-loss passes, not the no-grad targets
            self.values.append(float(th.cat(outputs, dim=1).detach().mean()))

    def pop_mean(self) -> float:
        """Mean of the values collected since the last call (NaN if none), and forget them."""
        mean = float(np.mean(self.values)) if self.values else float("nan")
        self.values = []
        return mean

    def remove(self) -> None:
        """Detach the hook."""
        self._handle.remove()
