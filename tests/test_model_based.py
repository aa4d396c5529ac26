"""The model-based branch's objectives: start states, horizon, discount and a terminal value in the twin's
J_a and its adjoint gradient (against finite differences), the critic's terminal value, the options."""

from __future__ import annotations

import numpy as np
import pytest
from rt_toy import N_STEPS, ToyTwin
from test_generic_kernels import central, twin_of

from sb3_twinning.common.defaults import GENERIC_MODEL_BASED
from sb3_twinning.common.trajectories import Trajectories
from sb3_twinning.common.twin import OptimizationReport, PolicyObjective
from sb3_twinning.common.twin_policies import SquashedMLP


class QuadraticValue:
    """V(e; w) = −‖e − 0.1‖² + 0.01 Σ w (depends on the policy's parameters too), with exact gradients."""

    def __call__(self, e, params, weights):
        values = -np.sum((e - 0.1) ** 2, axis=1) + 0.01 * np.sum(params)
        de = weights[:, None] * (-2.0 * (e - 0.1))
        dparams = np.full(params.shape, 0.01 * np.sum(weights))
        return values, de, dparams


def fitted_twin(d: int = 3, m: int = 1):
    twin = twin_of(d, m, fit_window=3)
    rng = np.random.default_rng(5)
    data = Trajectories(
        rng.uniform(-0.5, 0.5, (2, 7, d)), rng.uniform(-1, 1, (2, 6, m)), rng.normal(size=(2, 6))
    )
    twin._observe_data(data)
    twin.warm_start_pending = False
    sizes = (d, 6, m)
    policy = SquashedMLP(
        sizes, "Tanh", rng.normal(0, 0.3, SquashedMLP.n_params(sizes)), -np.ones(m), np.ones(m)
    )
    return twin, policy, rng


@pytest.mark.parametrize("terminal", [None, QuadraticValue()])
def test_the_objective_gradient_matches_finite_differences(terminal):
    twin, policy, rng = fitted_twin()
    objective = PolicyObjective(
        starts=rng.uniform(-0.4, 0.4, (4, 3)), horizon=4, discount=0.9, terminal=terminal
    )
    cost, grad = twin.objective_gradient(policy, objective)
    assert np.isfinite(cost) and grad.shape == policy.params.shape
    fd = central(lambda p: twin.objective_cost(policy.with_params(p), objective), policy.params)
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-8)


def test_the_default_objective_is_the_papers_j_a():
    twin, policy, _ = fitted_twin()
    np.testing.assert_array_equal(
        twin.objective_gradient(policy, PolicyObjective())[1], twin.policy_gradient(policy)[1]
    )
    assert twin.objective_cost(policy, PolicyObjective()) == twin.policy_cost(policy)


def test_the_terminal_value_counts_once_per_episode_that_reached_the_horizon():
    twin, policy, rng = fitted_twin()
    starts = rng.uniform(-0.4, 0.4, (3, 3))
    plain = twin.objective_cost(policy, PolicyObjective(starts=starts, horizon=5, discount=0.5))
    with_value = twin.objective_cost(
        policy, PolicyObjective(starts=starts, horizon=5, discount=0.5, terminal=QuadraticValue())
    )
    ends = twin._forward_mlp(policy, False, twin._objective_starts(PolicyObjective(starts=starts)), 5, 0.5)[
        1
    ][2][:, 5]
    expected = -np.mean(0.5**5 * QuadraticValue()(ends, policy.params, np.ones(3))[0])
    assert with_value - plain == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("discount", 1.5, "discount must be in"),
        ("horizon", 0, "horizon must be"),
        ("starts", np.zeros((0, 3)), "starts"),
    ],
)
def test_a_bad_objective_is_refused(field, value, message):
    with pytest.raises(ValueError, match=message):
        PolicyObjective(**{field: value})


class OverfitTwin(ToyTwin):
    """A twin on which the model-based actor looks good only where it was optimised: its J_a from the twin's
    own start state (what the paper's update optimises) is 1, from any other start states 100; the model-free
    actor's is 10 everywhere. Held-out evidence shows the model-based actor worse, the paper's evidence better.
    """

    supports_objectives = True

    def __init__(self) -> None:
        super().__init__()
        self.model_based_params: np.ndarray | None = None

    def _is_model_based(self, policy) -> bool:
        mb = self.model_based_params  # the live actor holds it in float32
        return mb is not None and np.allclose(policy.params, mb, rtol=0, atol=1e-6)

    def optimize_policy(self, policy, n_iter):
        updated = policy.with_params(policy.params + 0.01)
        self.model_based_params = updated.params.copy()
        return updated, OptimizationReport(np.array([1.0]))

    def policy_cost(self, policy) -> float:
        return 1.0 if self._is_model_based(policy) else 10.0

    def observation_states(self, observations):
        return np.asarray(observations, dtype=np.float64)

    def objective_cost(self, policy, objective) -> float:
        assert objective.starts is not None  # the referee's held-out start states
        return 100.0 if self._is_model_based(policy) else 10.0


