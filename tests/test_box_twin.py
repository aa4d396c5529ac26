"""The polynomial twin for any Box env: the general (MLP-actor, generated-reward) path against the drone's
fast path and finite differences, recovery of a known polynomial system, the reward models, windows,
save/load."""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

from sb3_twinning.common.gp_actions import gp_action_sequences
from sb3_twinning.common.trajectories import Trajectories
from sb3_twinning.common.twin_policies import LinearTanhPolicy, SquashedMLP
from sb3_twinning.envs.fwmav.config import FWMAVConfig
from sb3_twinning.envs.fwmav.twin import FWMAVTwin
from sb3_twinning.twins.box import (
    GENERIC_REWARD_RIDGE,
    PENDULUM_ODE,
    box_twin,
    closure_weights,
    least_squares_weights,
)
from sb3_twinning.twins.reward import PolynomialReward, monomials, pendulum_reward, user_reward

CFG = FWMAVConfig()
OBS = spaces.Box(-np.array([1, 1, 8], np.float32), np.array([1, 1, 8], np.float32), dtype=np.float32)
ACT = spaces.Box(-2.0, 2.0, (1,), dtype=np.float32)


def _drone_twin() -> FWMAVTwin:
    return FWMAVTwin("M3", CFG, weights=np.random.default_rng(0).normal(0, 0.05, 39))


def _random_mlp(sizes, activation, seed=0, low=CFG.action_low, high=CFG.action_high):
    rng = np.random.default_rng(seed)
    return SquashedMLP(sizes, activation, rng.normal(0, 0.3, SquashedMLP.n_params(sizes)), low, high)


def test_the_general_path_equals_the_drones_fast_path_for_eq6():
    twin = _drone_twin()
    rng = np.random.default_rng(1)
    linear = LinearTanhPolicy(
        rng.normal(0, 0.3, (3, 6)), rng.normal(0, 0.3, 3), CFG.action_low, CFG.action_high
    )
    as_mlp = SquashedMLP((6, 3), "Identity", linear.params, linear.low, linear.high)
    (c_fast, g_fast), (c_mlp, g_mlp) = twin.policy_gradient(linear), twin.policy_gradient(as_mlp)
    assert c_fast == pytest.approx(c_mlp, rel=1e-13)
    np.testing.assert_allclose(g_mlp, g_fast, rtol=1e-11, atol=1e-11)
    assert twin.policy_cost(as_mlp) == pytest.approx(twin.policy_cost(linear), rel=1e-13)


@pytest.mark.parametrize("activation", ["ReLU", "Tanh", "ELU", "LeakyReLU"])
def test_mlp_policy_gradient_matches_finite_differences(activation):
    twin = _drone_twin()
    policy = _random_mlp((6, 8, 8, 3), activation, seed=2)
    cost, grad = twin.policy_gradient(policy)
    assert np.isfinite(cost) and grad.shape == policy.params.shape
    rng, eps = np.random.default_rng(3), 1e-6
    for i in rng.choice(grad.size, 10, replace=False):
        step = np.zeros(grad.size)
        step[i] = eps
        up, down = (
            twin.policy_cost(policy.with_params(policy.params + step)),
            twin.policy_cost(policy.with_params(policy.params - step)),
        )
        kinked = activation in ("ReLU", "LeakyReLU")  # a central difference may straddle a kink
        assert (up - down) / (2 * eps) == pytest.approx(grad[i], rel=1e-4 if kinked else 2e-6, abs=1e-7)


def test_mlp_policy_matches_a_torch_reference():
    torch = pytest.importorskip("torch")
    policy = _random_mlp((6, 5, 3), "Tanh", seed=4)
    (w0, b0), (w1, b1) = policy.layers()
    e = np.random.default_rng(5).normal(size=(7, 6))
    z = torch.tanh(torch.tensor(e) @ torch.tensor(w0).T + torch.tensor(b0)) @ torch.tensor(
        w1
    ).T + torch.tensor(b1)
    expected = policy.low + 0.5 * (torch.tanh(z).numpy() + 1) * (policy.high - policy.low)
    np.testing.assert_allclose(policy(e), expected, rtol=1e-12)


def _pendulum_like_data(twin, n=4, steps=60, seed=0):
    """Episodes simulated by ``twin`` itself (a known polynomial system) from random starts."""
    rng = np.random.default_rng(seed)
    theta = rng.uniform(-np.pi, np.pi, n)
    starts = np.stack([np.cos(theta), np.sin(theta), rng.uniform(-1, 1, n)], axis=1)
    actions = gp_action_sequences(rng, n, steps, ACT.low.astype(float), ACT.high.astype(float))
    states, ok = twin.replay(Trajectories(np.repeat(starts[:, None], steps + 1, axis=1), actions))
    assert np.all(ok)
    return Trajectories(states, actions)


