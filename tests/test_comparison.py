"""The comparisons with rl-zoo3's peers (``sb3-twinning reproduce pendulum``): one job's record and progress,
the summary's thresholds and time ratios, record validation, and the study as a configuration of the one
framework."""

from __future__ import annotations

import numpy as np
import pytest

from sb3_twinning.experiments.comparison import (
    PENDULUM,
    first_crossing,
    own_model_free,
    report_markdown,
    summary,
)
from sb3_twinning.experiments.protocols import PeriodicEvaluation
from sb3_twinning.experiments.runner import Job
from sb3_twinning.experiments.study import Budget, Method, StudyJobs

JOBS = StudyJobs({PENDULUM.name: PENDULUM.study})


def test_the_pendulum_study_is_a_configuration_of_the_framework():
    study = PENDULUM.study
    assert isinstance(study.protocol, PeriodicEvaluation) and study.budget.amount == 20_000
    assert {m.env for m in study.methods.values()} == {"Pendulum-v1"}
    assert [m.algorithm for m in study.methods.values()] == ["rtddpg", "rttd3", "ddpg", "td3", "sac"]
    assert own_model_free(PENDULUM) == {"rtddpg": "ddpg", "rttd3": "td3"}  # from the registry
    assert [j.path(".").name for j in study.jobs(1, 1200, ["rtddpg"])] == ["seed_000_steps1200.npz"]


def test_an_rt_job_reports_every_step_it_learnt_and_its_overshoot_does_not_carry():
    """RT learns whole 200-step episodes, so the chunk to 500 steps ends at 600: the progress must say 600,
    and the next chunk still ends at the next point, 1000 (not at 600 + 500)."""
    ticks: list[int] = []

    class Sink:
        def put(self, n: int) -> None:
            ticks.append(n)

    job = Job("pendulum", "rtddpg", 0, 1200, "steps")
    arrays = JOBS(job, Sink())
    assert ticks == [600, 400, 200] and sum(ticks) == job.budget
    np.testing.assert_array_equal(arrays["eval_steps"], [600, 1000, 1200])
    assert np.all(np.isfinite(arrays["eval_return"])) and np.all(arrays["eval_return"] < 0)
    assert np.all(np.diff(arrays["train_seconds"]) > 0)
    JOBS.check(job, arrays)
    np.testing.assert_array_equal(arrays["eval_points"], [500, 1000, 1200])
    with pytest.raises(
        ValueError, match=r"points \[500, 1000, 1200\], the protocol's .* 2000 steps are \[500"
    ):
        JOBS.check(Job("pendulum", "rtddpg", 0, 2000, "steps"), arrays)


class _LongEpisodes:
    """A model whose every ``learn`` runs to the end of a 700-step episode (longer than ``every``)."""

    num_timesteps = 0

    def learn(self, total_timesteps: int, reset_num_timesteps: bool) -> None:
        assert not reset_num_timesteps and total_timesteps > 0
        target = self.num_timesteps + total_timesteps
        self.num_timesteps = -(-target // 700) * 700

    def predict(self, obs: np.ndarray, deterministic: bool) -> tuple[np.ndarray, None]:
        return np.zeros(1, dtype=np.float32), None


def test_an_overshot_point_is_evaluated_again_and_every_run_has_one_evaluation_per_point():
    protocol = PeriodicEvaluation(every=500, episodes=1, seed=0)
    method = Method("rtddpg", "Pendulum-v1")
    arrays = protocol.train(_LongEpisodes(), method, Budget(2000, "steps"), None)
    np.testing.assert_array_equal(protocol.grid(2000), [500, 1000, 1500, 2000])
    np.testing.assert_array_equal(arrays["eval_points"], [500, 1000, 1500, 2000])
    np.testing.assert_array_equal(arrays["eval_steps"], [700, 1400, 2100, 2100])  # 2000: already past
    assert arrays["train_seconds"][3] == arrays["train_seconds"][2]  # no training for the overshot point
    protocol.check(arrays, method, Budget(2000, "steps"))
    np.testing.assert_array_equal(protocol.grid(1200), [500, 1000, 1200])
    np.testing.assert_array_equal(protocol.grid(300), [300])


@pytest.mark.parametrize(
    ("points", "steps", "match"),
    [
        (
            None,
            [600, 1200],
            r"missing fields \['eval_points'\]",
        ),  # a record of the protocol before its points
        (
            [500, 1000],
            [600, 1200],
            r"points \[500, 1000\], the protocol's .* 1200 steps are \[500, 1000, 1200\]",
        ),
        ([600, 1200], [600, 1200], r"points \[600, 1200\]"),  # chunks that drifted
        ([500, 1000, 1200], [400, 1000, 1200], "evaluation 0 at 400 steps, before its point 500"),
    ],
)
def test_a_record_off_the_protocols_points_is_refused(points, steps, match):
    steps = np.asarray(steps, dtype=float)
    arrays = {"eval_steps": steps, "eval_return": -steps, "eval_std": 0 * steps, "train_seconds": steps / 100}
    if points is not None:
        arrays["eval_points"] = np.asarray(points, dtype=float)
    with pytest.raises(ValueError, match=match):
        PENDULUM.protocol.check(arrays, PENDULUM.study.methods["rtddpg"], Budget(1200, "steps"))


def _record(returns, seconds_per_step, steps=(500, 1000, 1500)):
    returns = np.atleast_2d(np.asarray(returns, dtype=float))
    steps = np.tile(np.asarray(steps, dtype=float), (len(returns), 1))
    return {
        "eval_steps": steps,
        "eval_points": steps,
        "eval_return": returns,
        "train_seconds": steps * seconds_per_step,
    }


def test_summary_thresholds_use_the_seed_mean_and_time_ratios_their_own_model_free():
    results = {
        # seed mean −700, −300, −150: −400 first at 1000, −200 at 1500
        "rtddpg": _record([[-900, -400, -100], [-500, -200, -200]], 0.008),
        "ddpg": _record([[-1200, -1000, -150], [-1200, -900, -190]], 0.005),
    }
    rows = {r["method"]: r for r in summary(results, (-400.0, -200.0), {"rtddpg": "ddpg"})}
    assert (rows["rtddpg"]["steps_to_400"], rows["rtddpg"]["steps_to_200"]) == (1000, 1500)
    assert rows["ddpg"]["steps_to_400"] == 1500 and rows["ddpg"]["steps_to_200"] == 1500
    assert rows["rtddpg"]["final_mean"] == pytest.approx(-150) and rows["rtddpg"]["final_std"] > 0
    assert rows["rtddpg"]["time_ratio_to_own_model_free"] == pytest.approx(1.6)
    assert rows["ddpg"]["time_ratio_to_own_model_free"] is None
    assert first_crossing(np.array([1.0, 2.0]), np.array([-900.0, -500.0]), -400.0) is None


def test_one_seed_has_no_spread_in_the_comparison_either(tmp_path):
    """As in the cases' report: "± —", never "± 0.0"."""
    results = {"rtddpg": _record([[-900, -400, -100]], 0.008), "ddpg": _record([[-1200, -900, -150]], 0.005)}
    rows = summary(results, PENDULUM.thresholds, {"rtddpg": "ddpg"})
    assert all(np.isnan(r["final_std"]) for r in rows)
    text = report_markdown(PENDULUM, rows, tmp_path / "figures" / "evaluation.png", tmp_path)
    assert "| -100.0 ± — |" in text and "| -150.0 ± — |" in text and "± 0.0" not in text
