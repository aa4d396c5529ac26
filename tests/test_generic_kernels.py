"""The generic kernels of the box twin (one compiled module for every dimension and degree): the closure,
its vector-Jacobian products and the fitted reward against numpy and finite differences, J_p and J_a
gradients against finite differences at several sizes, and one module for every size."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium import spaces

from sb3_twinning.common.trajectories import Trajectories
from sb3_twinning.common.twin_policies import SquashedMLP
from sb3_twinning.twins.box import box_model, box_twin
from sb3_twinning.twins.monomial_tables import MonomialTree
from sb3_twinning.twins.reward import SymbolicTermination, monomial_features, monomials


def spaces_of(d: int, m: int) -> tuple[spaces.Box, spaces.Box]:
    return spaces.Box(-2.0, 2.0, (d,)), spaces.Box(-1.0, 1.0, (m,))


def twin_of(d: int, m: int, degree: int = 2, **kwargs):
    twin = box_twin(*spaces_of(d, m), dt=0.05, horizon=6, degree=degree, **kwargs)
    twin.set_weights(np.random.default_rng(d * 10 + m).normal(0, 0.05, twin.model.n_weights))
    return twin


def central(f, x, eps=1e-6):
    g = np.zeros_like(x)
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = eps
        g[i] = (f(x + e) - f(x - e)) / (2 * eps)
    return g


def test_a_tree_evaluates_any_set_of_monomials():
    graded = monomials(4, 3, constant=True)
    tree = MonomialTree.of(graded)
    assert tree.n_nodes == len(graded)  # a graded set needs no hidden node
    z = np.random.default_rng(0).normal(size=(7, 4))
    np.testing.assert_allclose(tree.evaluate(z), monomial_features(z, np.array(graded)), rtol=1e-13)
    sparse = [(3, 0, 1, 0), (0, 2, 0, 2)]  # parents (2, 0, 1, 0), (1, 0, 1, 0), ... are hidden nodes
    tree = MonomialTree.of(sparse)
    assert tree.n_nodes > len(sparse)
    np.testing.assert_allclose(tree.evaluate(z), monomial_features(z, np.array(sparse)), rtol=1e-13)


@pytest.mark.parametrize(("d", "m"), [(3, 1), (5, 2), (8, 3)])
def test_the_closure_and_its_vjps_match_numpy_and_finite_differences(d, m):
    twin = twin_of(d, m)
    k, c, wp = twin._kernels, twin._constants, twin.get_weights()
    work = k.kernel_scratch(c)
    rng = np.random.default_rng(1)
    s, a, lam = rng.normal(0, 0.5, d), rng.uniform(-1, 1, m), rng.normal(size=d)
    scale = twin.system_constants
    z = np.concatenate([s * scale[:d], a * scale[d : d + m]])
    phi = monomial_features(z[None], np.array(twin.model.monomials))[0]
    expected = (wp.reshape(d, -1) @ phi) * scale[d + m :]
    out = np.zeros(d)
    k.rhs(s, a, wp, c, out, work)
    np.testing.assert_allclose(out, expected, rtol=1e-12)

    def f(s_, a_, w_):
        value = np.zeros(d)
        k.rhs(s_, a_, w_, c, value, work)
        return lam @ value

    s_bar, w_bar, a_bar, s_bar2 = np.zeros(d), np.zeros(wp.size), np.zeros(m), np.zeros(d)
    k.vjp_w(s, a, wp, c, lam, s_bar, w_bar, work)
    k.vjp_a(s, a, wp, c, lam, s_bar2, a_bar, work)
    np.testing.assert_allclose(s_bar, s_bar2)
    np.testing.assert_allclose(s_bar, central(lambda x: f(x, a, wp), s), rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(a_bar, central(lambda x: f(s, x, wp), a), rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(w_bar, central(lambda x: f(s, a, x), wp), rtol=1e-6, atol=1e-9)


def test_the_fitted_reward_kernels_match_the_model_and_its_gradient():
    d, m = 4, 2
    twin = twin_of(d, m)
    rng = np.random.default_rng(2)
    y, a, y1 = rng.normal(0, 0.5, (50, d)), rng.uniform(-1, 1, (50, m)), rng.normal(0, 0.5, (50, d))
    fitted = twin._reward_model.fit(y, a, y1, rng.normal(size=50))
    twin._reward = fitted
    k, c, rp = twin._kernels, twin._constants, fitted.params
    work = k.kernel_scratch(c)
    out = np.zeros(1)
    expected = twin._reward_model.features(y[:1], a[:1], y1[:1]) @ rp[: len(twin._reward_model.exponents)]
    k.reward_value(y[0], a[0], y1[0], rp, c, out, work)
    assert out[0] == pytest.approx(expected[0], rel=1e-12)

    def r(y_, a_, y1_):
        value = np.zeros(1)
        k.reward_value(y_, a_, y1_, rp, c, value, work)
        return value[0]

    y_bar, a_bar, y1_bar = np.zeros(d), np.zeros(m), np.zeros(d)
    k.reward_vjp(y[0], a[0], y1[0], rp, c, 2.0, y_bar, a_bar, y1_bar, work)
    np.testing.assert_allclose(y_bar, 2 * central(lambda x: r(x, a[0], y1[0]), y[0]), rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(a_bar, 2 * central(lambda x: r(y[0], x, y1[0]), a[0]), rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(y1_bar, 2 * central(lambda x: r(y[0], a[0], x), y1[0]), rtol=1e-6, atol=1e-8)


@pytest.mark.parametrize(("d", "m"), [(3, 1), (6, 2)])
def test_j_p_and_j_a_gradients_match_finite_differences(d, m):
    twin = twin_of(d, m, fit_window=3)
    rng = np.random.default_rng(3)
    data = Trajectories(
        rng.uniform(-0.5, 0.5, (2, 7, d)), rng.uniform(-1, 1, (2, 6, m)), rng.normal(size=(2, 6))
    )
    twin._observe_data(data)  # the recorded starts of J_a and the fitted reward
    twin.warm_start_pending = False
    _, grad = twin.assimilation_gradient(data)
    fd = central(lambda w: twin.assimilation_gradient(data, w)[0], twin.get_weights())
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-9)
    sizes = (d, 5, m)
    policy = SquashedMLP(
        sizes, "Tanh", rng.normal(0, 0.3, SquashedMLP.n_params(sizes)), -np.ones(m), np.ones(m)
    )
    _, grad = twin.policy_gradient(policy)
    fd = central(lambda p: twin.policy_gradient(policy.with_params(p))[0], policy.params)
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-8)


def test_gradients_on_early_ended_episodes_match_finite_differences():
    """J_p over episodes of two lengths (windows of 3 steps and the remainders) and J_a over twin episodes
    that a termination condition ends before the horizon: both gradients against central differences."""
    stop = SymbolicTermination("beyond", lambda y: abs(y[0]) > 0.3)
    twin = twin_of(2, 1, fit_window=3, termination=stop)
    weights = twin.get_weights()
    weights[0] = 3.0  # dy0/dt grows with y0: the twin's episodes from y0 ≈ 0.25 cross 0.3 within the horizon
    twin.set_weights(weights)
    rng = np.random.default_rng(4)
    episodes = [
        Trajectories(
            rng.uniform(-0.3, 0.3, (1, n + 1, 2)), rng.uniform(-1, 1, (1, n, 1)), rng.normal(size=(1, n))
        )
        for n in (7, 4)
    ]
    data = Trajectories.padded(episodes)
    data.states[:, 0, 0] = [0.25, -0.27]
    twin._observe_data(data)
    twin.warm_start_pending = False
    assert [len(b) for b in twin._fit_data(data)] == [3, 2]  # three windows of 3 steps, two of 1
    _, grad = twin.assimilation_gradient(data)
    fd = central(lambda w: twin.assimilation_gradient(data, w)[0], twin.get_weights())
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-9)
    sizes = (2, 5, 1)
    policy = SquashedMLP(
        sizes, "Tanh", rng.normal(0, 0.3, SquashedMLP.n_params(sizes)), -np.ones(1), np.ones(1)
    )
    assert np.all(twin.rollout(policy).steps < twin.horizon)  # every twin episode ended early
    _, grad = twin.policy_gradient(policy)
    fd = central(lambda p: twin.policy_gradient(policy.with_params(p))[0], policy.params)
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-8)


def test_one_compiled_module_serves_every_dimension_and_degree():
    """The default box twin's kernels do not depend on the env: the same module for any size and degree."""
    modules = {twin_of(d, m, degree)._kernels.__name__ for d, m, degree in ((3, 1, 2), (10, 2, 2), (4, 3, 3))}
    assert len(modules) == 1


