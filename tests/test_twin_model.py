"""Closure library, symbolic derivation, the integrator's conventions and the twin's bad-input handling."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
from lambdified import numpy_dynamics

from sb3_twinning.common.gp_actions import gp_action_sequences
from sb3_twinning.common.trajectories import Trajectories
from sb3_twinning.common.twin_policies import LinearTanhPolicy
from sb3_twinning.envs.fwmav.closure import MODEL_SETS, FeatureScaling, drone_model, get_model
from sb3_twinning.envs.fwmav.config import FWMAVConfig
from sb3_twinning.envs.fwmav.frames import g2
from sb3_twinning.envs.fwmav.twin import FWMAV_SYSTEM, FWMAVTwin
from sb3_twinning.twins.polynomial import simpson_weights
from sb3_twinning.twins.symbolic import derive

CFG = FWMAVConfig()
LOW, HIGH = np.array(CFG.action_low), np.array(CFG.action_high)


@pytest.mark.parametrize(("name", "n_weights"), [("M1", 30), ("M2", 18), ("M3", 39), ("M4", 57), ("M5", 84)])
def test_model_sets_have_the_papers_parameter_counts(name, n_weights):
    assert get_model(name).n_weights == n_weights


def test_feature_library_is_designs():
    assert get_model("M2").feature_names == ("A_phi", "beta", "A_off", "u", "w", "q")
    m5 = get_model("M5").feature_names
    assert len(set(m5)) == 28 and "A_phi*beta*A_off" in m5 and "A_off*q" in m5 and "q*w" not in m5
    assert set(get_model("M3").feature_names) == set(get_model("M1").feature_names) | {"u", "w", "q"}
    assert set(get_model("M4").feature_names) - set(get_model("M3").feature_names) == {
        "u^2",
        "w^2",
        "q^2",
        "u*w",
        "u*q",
        "w*q",
    }


def test_derivation_is_cached_and_uses_the_shared_g2():
    model = get_model("M3")
    assert derive(FWMAV_SYSTEM, model) is derive(FWMAV_SYSTEM, get_model("M3"))
    twin = FWMAVTwin("M3", CFG, weights=np.zeros(39))
    s = np.array([0.3, -0.7, 0.4, 1.0, 2.0, 0.25])
    out = np.zeros(6)
    twin._kernels.rhs(
        s, LOW, twin.get_weights(), twin._constants, out, twin._kernels.kernel_scratch(twin._constants)
    )
    expected = g2(s[0], s[1], s[2], np.sin(s[5]), np.cos(s[5]), CFG.gravity)
    np.testing.assert_allclose(out, expected, atol=1e-15)


_DERIVATIONS = """
import sys
from sb3_twinning.envs.fwmav.twin import FWMAVTwin
FWMAVTwin("M1")
symbolic = sys.modules.get("sb3_twinning.twins.symbolic")
print(0 if symbolic is None else symbolic.derive.cache_info().misses)
"""


def test_warm_kernel_cache_skips_the_sympy_derivation_in_a_new_process(tmp_path):
    env = {**os.environ, "SB3_TWINNING_CACHE_DIR": str(tmp_path)}

    def derivations() -> int:
        out = subprocess.run([sys.executable, "-c", _DERIVATIONS], env=env, capture_output=True, text=True)
        assert out.returncode == 0, out.stderr
        return int(out.stdout.split()[-1])

    assert derivations() == 1  # cold cache: derived and written
    assert len(list((tmp_path / "kernels").glob("sb3_twinning_kernels_*.py"))) == 1
    assert derivations() == 0  # warm cache: found by the hash of the inputs, sympy never runs


def test_free_fall_cycle_averages_are_exact():
    """With ḡ1 = 0 the twin falls freely; RK4 and Simpson are exact for these polynomials in t."""
    twin = FWMAVTwin("M3", CFG, weights=np.zeros(39))
    data = Trajectories(np.zeros((1, 31, 6)), np.tile(LOW, (1, 30, 1)))
    states = twin.simulate(data).states[0]
    k, dt, g = np.arange(1, 31), CFG.dt, CFG.gravity
    np.testing.assert_allclose(states[1:, 1], -g * (k - 0.5) * dt, rtol=1e-12)
    np.testing.assert_allclose(states[1:, 4], -g / 6 * (k**3 - (k - 1) ** 3) * dt**2, rtol=1e-12)
    np.testing.assert_allclose(states[:, [0, 2, 3, 5]], 0.0, atol=1e-15)


def test_simpson_weights():
    np.testing.assert_allclose(simpson_weights(2), [1 / 6, 4 / 6, 1 / 6])
    np.testing.assert_allclose(simpson_weights(4).sum(), 1.0)
    with pytest.raises(ValueError, match="even"):
        simpson_weights(3)


def _twin_and_policy() -> tuple[FWMAVTwin, LinearTanhPolicy]:
    rng = np.random.default_rng(0)
    twin = FWMAVTwin(
        "M3", CFG, weights=rng.normal(0, 0.02, 39), initial_state=[0.1, 0.0, 0.0, 0.0, 0.0, 0.05]
    )
    return twin, LinearTanhPolicy(rng.normal(0, 0.5, (3, 6)), rng.normal(0, 0.5, 3), LOW, HIGH)


def test_closed_loop_rollout_follows_the_env_convention():
    """a_k = π(s_k − s̃) with s_k the cycle average just reported; J_a = −Σ_{k≥1} r(e_k)."""
    twin, policy = _twin_and_policy()
    episode = twin.rollout(policy)
    states, actions = episode.states[0], episode.actions[0]
    assert states.shape == (31, 6) and actions.shape == (30, 3)
    target = np.array(CFG.target)
    np.testing.assert_allclose(states[0], twin.initial_state)
    np.testing.assert_allclose(actions, policy(states[:-1] - target), rtol=1e-13)
    reward = -np.sum(twin._tracking(states[1:] - target))
    assert twin.policy_cost(policy) == pytest.approx(reward, rel=1e-13)
    assert twin.policy_gradient(policy)[0] == pytest.approx(reward, rel=1e-13)  # the storing path
    # the open-loop replay of the same actions reproduces the closed-loop episode
    np.testing.assert_allclose(twin.simulate(episode).states, episode.states, rtol=1e-12, atol=1e-14)


def test_twin_rejects_bad_input():
    with pytest.raises(ValueError, match="unknown closure model 'M9'"):
        FWMAVTwin("M9")
    with pytest.raises(ValueError, match="substeps"):
        FWMAVTwin("M3", substeps=3)
    with pytest.raises(ValueError, match="39 finite numbers"):
        FWMAVTwin("M3", weights=np.zeros(30))
    with pytest.raises(ValueError, match="must be finite; entries"):
        FWMAVTwin("M3", weights=np.full(39, np.nan))
    with pytest.raises(ValueError, match="alpha_p"):
        FWMAVTwin("M3", alpha_p=-1.0)
    with pytest.raises(ValueError, match="velocity"):
        FeatureScaling((1, 1, 1), (1, 0, 1), (1, 1, 1))
    with pytest.raises(ValueError, match="duplicate"):
        drone_model("X", (MODEL_SETS["M1"][0],) * 2)
    twin = FWMAVTwin("M3")
    with pytest.raises(ValueError, match="n_iter"):
        twin.fit(Trajectories(np.zeros((1, 31, 6)), np.tile(LOW, (1, 30, 1))), -1)
    with pytest.raises(ValueError, match="6 state and 3 action"):
        twin.assimilation_cost(Trajectories(np.zeros((1, 31, 4)), np.zeros((1, 30, 3))))
    with pytest.raises(ValueError, match="model"):
        twin.set_state({"model": "M5", "weights": np.zeros(84), "adam": {}})


def test_batched_replay_equals_one_by_one():
    rng = np.random.default_rng(5)
    actions = gp_action_sequences(rng, 4, 30, LOW, HIGH)
    data = Trajectories(np.zeros((4, 31, 6)), actions)
    twin = FWMAVTwin("M5", CFG, weights=rng.normal(0, 0.002, 84))
    batch = twin.simulate(data).states
    for i in range(4):
        np.testing.assert_array_equal(twin.simulate(data[i : i + 1]).states[0], batch[i])


def test_vectorised_numpy_jacobians_agree_with_the_compiled_kernels():
    """numpy_dynamics (sympy.lambdify, batched) and the numba VJP kernels come from the same derivation."""
    twin = FWMAVTwin("M5", CFG, weights=np.random.default_rng(1).normal(0, 0.05, 84))
    nd = numpy_dynamics(FWMAV_SYSTEM, twin.model)
    rng = np.random.default_rng(2)
    s, a, lam = rng.normal(0, 1, (5, 6)), LOW + (HIGH - LOW) * rng.random((5, 3)), rng.normal(0, 1, (5, 6))
    wp, c = twin.get_weights(), twin._constants
    jac_s, jac_a, jac_w = nd.jac_s(s, a, wp, c), nd.jac_a(s, a, wp, c), nd.jac_w(s, a, wp, c)
    assert nd.f(s, a, wp, c).shape == (5, 6) and jac_s.shape == (5, 6, 6) and jac_w.shape == (5, 6, 84)
    work = twin._kernels.kernel_scratch(c)
    for i in range(5):
        out, s_bar, w_bar, a_bar = np.zeros(6), np.zeros(6), np.zeros(84), np.zeros(3)
        twin._kernels.rhs(s[i], a[i], wp, c, out, work)
        twin._kernels.vjp_w(s[i], a[i], wp, c, lam[i], s_bar, w_bar, work)
        twin._kernels.vjp_a(s[i], a[i], wp, c, lam[i], np.zeros(6), a_bar, work)
        np.testing.assert_allclose(nd.f(s, a, wp, c)[i], out, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(lam[i] @ jac_s[i], s_bar, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(lam[i] @ jac_a[i], a_bar, rtol=1e-12, atol=1e-10)
        np.testing.assert_allclose(lam[i] @ jac_w[i], w_bar, rtol=1e-12, atol=1e-12)