def test_a_known_polynomial_system_is_recovered():
    truth = box_twin(OBS, ACT, dt=0.05, reward=user_reward("pendulum", pendulum_reward))
    truth.set_weights(closure_weights(truth, PENDULUM_ODE))
    data = _pendulum_like_data(truth)
    twin = box_twin(OBS, ACT, dt=0.05, fit_window=10, lr=0.005, alpha_p=0.0)
    regression = least_squares_weights(twin, data)  # first-order finite differences: close, not exact
    assert np.max(np.abs(regression - truth.get_weights())) < 0.1
    start = truth.get_weights() + np.random.default_rng(0).normal(0, 0.05, truth.model.n_weights)
    twin.set_weights(start)
    report = twin.fit(data, 500)
    assert not report.diverged and report.costs[-1] < 1e-3 * report.costs[0]
    error = np.max(np.abs(twin.get_weights() - truth.get_weights()))
    assert error < 0.25 * np.max(np.abs(start - truth.get_weights())) and error < 0.03


def test_the_prediction_of_a_real_episode_flies_from_its_start_for_its_length():
    """RVET's pair: the twin with Pendulum-v1's exact ODE predicts real 200-step episodes from their own
    random starts (free swinging, so the env's clip of θ̇ at 8 never acts; the residue is the env's
    semi-implicit Euler step against the twin's RK4), which the horizon-H cost from other starts does not."""
    env = gym.make("Pendulum-v1")
    twin = box_twin(
        env.observation_space,
        env.action_space,
        dt=0.05,
        horizon=50,
        reward=user_reward("pendulum", pendulum_reward),
    )
    twin.set_weights(closure_weights(twin, PENDULUM_ODE))
    twin.fit(_pendulum_like_data(twin, n=2), 0)  # J_a's start states: two other episodes'
    policy = SquashedMLP((3, 4, 1), "Tanh", np.zeros(SquashedMLP.n_params((3, 4, 1))), ACT.low, ACT.high)
    for seed in range(4):
        obs, _ = env.reset(seed=seed)
        states, actions, real_cost = [obs], [], 0.0
        for _ in range(200):
            action = policy(obs.astype(float))
            obs, reward, *_ = env.step(action.astype(np.float32))
            states.append(obs), actions.append(action)
            real_cost -= reward
        episode = Trajectories(np.array(states, dtype=float)[None], np.array(actions)[None])
        assert twin.predict_episode_cost(policy, episode) == pytest.approx(real_cost, rel=0.03)
        assert twin.policy_cost(policy) != pytest.approx(real_cost, rel=0.3)
    with pytest.raises(ValueError, match="state"):
        twin.predict_episode_cost(policy, Trajectories(np.zeros((1, 3, 2)), np.zeros((1, 2, 1))))


def test_a_fixed_start_twin_predicts_a_real_episode_by_its_policy_cost():
    twin = _drone_twin()
    policy = _random_mlp((6, 4, 3), "Tanh", seed=1)
    episode = Trajectories(np.ones((1, twin.horizon + 1, 6)), np.zeros((1, twin.horizon, 3)))
    assert twin.predict_episode_cost(policy, episode) == twin.policy_cost(policy)


def test_windows_where_the_env_clips_are_left_out_of_the_fit():
    """Pendulum-v1 clips θ̇ at its bound: a clipped trajectory is not the ODE's and must not bias J_p."""
    truth = box_twin(OBS, ACT, dt=0.05)
    truth.set_weights(closure_weights(truth, PENDULUM_ODE))
    data = _pendulum_like_data(truth, n=4, steps=60)
    assert np.abs(data.states[..., 2]).max() > 3.5
    rate = np.clip(data.states[..., 2:], -3.0, 3.0)  # the env's clip, here at |θ̇| = 3
    clipped = Trajectories(np.concatenate([data.states[..., :2], rate], axis=-1), data.actions)
    obs = spaces.Box(-np.array([1, 1, 3], np.float32), np.array([1, 1, 3], np.float32), dtype=np.float32)
    options = {"dt": 0.05, "fit_window": 10, "state_scale": [1, 1, 8], "alpha_p": 0.0, "warm_start": False}
    aware, naive = box_twin(obs, ACT, clipped=(2,), **options), box_twin(obs, ACT, **options)
    np.testing.assert_array_equal(aware.clip_bounds, [np.inf, np.inf, 3.0])
    for twin in (aware, naive):
        twin.set_weights(truth.get_weights())
    kept = ~np.any(aware.clipped(clipped.windows(10).states), axis=(1, 2))
    assert 0 < kept.sum() < kept.size
    assert aware.assimilation_cost(clipped) < 1e-12 < 1e-3 < naive.assimilation_cost(clipped)
    error = {
        t: np.max(np.abs(least_squares_weights(t, clipped) - truth.get_weights())) for t in (aware, naive)
    }
    assert error[aware] < 0.1 < error[naive]


