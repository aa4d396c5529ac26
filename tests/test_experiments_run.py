"""End-to-end smoke runs of the experiment pipeline at a tiny budget: jobs, records, CLI, report."""

from __future__ import annotations

import numpy as np
import pytest
from runner_jobs import TickSink

from sb3_twinning.envs.fwmav.config import FWMAVConfig
from sb3_twinning.envs.fwmav.twin import FWMAVTwin
from sb3_twinning.envs.fwmav.twin_io import save_twin
from sb3_twinning.experiments.cases import CASES, OFFLINE_TWIN, build_model, canonical_jobs, run_job
from sb3_twinning.experiments.cli import main
from sb3_twinning.experiments.records import EPISODE_FIELDS, load_case
from sb3_twinning.experiments.runner import Job
from sb3_twinning.hyperparams import default_path
from sb3_twinning.hyperparams.reader import load_hyperparams

EPISODES = 7  # 5 GP bootstrap episodes + 2 learned ones


@pytest.mark.parametrize("method", ["model_free", "model_based", "rt_max_variance"])
def test_job_records_every_field(method):
    sink = TickSink()
    arrays = run_job(Job("case2", method, 0, EPISODES), sink)
    assert sum(sink.ticks) == EPISODES
    for key in EPISODE_FIELDS:
        assert arrays[key].shape == (EPISODES,), key
    assert np.all(np.isfinite(arrays["reward"])) and np.all(arrays["reward"] < 0)
    assert np.isfinite(arrays["mean_q"][-1]) == (method != "model_based")  # DDPG updates ran at the end
    if method == "model_free":
        assert np.all(arrays["live_model_free"] == 1) and np.all(np.isnan(arrays["j_live"]))
    else:
        assert np.all(np.isfinite(arrays["j_live"])) and np.all(np.isfinite(arrays["assimilation_cost"]))
        assert arrays["buffer_real"].shape == arrays["buffer_virtual"].shape == (5, 31, 6)
    if method == "model_based":
        assert np.all(arrays["live_model_free"] == 0)
    assert (
        arrays["flight_state"].shape[0] == arrays["flight_time"].shape[0] == 30 * FWMAVConfig().substeps + 1
    )
    assert arrays["flight_actions"].shape == (30, 3)


def test_biased_case_uses_the_given_twin_and_biased_drone(tmp_path):
    twin_file = tmp_path / OFFLINE_TWIN
    given = FWMAVTwin("M3", FWMAVConfig(), seed=1)
    save_twin(given, twin_file)
    model = build_model(CASES["case3"].methods["rt_mass_bias"], 0, twin_file)
    assert model.env.get_attr("config")[0].mass_scale == pytest.approx(1.33)
    np.testing.assert_allclose(model.twin.get_weights(), given.get_weights())
    arrays = run_job(Job("case3", "rt_mass_bias", 0, EPISODES), None, twin_file=twin_file)
    assert np.all(np.isfinite(arrays["reward"]))
    with pytest.raises(ValueError, match="offline twin file"):
        run_job(Job("case3", "rt_cop_bias", 0, EPISODES), None, twin_file=None)


def test_unknown_job_and_budget():
    with pytest.raises(ValueError, match="unknown job"):
        run_job(Job("case2", "nope", 0, EPISODES), None)
    with pytest.raises(ValueError, match="bootstrap"):
        run_job(Job("case2", "model_free", 0, 5), None)


def test_reproduce_writes_records_figures_and_report(tmp_path, capsys):
    argv = f"reproduce case2 --seeds 1 --episodes {EPISODES} --out {tmp_path} --workers 1".split()
    main(argv)
    results = load_case(tmp_path, "case2")
    assert set(results) == set(CASES["case2"].methods)
    report = (tmp_path / "report.md").read_text()
    assert "| rt_min_error |" in report and "rewards.png" in report
    assert (tmp_path / "case2" / "figures" / "rewards.png").stat().st_size > 10_000
    assert "rt_max_variance" in capsys.readouterr().out
    record = Job("case2", "model_free", 0, EPISODES).path(tmp_path)
    mtime = record.stat().st_mtime_ns
    main(argv)
    assert record.stat().st_mtime_ns == mtime  # resumed, not re-run


def test_train_from_yaml(tmp_path, capsys):
    main(
        [
            "train",
            "--conf",
            str(default_path("ddpg")),
            "--algo",
            "ddpg",
            "--episodes",
            str(EPISODES),
            "--save",
            str(tmp_path / "m"),
        ]
    )
    assert (tmp_path / "m.zip").exists() and "last-10 mean" in capsys.readouterr().out


def test_hyperparams_are_parsed():
    params = load_hyperparams(default_path("rtddpg"), "FWMAV-v0", 3)
    assert params["policy_kwargs"]["net_arch"] == {"pi": [], "qf": [256, 256]}
    assert params["train_freq"] == (1, "episode") and params["action_noise"]._sigma[0] == pytest.approx(0.1)
    with pytest.raises(ValueError, match="no entry"):
        load_hyperparams(default_path("rtddpg"), "CartPole-v1", 1)


def test_bad_cli_arguments(capsys):
    with pytest.raises(SystemExit) as caught:
        main(["reproduce", "case9"])
    assert caught.value.code == 2
    with pytest.raises(SystemExit) as caught:
        main(["reproduce", "case1", "--episodes", "3"])
    assert caught.value.code == 2 and "--episodes 3" in capsys.readouterr().err


def test_case_notes_explain_the_cop_bias():
    (note,) = CASES["case3"].notes()
    assert note.startswith("- rt_cop_bias") and "can trim it" in note and "A_off = -0.093°" in note
    assert CASES["case1"].notes() == []


def test_identical_trainings_run_once():
    jobs = [Job(c, m, s, EPISODES) for c in CASES for m in CASES[c].methods for s in range(2)]
    unique, alias = canonical_jobs(jobs)
    # case 2's baselines are case 1's, the tuned DDPG baseline too
    shared = {"model_free": "ddpg", "td3": "td3", "sac": "sac", "model_free_tuned": "ddpg_tuned"}
    assert alias == {
        Job("case2", m, s, EPISODES): Job("case1", source, s, EPISODES)
        for m, source in shared.items()
        for s in range(2)
    }
    assert len(unique) == len(jobs) - 8
