"""Assimilation buffer D_A: eq. (7) max-variance and min-error replacement."""

import numpy as np
import pytest

from sb3_twinning.common.assimilation_buffer import AssimilationBuffer, buffer_variance
from sb3_twinning.common.trajectories import Trajectories


def traj(level: float, n_steps: int = 4) -> Trajectories:
    states = np.full((n_steps + 1, 2), level)
    return Trajectories(states, np.zeros((n_steps, 1)))


def test_variance_is_eq_7():
    states = np.stack([traj(0.0).states[0], traj(2.0).states[0]])
    # S̄ = 1; each (S̄ − S_i) has 5 × 2 entries of ±1: Σ Tr = 20, n_A = n_e N_c = 2 × 4
    assert buffer_variance(states) == pytest.approx(20.0 / 8.0)


def test_fills_then_max_variance_keeps_the_most_diverse():
    buffer = AssimilationBuffer(3, "max_variance")
    assert [buffer.add(traj(x), 1.0) for x in (0.0, 1.0, 2.0)] == [True, True, True]
    assert not buffer.add(traj(1.0), 1.0)  # a copy of the mean adds no diversity
    assert sorted(buffer.trajectories().states[:, 0, 0]) == [0.0, 1.0, 2.0]
    assert buffer.add(traj(10.0), 1.0)  # an outlier enters; ξ{0, 1, 10} > ξ{0, 2, 10} > ξ{1, 2, 10}
    assert sorted(buffer.trajectories().states[:, 0, 0]) == [0.0, 1.0, 10.0]
    assert len(buffer) == 3


def test_min_error_keeps_the_lowest_costs():
    buffer = AssimilationBuffer(2, "min_error")
    buffer.add(traj(0.0), 5.0)
    buffer.add(traj(1.0), 3.0)
    assert not buffer.add(traj(2.0), 9.0)
    assert buffer.add(traj(3.0), 1.0)
    assert sorted(buffer.costs) == [1.0, 3.0]
    assert sorted(buffer.trajectories().states[:, 0, 0]) == [1.0, 3.0]


@pytest.mark.parametrize("strategy", ["max_variance", "min_error"])
def test_strategies_differ_on_the_same_stream(strategy):
    buffer = AssimilationBuffer(2, strategy)
    for level, cost in ((0.0, 1.0), (0.1, 2.0), (5.0, 50.0)):
        buffer.add(traj(level), cost)
    kept = sorted(buffer.trajectories().states[:, 0, 0])
    assert kept == ([0.0, 5.0] if strategy == "max_variance" else [0.0, 0.1])


def test_bad_input():
    with pytest.raises(ValueError, match="strategy"):
        AssimilationBuffer(3, "random")
    with pytest.raises(ValueError, match="capacity"):
        AssimilationBuffer(0)
    buffer = AssimilationBuffer(2)
    with pytest.raises(ValueError, match="finite"):
        buffer.add(traj(0.0), float("nan"))
    buffer.add(traj(0.0), 1.0)
    with pytest.raises(ValueError, match="dimensions 3/1 differ from the buffer's 2/1"):
        buffer.add(Trajectories(np.zeros((5, 3)), np.zeros((4, 1))), 1.0)
    with pytest.raises(ValueError, match="one trajectory"):
        buffer.add(Trajectories(np.zeros((2, 5, 2)), np.zeros((2, 4, 1))), 1.0)
    with pytest.raises(ValueError, match="empty"):
        AssimilationBuffer(2).trajectories()


def test_episodes_of_any_length_are_kept_and_padded():
    """An early-ended episode joins the buffer; the batch pads it (last state repeated) and says its length."""
    buffer = AssimilationBuffer(3)
    buffer.add(traj(1.0, n_steps=4), 1.0)
    buffer.add(traj(2.0, n_steps=2), 1.0)
    data = buffer.trajectories()
    assert data.states.shape == (2, 5, 2) and data.lengths.tolist() == [4, 2]
    np.testing.assert_array_equal(data.states[1, 3:], np.full((2, 2), 2.0))
    assert [len(b.actions[0]) for b in data.by_length()] == [4, 2]
    assert data.windows(2).states.shape == (3, 3, 2)  # two windows of the long episode, one of the short
    short = buffer.trajectories().windows(3)  # 3 + 1 steps of the long one, the short one whole
    assert short.lengths.tolist() == [3, 1, 2]
