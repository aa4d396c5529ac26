"""The termination a generic twin learns from the real episodes (``twins.termination``,
``termination="learned"``): the box of the states they survived, on the sides terminal states crossed."""

from __future__ import annotations

import numpy as np
import pytest
from box_envs import DriftingEnv, LinearBoxEnv
from gymnasium.wrappers import TimeLimit
from test_any_episode import FAST, Rows

from sb3_twinning import RTDDPG
from sb3_twinning.common.trajectories import Trajectories
from sb3_twinning.common.twin_policies import LinearTanhPolicy
from sb3_twinning.twins.box import box_twin, box_twin_factory
from sb3_twinning.twins.reward import SymbolicTermination
from sb3_twinning.twins.termination import TerminationBox


def test_the_box_bounds_only_the_sides_terminal_states_crossed():
    box = TerminationBox(2)
    assert [b.tolist() for b in box.bounds()] == [[-np.inf, -np.inf], [np.inf, np.inf]]
    for y in ([0.1, -1.0], [0.25, 2.0], [-0.2, 0.0]):
        assert box.observe(np.array(y), False) is False  # no terminal state yet: never terminated
    assert box.observe(np.array([0.31, 3.0]), True)  # beyond the survivors in both entries, upper sides
    lower, upper = box.bounds()  # one side explains it: the first of the tie
    assert lower.tolist() == [-np.inf, -np.inf] and upper.tolist() == [0.25, np.inf]
    assert box.observe(np.array([0.1, 4.0]), True)  # crosses only (1, upper), which explains both
    assert box.bounds()[1].tolist() == [np.inf, 2.0]
    assert box.observe(np.array([0.0, 4.5]), False)  # a survivor beyond both: (1, upper) explains none
    assert box.bounds()[1].tolist() == [0.25, np.inf]
    assert box.observe(np.array([-0.4, 0.0]), True)  # the lower side of entry 0
    assert box.bounds()[0].tolist() == [-0.2, -np.inf]
    assert box.observe(np.array([0.0, 0.0]), True) is False  # inside: crosses no side, changes nothing
    with pytest.raises(ValueError, match="2 finite numbers"):
        box.observe(np.array([np.nan, 0.0]), False)
    fresh = TerminationBox(2)
    fresh.set_state(box.get_state())
    assert all(np.array_equal(a, b) for a, b in zip(fresh.bounds(), box.bounds(), strict=True))
    assert fresh.n_terminal == box.n_terminal == 4
    with pytest.raises(ValueError, match="must be \\(n, 2\\)"):
        fresh.set_state({**box.get_state(), "terminal": np.zeros(3)})


def test_the_box_prefers_the_side_every_ending_crosses():
    """A fall crosses |θ| > 0.2 and, often, a velocity the survivors had not reached: the angle's sides are
    bounded, the velocity's are not (one side explains every ending)."""
    rng = np.random.default_rng(0)
    box = TerminationBox(2)  # [θ, θ̇]
    for theta in rng.uniform(-0.19, 0.19, 200):
        box.observe(np.array([theta, 5.0 * theta]), False)
    for sign in (1.0, -1.0, 1.0, -1.0):
        box.observe(np.array([sign * 0.21, sign * 3.0]), True)  # θ̇ beyond every survivor's too
    lower, upper = box.bounds()
    assert np.isfinite([lower[0], upper[0]]).all() and not np.isfinite([lower[1], upper[1]]).any()


def _drifting_twins(termination):
    env = LinearBoxEnv(2, 1)
    twin = box_twin(env.observation_space, env.action_space, dt=0.1, horizon=30, termination=termination)
    rng = np.random.default_rng(0)
    data = Trajectories(rng.uniform(-0.2, 0.2, (3, 11, 2)), rng.uniform(-1, 1, (3, 10, 1)), -np.ones((3, 10)))
    drift = np.zeros(2 * twin.model.n_features)
    drift[0] = 2.0  # dy0/dt = 2 y0 (scaled units): |y0| grows past 0.3
    twin.fit(data, 0)
    twin.set_weights(drift)
    return env, twin


