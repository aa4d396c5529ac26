"""RTSAC: the shared RT machinery with SAC's update; a second SAC actor, sampled acting, the twin on the
deterministic action, the clone, save/load continuation, the zoo."""

import numpy as np
import pytest
import torch as th
from rt_toy import N_STEPS, ToyLinearEnv, make_toy_rt
from stable_baselines3 import SAC
from stable_baselines3.sac.policies import SACPolicy
from test_save_load import assert_same_state, continue_after_load_equals_not_stopping

from sb3_twinning import RTSAC
from sb3_twinning.rt.policies import RTPolicy, RTSACPolicy


def make_toy_sac(seed: int = 0, **kwargs) -> RTSAC:
    return make_toy_rt(seed=seed, algorithm=RTSAC, **kwargs)


def test_rtsac_is_sac_with_two_sac_actors():
    model = make_toy_sac()
    assert isinstance(model, SAC) and type(model.policy) is RTSACPolicy
    assert model.action_noise is None and model.ent_coef == "auto" and len(model.critic.q_networks) == 2
    assert type(model.policy.mb_actor) is type(model.policy.actor)
    assert model.policy.mb_actor is not model.policy.actor
    with pytest.raises(ValueError, match="use_sde=True is not supported"):
        make_toy_sac(use_sde=True)
    for wrong in (SACPolicy, RTPolicy):  # SAC's own policy has no model-based actor; RTPolicy is TD3's
        with pytest.raises(ValueError, match="RTSAC needs an RTSACPolicy"):
            make_toy_sac(policy=wrong)


def test_the_twin_sees_the_deterministic_action_and_the_live_actor_samples():
    model = make_toy_sac(policy_kwargs=dict(net_arch=dict(pi=[8], qf=[16]), n_critics=2))
    e = np.array([[0.3, -0.2]], dtype=np.float32)
    for which in ("model_free", "model_based"):
        model.policy.set_live(which)
        twin_action = model.policy.get_twin_policy(which)(e.astype(np.float64))
        np.testing.assert_allclose(model.predict(e, deterministic=True)[0], twin_action, rtol=1e-5, atol=1e-6)
    th.manual_seed(0)
    sampled = {float(model.predict(e, deterministic=False)[0][0, 0]) for _ in range(5)}
    assert len(sampled) == 5  # SAC acts sampled when not deterministic


def test_rtsac_learns_and_both_actors_stay_finite():
    model = make_toy_sac(policy_kwargs=dict(net_arch=dict(pi=[8], qf=[16]), n_critics=2))
    entropy = float(model.log_ent_coef.detach())
    model.learn(6 * N_STEPS)
    assert model.n_real_episodes == 6 and float(model.log_ent_coef.detach()) != entropy  # SAC's update ran
    assert all(np.all(np.isfinite(model.policy.flat_weights(w))) for w in ("model_free", "model_based"))


def test_a_clone_copies_the_whole_actor_and_leaves_the_entropy_and_critics():
    model = make_toy_sac(policy_kwargs=dict(net_arch=dict(pi=[8], qf=[16]), n_critics=2))
    model.learn(4 * N_STEPS)
    critic = [p.detach().clone() for p in model.critic.parameters()]
    entropy = model.log_ent_coef.detach().clone()
    model.policy.clone("model_based")
    mf, mb = model.policy.actor.state_dict(), model.policy.mb_actor.state_dict()
    assert any("log_std" in key for key in mf)
    assert all(th.equal(mf[key], mb[key]) for key in mf)  # the log-std head included
    assert all(th.equal(a, b) for a, b in zip(critic, model.critic.parameters(), strict=True))
    assert th.equal(entropy, model.log_ent_coef.detach())


def test_save_load_round_trip(tmp_path):
    model = make_toy_sac(seed=1)
    model.learn(4 * N_STEPS)
    model.policy.set_live("model_based")
    model.save(tmp_path / "rt.zip")
    loaded = RTSAC.load(tmp_path / "rt.zip", env=ToyLinearEnv(), device="cpu")
    assert type(loaded) is RTSAC and loaded.policy.live == "model_based"
    assert th.equal(loaded.log_ent_coef.detach(), model.log_ent_coef.detach())
    assert_same_state(model, loaded)


def test_continuing_after_load_equals_not_stopping(tmp_path):
    continue_after_load_equals_not_stopping(make_toy_sac, RTSAC, tmp_path)


def test_zoo_registers_rtsac_and_its_shipped_file_reads():
    pytest.importorskip("rl_zoo3")
    from rl_zoo3.utils import ALGOS

    from sb3_twinning.hyperparams import default_path
    from sb3_twinning.hyperparams.reader import load_hyperparams
    from sb3_twinning.zoo import register_algorithms

    register_algorithms()
    assert ALGOS["rtsac"] is RTSAC
    for env, n_actions in (("Pendulum-v1", 1), ("FWMAV-v0", 3)):
        settings = load_hyperparams(default_path("rtsac"), env, n_actions)
        assert settings["policy_kwargs"]["n_critics"] == 2 and "noise_type" not in settings
