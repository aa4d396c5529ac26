"""End-to-end smoke runs of the experiment pipeline at a tiny budget: jobs, records, CLI, report."""

from __future__ import annotations

import numpy as np
import pytest
from runner_jobs import TickSink

from sb3_twinning.envs.fwmav.config import FWMAVConfig
from sb3_twinning.envs.fwmav.default_twin import nominal_offline_twin
from sb3_twinning.experiments.cli import main
from sb3_twinning.experiments.paper import CASES, PAPER_JOBS
from sb3_twinning.experiments.records import EPISODE_FIELDS, load_case
from sb3_twinning.experiments.runner import Job
from sb3_twinning.experiments.study import build_model, canonical_jobs
from sb3_twinning.hyperparams import default_path
from sb3_twinning.hyperparams.reader import load_hyperparams

EPISODES = 7  # 5 GP bootstrap episodes + 2 learned ones


@pytest.mark.parametrize("method", ["model_free", "model_based", "rt_max_variance"])
def test_job_records_every_field(method):
    sink = TickSink()
    arrays = PAPER_JOBS(Job("case2", method, 0, EPISODES), sink)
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


def test_biased_case_starts_from_the_nominal_twin_on_the_biased_drone():
    """twin_start='offline_nominal': the nominal drone's offline weights and feature scaling, the biased config."""
    model = build_model(CASES["case3"].methods["rt_mass_bias"], 0)
    assert model.env.get_attr("config")[0].mass_scale == pytest.approx(1.33)
    nominal = nominal_offline_twin()
    np.testing.assert_array_equal(model.twin.get_weights(), np.ravel(nominal["weights"]))
    assert list(model.twin.scaling.velocity) == nominal["scaling"]["velocity"]
    assert model.twin.config.mass_scale == pytest.approx(1.33)
    matched = build_model(CASES["case3"].methods["rt_mass_bias_matched_twin"], 0)
    assert not np.array_equal(matched.twin.get_weights(), model.twin.get_weights())  # calibrated on its drone


def test_unknown_job_and_budget():
    with pytest.raises(ValueError, match="unknown job"):
        PAPER_JOBS(Job("case2", "nope", 0, EPISODES), None)
    with pytest.raises(ValueError, match="unknown study"):
        PAPER_JOBS(Job("case9", "rt", 0, EPISODES), None)
    with pytest.raises(ValueError, match="bootstrap"):
        PAPER_JOBS(Job("case2", "model_free", 0, 5), None)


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


def test_case_notes_explain_the_cop_bias_and_the_nominal_twin():
    twin_note, note = CASES["case3"].notes()
    assert note.startswith("- rt_cop_bias") and "can trim it" in note and "A_off = -0.093°" in note
    (case1_note,) = CASES["case1"].notes()
    assert twin_note == case1_note and "ρ x/z/θ = 0.99" in case1_note
    assert CASES["case2"].notes() == []  # no method starts from the nominal offline twin


def test_identical_trainings_run_once():
    jobs = [Job(c, m, s, EPISODES) for c in CASES for m in CASES[c].methods for s in range(2)]
    unique, alias = canonical_jobs(jobs, {name: case.study for name, case in CASES.items()})
    # case 2's baselines are case 1's, the tuned DDPG baseline too
    shared = {"model_free": "ddpg", "td3": "td3", "sac": "sac", "model_free_tuned": "ddpg_tuned"}
    assert alias == {
        Job("case2", m, s, EPISODES): Job("case1", source, s, EPISODES)
        for m, source in shared.items()
        for s in range(2)
    }
    assert len(unique) == len(jobs) - 8