@pytest.mark.parametrize(
    ("clipped", "match"), [((3,), "observation indices"), ((1.5,), "observation indices")]
)
def test_clipped_entries_must_be_bounded_observation_indices(clipped, match):
    with pytest.raises(ValueError, match=match):
        box_twin(OBS, ACT, dt=0.05, clipped=clipped)
    unbounded = spaces.Box(-np.inf, np.inf, (3,), dtype=np.float32)
    with pytest.raises(ValueError, match="unbounded"):
        box_twin(unbounded, ACT, dt=0.05, clipped=(0,))
    with pytest.raises(ValueError, match="clip_bounds"):
        FWMAVTwin("M3", CFG, clip_bounds=np.array([1.0, -1.0, 1.0, 1.0, 1.0, 1.0]))


def test_pendulum_reward_kernel_equals_the_envs_reward():
    env = gym.make("Pendulum-v1")
    twin = box_twin(
        env.observation_space, env.action_space, dt=0.05, reward=user_reward("pendulum", pendulum_reward)
    )
    obs, _ = env.reset(seed=0)
    out = np.zeros(1)
    for action in np.linspace(-2, 2, 9):
        next_obs, reward, *_ = env.step(np.array([action], dtype=np.float32))
        twin._kernels.reward_value(
            obs.astype(float),
            np.array([action]),
            next_obs.astype(float),
            twin.reward.params,
            twin._constants,
            out,
            twin._kernels.kernel_scratch(twin._constants),
        )
        assert out[0] == pytest.approx(reward, rel=1e-5)
        obs = next_obs


def test_polynomial_reward_model_recovers_a_polynomial_reward():
    rng = np.random.default_rng(0)
    y, a, y1 = rng.normal(size=(200, 3)), rng.normal(size=(200, 1)), rng.normal(size=(200, 3))
    rewards = 1.5 - 2.0 * y[:, 0] ** 2 + 0.5 * a[:, 0] * y1[:, 2] - 0.1 * a[:, 0] ** 2
    model = PolynomialReward(np.ones(3), np.ones(1), degree=2)
    fitted = model.fit(y, a, y1, rewards)
    np.testing.assert_allclose(
        model.features(y, a, y1) @ fitted.params[: len(model.exponents)], rewards, atol=1e-6
    )
    assert len(monomials(7, 2, constant=True)) == len(model.exponents) == 36


def test_the_ridge_does_not_shrink_the_mean_reward():
    """A constant reward (InvertedPendulum-v5's +1 per step while the pole stands) is fitted as that constant
    with the generic ridge, whose weight (relative to the mean squared feature) is many times the constant
    feature's: the intercept is not penalised, only the other coefficients are shrunk."""
    rng = np.random.default_rng(1)
    y, a, y1 = 3.0 * rng.normal(size=(40, 4)), rng.normal(size=(40, 1)), 3.0 * rng.normal(size=(40, 4))
    model = PolynomialReward(np.ones(4), np.ones(1), degree=2, ridge=GENERIC_REWARD_RIDGE)
    fitted = model.fit(y, a, y1, np.ones(40))
    np.testing.assert_allclose(
        model.features(y, a, y1) @ fitted.params[: len(model.exponents)], 1.0, atol=1e-9
    )
    target = 1.0 + y[:, 0]  # the state's term is shrunk; the mean residual stays 0 (the intercept's equation)
    predicted = model.features(y, a, y1) @ model.fit(y, a, y1, target).params[: len(model.exponents)]
    assert predicted.mean() == pytest.approx(target.mean(), abs=1e-9)
    assert not np.allclose(predicted, target, atol=1e-3)


def test_fit_learns_the_reward_model_and_the_start_states():
    truth = box_twin(OBS, ACT, dt=0.05)
    truth.set_weights(np.zeros(truth.model.n_weights))
    data = _pendulum_like_data(truth, n=3, steps=20)
    rewards = -(data.states[:, :-1, 2] ** 2) - 0.5 * data.actions[..., 0] ** 2
    twin = box_twin(OBS, ACT, dt=0.05, horizon=20)
    twin.fit(Trajectories(data.states, data.actions, rewards), 1)
    np.testing.assert_allclose(twin._recorded_starts, data.states[:, 0])
    phi_params = twin.reward.params[: twin._reward_model.exponents.shape[0]]
    y, act = data.states[:, :-1].reshape(-1, 3), data.actions.reshape(-1, 1)
    fitted = twin._reward_model.features(y, act, data.states[:, 1:].reshape(-1, 3)) @ phi_params
    np.testing.assert_allclose(fitted, rewards.ravel(), atol=1e-5)
    policy = _random_mlp((3, 4, 1), "ReLU", low=ACT.low, high=ACT.high)
    assert twin.rollout(policy).states.shape == (3, 21, 3)  # one episode per recorded start