def test_a_learned_box_ends_the_twins_episodes_as_the_same_condition_given():
    """Learned bounds |y0| ≤ 0.3 (and none on y1) give the twin's episodes, J_a and its gradient of the
    condition |y0| > 0.3 given as a SymbolicTermination, to the last bit."""
    env, given = _drifting_twins(SymbolicTermination("beyond", lambda y: abs(y[0]) > 0.3))
    _, learned = _drifting_twins("learned")
    policy = LinearTanhPolicy(
        np.array([[0.3, -0.2]]), np.zeros(1), env.action_space.low, env.action_space.high
    )
    before = learned.rollout(policy)
    assert before.lengths is None  # nothing learned yet: the whole horizon
    steps = (([0.3, 0.0], False), ([-0.3, 5.0], False), ([0.31, 0.0], True), ([-0.31, 0.0], True))
    for y, ended in (*steps, ([0.0, 0.4], True)):  # the last: beyond no bound, inside the survivors' y1
        learned.observe_step(np.array(y), ended)
    assert [b.tolist() for b in learned.termination_box.bounds()] == [[-0.3, -np.inf], [0.3, np.inf]]
    a, b = given.rollout(policy), learned.rollout(policy)
    assert np.all(a.steps < 30) and np.array_equal(a.steps, b.steps) and np.array_equal(a.states, b.states)
    assert given.policy_cost(policy) == learned.policy_cost(policy)
    (cost_a, grad_a), (cost_b, grad_b) = given.policy_gradient(policy), learned.policy_gradient(policy)
    assert grad_a is not None and cost_a == cost_b and np.array_equal(grad_a, grad_b)


def test_the_learned_termination_is_part_of_the_twins_state():
    env, learned = _drifting_twins("learned")
    for y, ended in (([0.3, 0.0], False), ([0.35, 0.0], True)):
        learned.observe_step(np.array(y), ended)
    policy = LinearTanhPolicy(np.zeros((1, 2)), np.zeros(1), env.action_space.low, env.action_space.high)
    _, fresh = _drifting_twins("learned")
    assert fresh.rollout(policy).lengths is None
    fresh.set_state(learned.get_state())
    assert np.array_equal(fresh.rollout(policy).steps, learned.rollout(policy).steps)
    assert fresh.policy_cost(policy) == learned.policy_cost(policy)
    state = learned.get_state()
    del state["termination"]  # the state of a twin that does not learn it
    with pytest.raises(ValueError, match="no learned termination"):
        _drifting_twins("learned")[1].set_state(state)


def test_rt_learns_the_envs_termination_and_a_time_limit_is_not_one(tmp_path):
    """DriftingEnv ends every episode past |x| > 0.6: the twin learns bounds inside it, its own
    episodes stop there and the model-based update runs (without a termination this unstable twin's 50-step
    episodes diverge in every episode); its save keeps them. A TimeLimit's truncation is not a termination."""
    model = RTDDPG(DriftingEnv(), twin_kwargs={"termination": "learned"}, seed=0, **FAST)
    rows = Rows()
    from stable_baselines3.common.logger import Logger

    model.set_logger(Logger(None, [rows]))
    model.learn(60)
    box = model.twin.termination_box
    lower, upper = box.bounds()
    assert box.n_terminal == model.n_real_episodes
    finite = np.concatenate([lower[np.isfinite(lower)], upper[np.isfinite(upper)]])
    assert finite.size >= 1 and np.all(np.abs(finite) <= 0.6)
    episodes = [r for r in rows.rows if "rt/episode" in r]
    assert sum(r["twin/mb_paused"] == 0.0 for r in episodes) >= len(episodes) // 2
    model.save(tmp_path / "rt")
    loaded = RTDDPG.load(tmp_path / "rt", env=DriftingEnv())
    assert all(
        np.array_equal(a, b) for a, b in zip(loaded.twin.termination_box.bounds(), box.bounds(), strict=True)
    )
    limited = RTDDPG(
        TimeLimit(LinearBoxEnv(2, 1), 12), twin_kwargs={"termination": "learned"}, seed=0, **FAST
    )
    limited.learn(4 * 12)
    assert limited.twin.termination_box.n_terminal == 0
    assert [b.tolist() for b in limited.twin.termination_box.bounds()] == [[-np.inf] * 2, [np.inf] * 2]


def test_the_factory_names_the_learned_termination_among_the_known():
    env = LinearBoxEnv(2, 1)
    assert box_twin_factory(env, termination="learned")().termination_box is not None
    assert box_twin_factory(env)().termination_box is None  # not the default (docs/any-env.md)
    with pytest.raises(ValueError, match="known: \\['inverted_pendulum'\\] or 'learned'"):
        box_twin_factory(env, termination="upright")
    with pytest.raises(ValueError, match="'learned' or None"):
        box_twin(env.observation_space, env.action_space, termination="upright")


def test_one_learned_termination_module_serves_every_size():
    """The bounds are data: twins of any (d, m) with the learned termination share one compiled module, as
    those without a termination share theirs."""
    sizes = [(2, 1), (3, 1), (4, 2)]
    learned = {
        box_twin_factory(LinearBoxEnv(d, m), termination="learned")()._kernels.__name__ for d, m in sizes
    }
    never = {box_twin_factory(LinearBoxEnv(d, m))()._kernels.__name__ for d, m in sizes}
    assert len(learned) == len(never) == 1 and learned != never