def known_velocity(s, c):
    """dy0/dt = y1 (a known kinematic term)."""
    return [s[1], 0, 0]


def known_double_velocity(s, c):
    """dy0/dt = 2 y1: the same code shape with another constant."""
    return [2 * s[1], 0, 0]


KNOWN_PROBE = """
import json, sys
import numpy as np
sys.path.insert(0, {tests!r})
from test_generic_kernels import known_double_velocity, known_velocity, spaces_of
from sb3_twinning.twins.box import box_twin
terms = {{"one": known_velocity, "two": known_double_velocity}}[sys.argv[1]]
twin = box_twin(*spaces_of(3, 1), dt=0.05, known_terms=terms, weights=np.zeros(3 * 14))
out = np.zeros(3)
twin._kernels.rhs(np.array([0.0, 0.5, 0.0]), np.zeros(1), twin.get_weights(), twin._constants, out, twin._kernels.kernel_scratch(twin._constants))
print(json.dumps({{"module": twin._kernels.__name__, "rhs0": out[0]}}))
"""


def test_known_terms_are_part_of_the_kernel_key_in_one_process_and_across_processes(tmp_path):
    """Two twins whose known terms differ get different kernels, whether built in one process or in two
    processes sharing one disk cache (the key of the generated module is its text)."""
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    s, a = np.array([0.0, 0.5, 0.0]), np.zeros(1)
    results = {}
    for name, terms in (("one", known_velocity), ("two", known_double_velocity)):
        twin = box_twin(*spaces_of(3, 1), dt=0.05, known_terms=terms, weights=np.zeros(3 * 14))
        out = np.zeros(3)
        twin._kernels.rhs(
            s, a, twin.get_weights(), twin._constants, out, twin._kernels.kernel_scratch(twin._constants)
        )
        results[name] = (twin._kernels.__name__, out[0])
    assert results["one"][0] != results["two"][0] and (results["one"][1], results["two"][1]) == (0.5, 1.0)
    env = dict(os.environ, SB3_TWINNING_CACHE_DIR=str(tmp_path))
    probe = KNOWN_PROBE.format(tests=str(Path(__file__).parent))
    for name in ("one", "two", "one"):  # the second "one" finds the first's module in the cache
        out = subprocess.run(
            [sys.executable, "-c", probe, name], env=env, capture_output=True, text=True, check=True
        )
        found = json.loads(out.stdout.strip().splitlines()[-1])
        assert (found["module"], found["rhs0"]) == results[name]


