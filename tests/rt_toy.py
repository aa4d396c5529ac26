"""Test helpers on the shipped toy env and twin (``sb3_twinning.common.envs.toy``)."""

from __future__ import annotations

import math

import numpy as np
import torch as th

from sb3_twinning.common.conversion import TwinPolicy
from sb3_twinning.common.envs.toy import N_STEPS, ToyLinearEnv, ToyTwin, toy_bootstrap
from sb3_twinning.common.trajectories import Trajectories
from sb3_twinning.common.twin import OptimizationReport

__all__ = ["N_STEPS", "DivergentTwin", "ToyLinearEnv", "ToyTwin", "make_toy_rt", "toy_bootstrap"]


class DivergentTwin(ToyTwin):
    """A twin whose fit always diverges (and scribbles NaN weights) and whose costs are non-finite."""

    def fit(self, data: Trajectories, n_iter: int) -> OptimizationReport:
        self.calls.append("fit")
        self._w = th.full((6,), math.nan, dtype=th.float64)
        return OptimizationReport(np.array([math.inf]), n_iter, True)

    def policy_cost(self, policy: TwinPolicy) -> float:
        self.calls.append("policy_cost")
        return math.inf

    def optimize_policy(self, policy: TwinPolicy, n_iter: int) -> tuple[TwinPolicy, OptimizationReport]:
        self.calls.append("optimize_policy")
        return policy.with_params(np.full(policy.params.shape, math.nan)), OptimizationReport(
            np.array([math.inf]), 0, True
        )


def make_toy_rt(seed: int = 0, algorithm=None, **kwargs):
    """An RT algorithm (default RTDDPG; e.g. ``algorithm=RTTD3``) on the toy env and twin with small, fast
    settings (its default number of critics)."""
    from sb3_twinning import RTDDPG

    algorithm = RTDDPG if algorithm is None else algorithm
    settings = dict(
        twin=ToyTwin(),
        bootstrap_actions=toy_bootstrap,
        n_bootstrap_episodes=2,
        assimilation_size=3,
        n_twin_iterations=5,
        n_mb_iterations=5,
        gradient_steps=5,
        batch_size=16,
        seed=seed,
        device="cpu",
        policy_kwargs=dict(net_arch=dict(pi=[], qf=[32, 32]), n_critics=algorithm.default_n_critics),
    )
    settings.update(kwargs)
    policy = settings.pop("policy", "RTPolicy")
    env = settings.pop("env", None)
    return algorithm(policy, ToyLinearEnv() if env is None else env, **settings)