@pytest.mark.parametrize(("referee_starts", "locks"), [("twin", True), ("replay", False)])
def test_the_clone_is_judged_on_start_states_the_model_based_actor_was_not_optimised_on(
    referee_starts, locks
):
    from rt_toy import make_toy_rt

    from sb3_twinning.common.policy_types import MODEL_BASED, MODEL_FREE

    model = make_toy_rt(twin=OverfitTwin(), model_based={"referee_starts": referee_starts})
    sources = []
    clone = model.policy.clone
    model.policy.clone = lambda source: (sources.append(source), clone(source=source))[1]
    model.learn(12 * N_STEPS)
    assert (MODEL_BASED in sources) is locks  # the model-free actor overwritten by the model-based one
    if not locks:
        assert model.policy.live == MODEL_FREE


def test_the_generic_options_fall_back_to_the_papers_update_for_a_twin_without_objectives():
    """A user's own twin (no PolicyObjective) on an env without settings: the defaults' options need what it
    lacks, so it gets the paper's update; asking for an option explicitly is refused."""
    from box_envs import LinearBoxEnv
    from gymnasium.wrappers import TimeLimit

    from sb3_twinning import RTDDPG
    from sb3_twinning.common.model_based import ModelBasedConfig

    def build(**kwargs):
        return RTDDPG(TimeLimit(LinearBoxEnv(2, 1), 5), twin=ToyTwin(), seed=0, device="cpu", **kwargs)

    model = build()
    assert model.settings_source == "generic" and model.model_based == ModelBasedConfig()
    assert not ModelBasedConfig.of(GENERIC_MODEL_BASED).is_papers  # the generic default has options
    with pytest.raises(ValueError, match="needs a twin that optimises a PolicyObjective"):
        build(model_based={"starts": "replay"})


class GuardedTwin(ToyTwin):
    """A twin whose model-based update moves every weight by +0.01 and whose guard cost (any objective with
    start states) is ``sign`` Σ w_a: with sign +1 each update makes the policy worse over the guard's
    horizon, with −1 better. Records the horizons the guard asked for."""

    supports_objectives = True

    def __init__(self, sign: float) -> None:
        super().__init__()
        self.sign, self.horizons = sign, []

    def optimize_objective(self, policy, n_iter, objective):
        return policy.with_params(policy.params + 0.01), OptimizationReport(np.array([1.0, 0.5]))

    def observation_states(self, observations):
        return np.asarray(observations, dtype=np.float64)

    def objective_cost(self, policy, objective) -> float:
        self.horizons.append(objective.horizon)
        return self.sign * float(np.sum(policy.params))


@pytest.mark.parametrize(("sign", "kept"), [(1.0, False), (-1.0, True)])
def test_the_guard_keeps_an_update_only_if_the_twin_cost_over_a_whole_episode_does_not_rise(sign, kept):
    from rt_toy import make_toy_rt

    from sb3_twinning.common.policy_types import MODEL_BASED

    twin = GuardedTwin(sign)
    model = make_toy_rt(twin=twin, model_based={"starts": "replay", "n_starts": 4, "guard": True})
    before = model.policy.get_twin_policy(MODEL_BASED).params.copy()
    model.learn(4 * N_STEPS)
    after = model.policy.get_twin_policy(MODEL_BASED).params
    assert twin.horizons and set(twin.horizons) == {N_STEPS}  # the real episode's length
    assert np.allclose(after, before, atol=1e-6) is not kept
    if kept:  # two updates after the two bootstrap episodes' assimilation
        np.testing.assert_allclose(after, before + 0.01 * len(twin.horizons) / 2, atol=1e-5)


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"starts": "buffer"}, "model_based.starts must be one of"),
        ({"n_starts": 0}, "model_based.n_starts must be an integer >= 1, got 0"),
        ({"horizon": 2.5}, "model_based.horizon must be an integer >= 1 or None, got 2.5"),
        ({"guard": "yes"}, "model_based.guard must be true or false, got 'yes'"),
        ({"guard_horizon": 0}, "model_based.guard_horizon must be an integer >= 1 or None, got 0"),
        ({"discount": 1.5}, "model_based.discount must be in"),
        ({"gaurd": True}, "model_based has no option \\['gaurd'\\]"),
    ],
)
def test_a_bad_model_based_option_is_refused(fields, message):
    from sb3_twinning.common.model_based import ModelBasedConfig

    with pytest.raises(ValueError, match=message):
        ModelBasedConfig.of(fields)
