"""ADAM loops of the twin: weight recovery, divergence handling, policy optimisation, state, save/load."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from sb3_twinning.common.gp_actions import gp_action_sequences
from sb3_twinning.common.trajectories import Trajectories
from sb3_twinning.common.twin_policies import LinearTanhPolicy
from sb3_twinning.envs.fwmav.config import FWMAVConfig
from sb3_twinning.envs.fwmav.twin import FWMAVTwin
from sb3_twinning.envs.fwmav.twin_io import load_twin, save_twin
from sb3_twinning.experiments.model_selection import COLUMNS, FitSettings, run
from sb3_twinning.twins.calibration import calibrate
from sb3_twinning.twins.polynomial import TwinDivergenceError

CFG = FWMAVConfig()
LOW, HIGH = np.array(CFG.action_low), np.array(CFG.action_high)
#: A synthetic M2 system: thrust −1.2 g â_φ with linear drag, β tilts forward, A_off pitches slowly.
TRUE_M2 = np.array(
    [[0.0, 0.3, 0.0, -0.4, 0.0, 0.0], [-1.2, 0.0, 0.05, 0.0, -0.4, 0.0], [0.0, 0.02, 0.1, 0.0, 0.0, -0.02]]
).ravel()


def _synthetic_data(twin: FWMAVTwin, n: int, seed: int = 0) -> Trajectories:
    """Open-loop GP episodes of ``twin`` from random initial velocities (they decorrelate q from A_off)."""
    rng = np.random.default_rng(seed)
    states = np.zeros((n, CFG.n_cycles + 1, 6))
    states[:, 0, :3] = rng.normal(0.0, 0.5, (n, 3))
    return twin.simulate(Trajectories(states, gp_action_sequences(rng, n, CFG.n_cycles, LOW, HIGH)))


def _staged_fit(twin: FWMAVTwin, data: Trajectories, schedule: tuple) -> None:
    for lr, n_iter in schedule:
        twin.lr = lr
        report = twin.fit(data, n_iter)
        assert not report.diverged


def test_fit_recovers_the_weights_of_a_synthetic_system():
    data = _synthetic_data(FWMAVTwin("M2", CFG, weights=TRUE_M2), 20)
    twin = FWMAVTwin("M2", CFG, seed=1, alpha_p=0.0)  # near-zero start
    start_error = np.max(np.abs(twin.get_weights() - TRUE_M2))
    _staged_fit(twin, data, ((0.05, 200), (0.02, 300), (0.01, 300), (0.005, 300), (0.002, 400), (0.001, 500)))
    assert start_error > 1.0
    assert np.max(np.abs(twin.get_weights() - TRUE_M2)) < 1e-2
    assert twin.assimilation_cost(data) < 1e-3


@pytest.mark.slow
def test_fit_recovers_m3_weights_from_a_perturbed_start():
    rng = np.random.default_rng(2)
    true_w = np.concatenate(
        [TRUE_M2.reshape(3, 6)[:, :3], rng.normal(0, 0.05, (3, 7)), TRUE_M2.reshape(3, 6)[:, 3:]], 1
    )
    data = _synthetic_data(FWMAVTwin("M3", CFG, weights=true_w.ravel()), 20, seed=3)
    twin = FWMAVTwin("M3", CFG, weights=true_w.ravel() + rng.normal(0, 0.05, 39), alpha_p=0.0)
    _staged_fit(twin, data, ((0.01, 2000), (0.003, 3000), (0.001, 5000)))
    assert np.max(np.abs(twin.get_weights() - true_w.ravel())) < 2e-2


def test_fit_lowers_the_cost_and_reports_each_iteration():
    data = _synthetic_data(FWMAVTwin("M2", CFG, weights=TRUE_M2), 5)
    twin = FWMAVTwin("M2", CFG, seed=0)
    report = twin.fit(data, 50)
    assert report.costs.shape == (51,) and np.all(np.isfinite(report.costs))
    assert report.costs[-1] < 0.2 * report.costs[0]
    assert twin.assimilation_cost(data) == pytest.approx(report.costs[-1])


def test_diverging_start_is_pulled_back_and_reported():
    data = _synthetic_data(FWMAVTwin("M2", CFG, weights=TRUE_M2), 3)
    wild = np.random.default_rng(0).normal(0.0, 3.0, 57)
    twin = FWMAVTwin("M4", CFG, weights=wild)
    assert twin.assimilation_cost(data) == np.inf
    report = twin.fit(data, 5)
    assert report.n_rejected > 0 and not report.diverged
    assert np.all(np.isfinite(twin.get_weights())) and np.all(np.isfinite(report.costs))
    assert np.isfinite(twin.assimilation_cost(data))


def test_diverging_steps_are_rejected_and_never_reach_the_weights():
    data = _synthetic_data(FWMAVTwin("M2", CFG, weights=TRUE_M2), 3)
    twin = FWMAVTwin("M4", CFG, seed=0, lr=50.0)  # absurd steps: quadratic state terms blow up
    report = twin.fit(data, 10)
    assert report.n_rejected > 0
    assert np.all(np.isfinite(twin.get_weights())) and np.all(np.isfinite(report.costs))
    assert len(report.costs) == 1 + 10 - report.n_rejected


class _PoisonedBackward:
    """The twin's compiled kernels, but the backward passes with the given call numbers return a
    non-finite gradient: a finite cost whose adjoint overflowed."""

    def __init__(self, kernels: object, bad_calls: set[int]) -> None:
        self._kernels, self._bad, self.calls = kernels, bad_calls, 0

    def __getattr__(self, name: str) -> object:
        return getattr(self._kernels, name)

    def _poison(self) -> bool:
        self.calls += 1
        return self.calls in self._bad

    def backward_open(self, *args: object) -> np.ndarray:
        grad = self._kernels.backward_open(*args)
        if self._poison():
            grad[0] = np.nan
        return grad

    def backward_closed(self, *args: object) -> tuple[np.ndarray, np.ndarray]:
        w_bar, b_bar = self._kernels.backward_closed(*args)
        if self._poison():
            w_bar[0, 0] = np.inf
        return w_bar, b_bar


def test_non_finite_gradient_with_finite_cost_is_rejected_not_raised(monkeypatch):
    data = _synthetic_data(FWMAVTwin("M2", CFG, weights=TRUE_M2), 3)
    twin = FWMAVTwin("M2", CFG, seed=0)
    assert np.isfinite(twin.assimilation_cost(data))
    kernels = twin._kernels
    monkeypatch.setattr(twin, "_kernels", _PoisonedBackward(kernels, {1, 4}))
    report = twin.fit(data, 5)  # the first gradient and the second proposal's are not finite
    assert twin._kernels.calls == 7 and report.n_rejected == 2 and not report.diverged
    assert len(report.costs) == 1 + 5 - 1 and np.all(np.isfinite(report.costs))
    assert np.all(np.isfinite(twin.get_weights()))
    monkeypatch.setattr(twin, "_kernels", _PoisonedBackward(kernels, {1}))
    assert twin.assimilation_gradient(data) == (np.inf, None)


def test_non_finite_policy_gradient_is_rejected_not_raised(monkeypatch):
    twin = FWMAVTwin("M2", CFG, weights=TRUE_M2)
    policy = LinearTanhPolicy(np.zeros((3, 6)), np.zeros(3), LOW, HIGH)
    monkeypatch.setattr(twin, "_kernels", _PoisonedBackward(twin._kernels, {1, 3}))
    same, report = twin.optimize_policy(policy, 3)  # the starting gradient is not finite
    assert report.diverged and report.costs.shape == (1,)
    np.testing.assert_array_equal(same.params, policy.params)
    improved, report = twin.optimize_policy(policy, 3)  # call 3 = the first proposal's gradient
    assert not report.diverged and report.n_rejected == 1 and report.costs.shape == (3,)
    assert np.all(np.isfinite(improved.params))


def test_fit_state_round_trip_continues_identically():
    data = _synthetic_data(FWMAVTwin("M2", CFG, weights=TRUE_M2), 3)
    twin = FWMAVTwin("M3", CFG, seed=0)
    twin.fit(data, 5)
    state = twin.get_state()
    twin.fit(data, 5)
    expected = twin.get_weights()
    twin.set_state(state)
    twin.fit(data, 5)
    np.testing.assert_array_equal(twin.get_weights(), expected)


def test_optimize_policy_lowers_the_control_cost():
    twin = FWMAVTwin("M2", CFG, weights=TRUE_M2)
    policy = LinearTanhPolicy(np.zeros((3, 6)), np.zeros(3), LOW, HIGH)
    improved, report = twin.optimize_policy(policy, 30)
    assert report.costs.shape == (31,) and report.n_rejected == 0 and not report.diverged
    assert twin.policy_cost(improved) == pytest.approx(report.costs[-1])
    assert report.costs[-1] < 0.5 * report.costs[0]
    np.testing.assert_array_equal(policy.params, np.zeros(21))  # the input is not modified


def test_diverging_policy_rollout_raises_and_costs_inf():
    twin = FWMAVTwin("M4", CFG, weights=np.random.default_rng(0).normal(0.0, 3.0, 57))
    policy = LinearTanhPolicy(np.zeros((3, 6)), np.zeros(3), LOW, HIGH)
    assert twin.policy_cost(policy) == np.inf
    assert twin.policy_gradient(policy) == (np.inf, None)
    with pytest.raises(TwinDivergenceError, match="diverged in cycle"):
        twin.rollout(policy)
    _, report = twin.optimize_policy(policy, 3)
    assert report.diverged


def test_save_load_round_trip(tmp_path):
    twin = FWMAVTwin("M3", CFG, seed=4, init_scale=0.02, substeps=4, alpha_p=1e-4)
    path = tmp_path / "m3.json"
    save_twin(twin, path)
    content = json.loads(path.read_text())
    assert (
        content["model"] == "M3"
        and len(content["features"]) == 13
        and np.shape(content["weights"]) == (3, 13)
    )
    assert content["features"][0] == "A_phi" and set(content["scaling"]) == {"action", "velocity", "output"}
    loaded = load_twin(path)
    np.testing.assert_array_equal(loaded.get_weights(), twin.get_weights())
    assert loaded.substeps == 4 and loaded.alpha_p == 1e-4
    data = _synthetic_data(FWMAVTwin("M2", CFG, weights=TRUE_M2), 2)
    assert loaded.assimilation_cost(data) == twin.assimilation_cost(data)
    content["features"][0] = "beta"
    path.write_text(json.dumps(content))
    with pytest.raises(ValueError, match="feature names"):
        load_twin(path)
    path.write_text(json.dumps({"format": "something else"}))
    with pytest.raises(ValueError, match="not a twin file"):
        load_twin(path)


def test_calibrate_decays_the_rate_and_restores_it():
    data = _synthetic_data(FWMAVTwin("M2", CFG, weights=TRUE_M2), 5)
    twin = FWMAVTwin("M2", CFG, seed=0, lr=0.02)
    report = calibrate(twin, data, n_iter=100, lr=0.05, lr_final=0.005, blocks=4)
    assert twin.lr == 0.02 and report.costs.shape == (101,) and not report.diverged
    assert report.costs[-1] < 0.2 * report.costs[0]
    with pytest.raises(ValueError, match="lr_final"):
        calibrate(twin, data, n_iter=100, lr=0.01, lr_final=0.1)


def test_model_selection_smoke(tmp_path):
    rows = run(
        tmp_path, models=("M1", "M3"), n_trajectories=6, n_train=3, settings=FitSettings(n_iter=40), jobs=1
    )
    with open(tmp_path / "table.csv") as fh:
        table = list(csv.DictReader(fh))
    assert [r["model"] for r in table] == ["M1", "M3"] and [r["n_weights"] for r in table] == ["30", "39"]
    assert set(COLUMNS) == set(table[0]) and all(-1 <= r["rho_theta"] <= 1 for r in rows)
    for name in (
        "weights_M1.json",
        "weights_M3.json",
        "fig4_trajectories.png",
        "fig5_scatter.png",
        "database.npz",
    ):
        assert (tmp_path / name).stat().st_size > 0
    assert load_twin(tmp_path / "weights_M3.json").model.n_weights == 39
    with pytest.raises(ValueError, match="unknown model"):
        run(tmp_path, models=("M7",))
