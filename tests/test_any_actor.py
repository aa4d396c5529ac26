"""RT with any SB3 squashed-MLP actor: conversion to and from the twin's SquashedMLP, refusals, RTPolicy with
hidden layers, and RT on the toy env/twin with an MLP actor."""

import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from rt_toy import N_STEPS, ToyTwin, make_toy_rt
from test_rtddpg import rt_rows, with_rows
from torch import nn

from sb3_twinning import RTPolicy
from sb3_twinning.common.conversion import actor_to_policy, policy_to_actor
from sb3_twinning.common.envs.toy import A_TRUE, B_TRUE, TARGET
from sb3_twinning.common.twin_policies import LinearTanhPolicy, SquashedMLP

OBS = spaces.Box(-np.inf, np.inf, shape=(4,), dtype=np.float32)
ACT = spaces.Box(np.array([0.5, -2.0], dtype=np.float32), np.array([1.5, 1.0], dtype=np.float32))
ACTIVATIONS = {
    "ReLU": nn.ReLU,
    "Tanh": nn.Tanh,
    "LeakyReLU": nn.LeakyReLU,
    "ELU": nn.ELU,
    "Identity": nn.Identity,
}


def make_policy(pi: list[int], activation: type[nn.Module] = nn.ReLU, seed: int = 0) -> RTPolicy:
    th.manual_seed(seed)
    return RTPolicy(
        OBS, ACT, lambda _: 1e-3, net_arch=dict(pi=pi, qf=[16]), activation_fn=activation, n_critics=1
    )


def sb3_action(policy: RTPolicy, e: np.ndarray) -> np.ndarray:
    """The physical action SB3 takes: the live actor's ``_predict`` output, unscaled to [a_min, a_max]."""
    with th.no_grad():
        scaled = policy._predict(th.as_tensor(e)).numpy()
    return policy.unscale_action(scaled)


@pytest.mark.parametrize("activation", sorted(ACTIVATIONS))
@pytest.mark.parametrize("pi", [[], [8], [8, 6]])
def test_actor_to_policy_is_the_sb3_actor(pi, activation):
    policy = make_policy(pi, ACTIVATIONS[activation])
    numpy_policy = actor_to_policy(policy.actor, ACT)
    if pi:
        assert isinstance(numpy_policy, SquashedMLP)
        assert numpy_policy.sizes == (4, *pi, 2) and numpy_policy.activation == activation
    else:
        assert isinstance(numpy_policy, LinearTanhPolicy)  # eq. (6): the twin's fast path
    e = np.random.default_rng(1).normal(scale=2.0, size=(50, 4)).astype(np.float32)
    np.testing.assert_allclose(numpy_policy(e.astype(np.float64)), sb3_action(policy, e), rtol=0, atol=1e-6)
    # the flat order is parameters_to_vector's, which is also flat_weights
    flat = nn.utils.parameters_to_vector(policy.actor.mu.parameters()).detach().numpy()
    np.testing.assert_array_equal(numpy_policy.params, flat.astype(np.float64))
    np.testing.assert_array_equal(policy.flat_weights("model_free"), numpy_policy.params)


@pytest.mark.parametrize("pi", [[], [8], [8, 6]])
def test_policy_to_actor_writes_in_place(pi):
    policy = make_policy(pi, nn.Tanh)
    actor = policy.actor
    parameters = list(actor.parameters())
    numpy_policy = actor_to_policy(actor, ACT)
    new = numpy_policy.with_params(np.random.default_rng(2).normal(size=numpy_policy.params.size))
    policy_to_actor(new, actor)
    assert all(a is b for a, b in zip(actor.parameters(), parameters, strict=True))  # same objects
    assert all(p is q for p, q in zip(actor.optimizer.param_groups[0]["params"], parameters, strict=True))
    np.testing.assert_allclose(actor_to_policy(actor, ACT).params, new.params, rtol=1e-6)
    e = np.random.default_rng(3).normal(size=(20, 4)).astype(np.float32)
    np.testing.assert_allclose(new(e.astype(np.float64)), sb3_action(policy, e), rtol=0, atol=1e-6)


def test_an_unsupported_activation_is_refused_at_construction():
    with pytest.raises(
        ValueError, match=r"hidden activations \['ELU', 'Identity', 'LeakyReLU', 'ReLU', 'Tanh'\]"
    ):
        make_policy([8], nn.SiLU)

    class MyReLU(nn.ReLU):
        """Same name as a supported class, another class: refused."""

    with pytest.raises(ValueError, match="MyReLU"):
        make_policy([8], MyReLU)
    make_policy([], nn.SiLU)  # no hidden layer: the activation is never used (eq. 6)


