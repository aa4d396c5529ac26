"""The Pendulum-v1 study (``sb3-twinning reproduce pendulum``): one job's record and progress, the summary's
thresholds and time ratios, and record validation."""

from __future__ import annotations

import numpy as np
import pytest

from sb3_twinning.experiments.pendulum import check_result, first_crossing, run_job, summary
from sb3_twinning.experiments.runner import Job


def test_an_rt_job_reports_every_step_it_learnt():
    """RT learns whole 200-step episodes, so a chunk of 500 steps is 600: the progress must say 600."""
    ticks: list[int] = []

    class Sink:
        def put(self, n: int) -> None:
            ticks.append(n)

    job = Job("pendulum", "rtddpg", 0, 1200)
    arrays = run_job(job, Sink())
    assert ticks == [600, 600] and sum(ticks) == job.episodes
    np.testing.assert_array_equal(arrays["eval_steps"], [600, 1200])
    assert np.all(np.isfinite(arrays["eval_return"])) and np.all(arrays["eval_return"] < 0)
    assert np.all(np.diff(arrays["train_seconds"]) > 0)
    check_result(job, arrays)
    with pytest.raises(ValueError, match="budget is 2000"):
        check_result(Job("pendulum", "rtddpg", 0, 2000), arrays)


def _record(returns, seconds_per_step, steps=(500, 1000, 1500)):
    returns = np.atleast_2d(np.asarray(returns, dtype=float))
    steps = np.tile(np.asarray(steps, dtype=float), (len(returns), 1))
    return {"eval_steps": steps, "eval_return": returns, "train_seconds": steps * seconds_per_step}


def test_summary_thresholds_use_the_seed_mean_and_time_ratios_their_own_model_free():
    results = {
        # seed mean −700, −300, −150: −400 first at 1000, −200 at 1500
        "rtddpg": _record([[-900, -400, -100], [-500, -200, -200]], 0.008),
        "ddpg": _record([[-1200, -1000, -150], [-1200, -900, -190]], 0.005),
    }
    rows = {r["method"]: r for r in summary(results)}
    assert (rows["rtddpg"]["steps_to_400"], rows["rtddpg"]["steps_to_200"]) == (1000, 1500)
    assert rows["ddpg"]["steps_to_400"] == 1500 and rows["ddpg"]["steps_to_200"] == 1500
    assert rows["rtddpg"]["final_mean"] == pytest.approx(-150) and rows["rtddpg"]["final_std"] > 0
    assert rows["rtddpg"]["time_ratio_to_own_model_free"] == pytest.approx(1.6)
    assert rows["ddpg"]["time_ratio_to_own_model_free"] is None
    assert first_crossing(np.array([1.0, 2.0]), np.array([-900.0, -500.0]), -400.0) is None