def test_the_generated_path_keys_known_terms_too():
    """A system on the generated path (not the box twin) with other known terms gets another source key."""
    import dataclasses

    from sb3_twinning.twins.box import box_system
    from sb3_twinning.twins.codegen import source_key
    from sb3_twinning.twins.reward import PolynomialReward

    model, reward = box_model(3, 1), PolynomialReward(np.ones(3), np.ones(1)).initial()
    one = dataclasses.replace(box_system(3, 1, known_velocity), generic=False)
    two = dataclasses.replace(box_system(3, 1, known_double_velocity), generic=False)
    assert source_key(one, model, reward) != source_key(two, model, reward)


GAIN = 1.0


def known_gain(s, c):
    """Known terms that read a module constant."""
    return [GAIN * s[1], 0, 0]


def test_the_callable_identity_covers_globals_arrays_and_is_free_of_addresses():
    """What a known-terms function reads is part of its identity: a module constant it names, an array it
    closes over (beyond what a repr shows); an object's memory address is not (it differs between
    processes)."""
    import functools

    from sb3_twinning.twins.codegen import callable_identity

    global GAIN
    before = callable_identity(known_gain)
    GAIN = 2.0
    try:
        assert callable_identity(known_gain) != before
    finally:
        GAIN = 1.0
    assert callable_identity(known_gain) == before

    def scaled(s, c, scale):
        return [scale[0] * s[1], 0, 0]

    big = np.zeros(5000)
    other = big.copy()
    other[2500] = 1.0  # the repr of both arrays is "array([0., 0., ..., 0.])"
    assert repr(big) == repr(other)
    assert callable_identity(functools.partial(scaled, scale=big)) != callable_identity(
        functools.partial(scaled, scale=other)
    )
    assert callable_identity(functools.partial(scaled, scale=object())) == callable_identity(
        functools.partial(scaled, scale=object())
    )