@pytest.mark.parametrize(
    ("module", "match"),
    [(nn.LeakyReLU(0.2), "negative_slope=0.01"), (nn.ELU(alpha=0.5), "alpha=1.0"), (nn.Tanh(), "one class")],
)
def test_actors_the_twin_cannot_represent_are_refused(module, match):
    policy = make_policy([8, 6], nn.LeakyReLU if isinstance(module, nn.LeakyReLU) else nn.ELU)
    policy.actor.mu[3] = module  # the second hidden activation
    with pytest.raises(ValueError, match=match):
        actor_to_policy(policy.actor, ACT)


def test_refused_writes_leave_the_actor_untouched():
    policy = make_policy([8], nn.ReLU)
    before = policy.flat_weights("model_free")
    good = actor_to_policy(policy.actor, ACT)
    wrong = [
        (good.with_params(np.full(good.params.size, np.nan)), "non-finite"),
        (
            SquashedMLP((4, 7, 2), "ReLU", np.zeros(SquashedMLP.n_params((4, 7, 2))), ACT.low, ACT.high),
            "layer shape",
        ),
        (SquashedMLP(good.sizes, "Tanh", good.params, ACT.low, ACT.high), "hidden activation is Tanh"),
        (LinearTanhPolicy(np.zeros((2, 4)), np.zeros(2), ACT.low, ACT.high), "layer shape"),
    ]
    for policy_in, match in wrong:
        with pytest.raises(ValueError, match=match):
            policy_to_actor(policy_in, policy.actor)
    np.testing.assert_array_equal(policy.flat_weights("model_free"), before)
    # an SquashedMLP without hidden layer is eq. (6) too: accepted by a linear actor
    linear = make_policy([])
    two = SquashedMLP((4, 2), "ReLU", np.arange(10, dtype=np.float64) / 10, ACT.low, ACT.high)
    policy_to_actor(two, linear.actor)
    np.testing.assert_allclose(linear.flat_weights("model_free"), two.params, rtol=1e-6)


def test_rt_policy_with_hidden_layers():
    policy = make_policy([32, 32])
    kinds = [type(m) for m in policy.actor.mu]
    assert kinds == [nn.Linear, nn.ReLU, nn.Linear, nn.ReLU, nn.Linear, nn.Tanh]
    assert type(policy.mb_actor) is type(policy.actor) and [type(m) for m in policy.mb_actor.mu] == kinds
    n_params = sum(p.numel() for p in policy.actor.parameters())
    assert n_params == SquashedMLP.n_params((4, 32, 32, 2))
    for which in ("model_free", "model_based"):
        assert policy.flat_weights(which).shape == (n_params,)
    assert not np.array_equal(policy.flat_weights("model_free"), policy.flat_weights("model_based"))
    assert policy.clone(source="model_based") == "model_free"
    for actor in (policy.actor, policy.actor_target):
        for (key, a), b in zip(
            actor.state_dict().items(), policy.mb_actor.state_dict().values(), strict=True
        ):
            assert th.equal(a, b), key
    e = np.random.default_rng(4).normal(size=(5, 4)).astype(np.float32)
    policy.set_live("model_based")
    np.testing.assert_allclose(
        policy.get_twin_policy("model_based")(e.astype(np.float64)), sb3_action(policy, e), atol=1e-6
    )


def test_toy_twin_evaluates_an_mlp_policy_exactly():
    rng = np.random.default_rng(5)
    sizes = (2, 5, 3, 1)
    policy = SquashedMLP(sizes, "Tanh", rng.normal(size=SquashedMLP.n_params(sizes)), [-1.0], [2.0])
    s, expected = np.zeros(2), 0.0
    for _ in range(N_STEPS):
        s = A_TRUE @ s + B_TRUE @ policy(s - TARGET)
        expected += float((s - TARGET) @ (s - TARGET))
    assert ToyTwin().policy_cost(policy) == pytest.approx(expected, rel=1e-12)
    improved, report = ToyTwin().optimize_policy(policy, 20)
    assert isinstance(improved, SquashedMLP) and improved.sizes == sizes
    assert report.costs[-1] < report.costs[0] == pytest.approx(expected, rel=1e-12)


def test_rt_learns_with_an_mlp_actor_on_the_toy():
    model = make_toy_rt(policy_kwargs=dict(net_arch=dict(pi=[8, 8], qf=[32]), n_critics=1), action_noise=None)
    assert isinstance(model.policy.get_twin_policy("model_based"), SquashedMLP)
    rows = with_rows(model)
    mf, mb = model.policy.flat_weights("model_free"), model.policy.flat_weights("model_based")
    cost_before = model.twin.policy_cost(model.policy.get_twin_policy("model_based"))
    model.learn(5 * N_STEPS)
    episodes = rt_rows(rows)
    assert [r["rt/episode"] for r in episodes] == [1, 2, 3, 4, 5]
    assert all(np.isfinite(r["twin/j_model_based"]) for r in episodes)
    assert min(r["twin/mb_cost"] for r in episodes) < cost_before  # the twin optimised the MLP
    assert not np.array_equal(model.policy.flat_weights("model_free"), mf)  # and so did DDPG
    assert not np.array_equal(model.policy.flat_weights("model_based"), mb)
