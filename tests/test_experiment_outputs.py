"""Records, statistics, figures and the report, on synthetic per-seed results."""

from __future__ import annotations

import numpy as np
import pytest

from sb3_twinning.experiments import figures
from sb3_twinning.experiments.cases import CASES
from sb3_twinning.experiments.records import EPISODE_FIELDS, episode_reaching, load_case, mean_ci
from sb3_twinning.experiments.report import overtaking_episode, summary_rows, write_report
from sb3_twinning.experiments.runner import Job, write_npz_atomic

EPISODES, N_CYCLES = 60, 30


def synthetic_run(seed: int, rate: float, final: float) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    ep = np.arange(EPISODES)
    reward = -30 + (30 + final) * (1 - np.exp(-rate * ep)) + rng.normal(0, 0.5, EPISODES)
    arrays = {key: rng.uniform(size=EPISODES) for key in EPISODE_FIELDS}
    arrays["reward"] = reward
    arrays["assimilation_cost"] = 10.0 ** (-3 * ep / 50)
    t = np.linspace(0, 1.5, 121)
    state = np.zeros((121, 6))
    state[:, 4] = 1 - np.exp(-4 * t)
    arrays.update(
        flight_time=t,
        flight_state=state,
        flight_cycle_state=state[::4][: N_CYCLES + 1],
        flight_actions=np.full((N_CYCLES, 3), 0.5),
        buffer_real=rng.normal(size=(5, N_CYCLES + 1, 6)),
        buffer_virtual=rng.normal(size=(5, N_CYCLES + 1, 6)),
    )
    return arrays


@pytest.fixture()
def case2(tmp_path):
    specs = {"model_free": (0.05, -8.0), "model_based": (0.02, -15.0), "rt_max_variance": (0.2, -4.0)}
    for method, (rate, final) in specs.items():
        for seed in range(4):
            write_npz_atomic(
                Job("case2", method, seed, EPISODES).path(tmp_path), synthetic_run(seed, rate, final)
            )
    return tmp_path, load_case(tmp_path, "case2")


def test_load_and_summarise(case2):
    _, results = case2
    assert set(results) == {"model_free", "model_based", "rt_max_variance"}
    assert results["model_free"]["reward"].shape == (4, EPISODES)
    rows = {r["method"]: r for r in summary_rows(results)}
    assert rows["rt_max_variance"]["final_mean"] == pytest.approx(-4.0, abs=0.5)
    assert 5 < rows["rt_max_variance"]["episode_90"] < 20  # 90 % of a rate-0.2 exponential: ~ln(10)/0.2
    assert rows["model_free"]["episode_90"] is None  # never reaches the best final value


def test_claims_follow_the_data(case2):
    _, results = case2
    lines = CASES["case2"].claims(results)
    assert lines and all("HOLDS" in line for line in lines)
    assert not any("DOES NOT HOLD" in line for line in lines)
    swapped = {"model_free": results["model_based"], "model_based": results["model_free"]}
    assert any("DOES NOT HOLD" in line for line in CASES["case2"].claims(swapped))


def test_figures_and_report(case2):
    out, results = case2
    paths = [
        figures.plot_rewards(results, out / "f" / "rewards.png", "case 2"),
        figures.plot_fractions(results, out / "f" / "fractions.png", "case 2"),
        figures.plot_assimilation(results, out / "f" / "jp.png"),
        figures.plot_q(results, out / "f" / "q.png"),
        figures.plot_buffer_scatter(results["rt_max_variance"], out / "f" / "buffer.png", "buffer"),
        figures.plot_flight(results["rt_max_variance"], out / "f" / "flight.png", "flight"),
        figures.plot_paths(results, out / "f" / "paths.png", "paths"),
    ]
    assert all(p.stat().st_size > 10_000 for p in paths)
    report = write_report(out / "report.md", {"case2": results}, {"case2": paths}, CASES)
    text = report.read_text()
    assert "| rt_max_variance |" in text and "HOLDS" in text and "f/rewards.png" in text


def test_statistics():
    values = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, np.nan]])
    mean, lo, hi = mean_ci(values)
    np.testing.assert_allclose(mean, [3.0, 3.0])
    assert lo[0] < 3.0 < hi[0] and hi[0] - lo[0] == pytest.approx(2 * 4.303 * 2 / np.sqrt(3), rel=1e-3)
    assert episode_reaching(np.array([-10, -5, -2, -1.0]), -10, -1) == 4  # threshold −1.9
    assert episode_reaching(np.array([-10, -9.0]), -10, -1) is None
    lead = np.tile(np.linspace(-10, 0, 40), (2, 1))
    assert overtaking_episode(lead, np.full((2, 40), -5.0)) == 23  # trailing 5-mean of episodes 19–23 > −5


def test_missing_results_raise(tmp_path):
    with pytest.raises(FileNotFoundError, match="case9"):
        load_case(tmp_path, "case9")
