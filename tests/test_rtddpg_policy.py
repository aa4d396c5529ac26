"""RTPolicy: eq. (6) actors, the §3.2 critic, live selector, switch and clone through the policy object."""

import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from torch import nn

from sb3_twinning import RTPolicy
from sb3_twinning.common.conversion import actor_to_policy, policy_to_actor
from sb3_twinning.common.twin_policies import LinearTanhPolicy

OBS = spaces.Box(-np.inf, np.inf, shape=(6,), dtype=np.float32)
ACT = spaces.Box(
    np.array([0.87, -0.52, -0.01], dtype=np.float32), np.array([1.54, 0.52, 0.01], dtype=np.float32)
)


def make_policy() -> RTPolicy:
    th.manual_seed(0)
    return RTPolicy(OBS, ACT, lambda _: 1e-3, n_critics=1)


def test_architecture():
    policy = make_policy()
    for actor in (policy.actor, policy.actor_target, policy.mb_actor):
        assert [type(m) for m in actor.mu] == [nn.Linear, nn.Tanh]
        assert tuple(actor.mu[0].weight.shape) == (3, 6)
    layers = list(policy.critic.q_networks[0])
    assert [type(m) for m in layers] == [nn.Linear, nn.ReLU, nn.Linear, nn.ReLU, nn.Linear]
    assert layers[0].in_features == 9 and layers[0].out_features == 256 and layers[2].out_features == 256
    assert len(policy.critic.q_networks) == 1
    assert policy.live == "model_free"


def test_conversion_is_eq_6_exactly():
    policy = make_policy()
    e = np.random.default_rng(0).normal(size=(20, 6)).astype(np.float32)
    numpy_policy = actor_to_policy(policy.actor, ACT)
    sb3_action, _ = policy.predict(e, deterministic=True)
    np.testing.assert_allclose(numpy_policy(e), sb3_action, rtol=1e-5, atol=1e-6)
    other = LinearTanhPolicy(np.ones((3, 6)) * 0.1, np.array([0.5, -0.5, 0.0]), ACT.low, ACT.high)
    policy_to_actor(other, policy.actor)
    np.testing.assert_allclose(actor_to_policy(policy.actor, ACT).params, other.params, rtol=1e-6)
    with pytest.raises(ValueError, match="non-finite"):
        policy_to_actor(other.with_params(np.full(21, np.nan)), policy.actor)
    with pytest.raises(ValueError, match="shape"):
        policy_to_actor(LinearTanhPolicy(np.ones((3, 5)), np.zeros(3), ACT.low, ACT.high), policy.actor)


def test_switch_changes_the_acting_actor():
    policy = make_policy()
    e = np.random.default_rng(1).normal(size=(5, 6)).astype(np.float32)
    mf_action, _ = policy.predict(e)
    policy.set_live("model_based")
    assert policy.live == "model_based" and policy.idle == "model_free"
    mb_action, _ = policy.predict(e)
    np.testing.assert_allclose(mb_action, policy.get_twin_policy("model_based")(e), rtol=1e-5, atol=1e-6)
    assert not np.allclose(mf_action, mb_action)
    assert bool(policy.state_dict()["live_model_based"])
    with pytest.raises(ValueError, match="policy type"):
        policy.set_live("hybrid")


def test_clone_into_model_free_updates_its_target():
    policy = make_policy()
    policy.clone(source="model_based")
    mb = policy.flat_weights("model_based")
    np.testing.assert_array_equal(policy.flat_weights("model_free"), mb)
    np.testing.assert_array_equal(actor_to_policy(policy.actor_target, ACT).params, mb)


def test_clone_into_model_based_leaves_the_target():
    policy = make_policy()
    with th.no_grad():
        policy.actor.mu[0].weight.add_(1.0)
    target_before = actor_to_policy(policy.actor_target, ACT).params
    assert policy.clone(source="model_free") == "model_based"
    np.testing.assert_array_equal(policy.flat_weights("model_based"), policy.flat_weights("model_free"))
    np.testing.assert_array_equal(actor_to_policy(policy.actor_target, ACT).params, target_before)


def test_set_twin_policy_into_model_free_sets_target():
    policy = make_policy()
    new = LinearTanhPolicy(np.full((3, 6), 0.2), np.zeros(3), ACT.low, ACT.high)
    policy.set_twin_policy("model_free", new)
    np.testing.assert_allclose(actor_to_policy(policy.actor_target, ACT).params, new.params, rtol=1e-6)


def test_policy_save_load_standalone(tmp_path):
    policy = make_policy()
    policy.set_live("model_based")
    policy.save(tmp_path / "policy.pt")
    loaded = RTPolicy.load(tmp_path / "policy.pt")
    e = np.random.default_rng(2).normal(size=(4, 6)).astype(np.float32)
    assert loaded.live == "model_based"
    np.testing.assert_array_equal(loaded.predict(e)[0], policy.predict(e)[0])