def test_windows_replay_every_window_from_its_recorded_start():
    data = Trajectories(
        np.arange(2 * 11 * 1, dtype=float).reshape(2, 11, 1), np.ones((2, 10, 1)), np.ones((2, 10))
    )
    windows = data.windows(4)  # 2 windows of 4 steps per episode and the last 2 steps as a window of its own
    assert windows.states.shape == (6, 5, 1) and windows.lengths.tolist() == [4, 4, 4, 4, 2, 2]
    np.testing.assert_array_equal(windows.states[1, :, 0], [4, 5, 6, 7, 8])
    np.testing.assert_array_equal(windows.states[4, :3, 0], [8, 9, 10])  # every step is in one window
    assert sum(b.actions.shape[0] * b.actions.shape[1] for b in windows.by_length()) == 20
    assert data.windows(10) is data and data.windows(5).lengths is None


def test_box_twin_pickles_and_its_state_round_trips():
    twin = box_twin(OBS, ACT, dt=0.05, horizon=10, seed=0)
    twin.policy_lr = 0.005  # e.g. a tuned rate (docs/tuning.md): part of the state
    truth = box_twin(OBS, ACT, dt=0.05)
    truth.set_weights(np.zeros(truth.model.n_weights))
    data = _pendulum_like_data(truth, n=2, steps=10)
    data = Trajectories(data.states, data.actions, -np.abs(data.actions[..., 0]))
    twin.fit(data, 3)
    clone = pickle.loads(pickle.dumps(twin))
    state = twin.get_state()
    policy = _random_mlp((3, 4, 1), "Tanh", low=ACT.low, high=ACT.high)
    assert clone.policy_cost(policy) == twin.policy_cost(policy)
    twin.fit(data, 4)
    fresh = box_twin(OBS, ACT, dt=0.05, horizon=10, seed=0)
    fresh.set_state(state)
    fresh.fit(data, 4)
    assert fresh.policy_lr == 0.005
    np.testing.assert_array_equal(fresh.get_weights(), twin.get_weights())  # continue-after-restore identical
    assert fresh.policy_cost(policy) == twin.policy_cost(policy)


def test_box_twin_refuses_what_it_cannot_model():
    with pytest.raises(ValueError, match="1-D Box observation"):
        box_twin(spaces.Box(-1, 1, (2, 2)), ACT)
    twin = box_twin(OBS, ACT)
    with pytest.raises(ValueError, match="maps 3 inputs to 1 actions"):
        twin.policy_cost(_random_mlp((6, 3), "ReLU"))


def test_the_default_twin_treats_every_bounded_observation_entry_as_clipped():
    """Pendulum-v1 clips θ̇ at ±8 (its Box bound); cos θ, sin θ are bounded by ±1 and never sit there for long.
    Entries without finite bounds are never clipped; an explicit list or ``()`` is kept."""
    import gymnasium as gym

    from sb3_twinning.twins.box import box_twin_factory

    env = gym.make("Pendulum-v1")
    np.testing.assert_array_equal(box_twin_factory(env)().clip_bounds, [1.0, 1.0, 8.0])
    np.testing.assert_array_equal(box_twin_factory(env, clipped=(2,))().clip_bounds, [np.inf, np.inf, 8.0])
    assert np.all(np.isinf(box_twin_factory(env, clipped=())().clip_bounds))
    half = spaces.Box(np.array([-1.0, -np.inf]), np.array([1.0, np.inf]), dtype=np.float64)
    twin = box_twin_factory(env, observation_space=half, action_space=ACT)()
    np.testing.assert_array_equal(twin.clip_bounds, [1.0, np.inf])
    with pytest.raises(ValueError, match="clipped must be a list of observation entries or 'auto'"):
        box_twin_factory(env, clipped="all")


@pytest.mark.parametrize("ridge", [-1.0, float("nan"), float("inf"), "1"])
def test_a_bad_reward_ridge_is_refused(ridge):
    with pytest.raises(ValueError, match="the reward model's ridge must be a finite number >= 0, got"):
        box_twin(OBS, ACT, dt=0.05, reward_ridge=ridge)
