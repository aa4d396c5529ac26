"""Case 2's ablation: model-based only without the GP bootstrap and from a 100× wider twin start, run by
``reproduce`` unless ``--no-side-studies``, reported in an "ablation" section of its own."""

from __future__ import annotations

import numpy as np
import pytest
import runner_jobs
from test_experiment_outputs import table_column
from test_experiments_cases import case_results

from sb3_twinning.common.defaults import N_BOOTSTRAP
from sb3_twinning.experiments import cli, figures
from sb3_twinning.experiments.cli import main
from sb3_twinning.experiments.paper import CASES, NEAR_ZERO_TWIN_SCALE, PAPER_JOBS, rt
from sb3_twinning.experiments.report import case_rows, episode_text, write_report
from sb3_twinning.experiments.runner import Job
from sb3_twinning.experiments.study import build_model

EPISODES = N_BOOTSTRAP + 2
CASE2 = CASES["case2"]
ABLATIONS = ("model_based_no_bootstrap", "model_based_wide_twin")


ABLATION = CASE2.studies[0]


def test_the_ablation_is_case2s_and_not_in_its_own_comparison():
    assert ABLATION.title == "ablation" and ABLATION.methods == ABLATIONS
    assert set(ABLATIONS) <= set(CASE2.side_methods)
    assert all(
        CASE2.methods[m].algorithm == "rtddpg" and CASE2.methods[m].hyperparams["mode"] == "model_based"
        for m in ABLATIONS
    )
    assert not set(ABLATIONS) & set(CASE2.run_methods()) and set(ABLATIONS) <= set(CASE2.run_methods(True))
    assert not set(ABLATIONS) & set(CASE2.paper_methods())
    assert all(s.title != "ablation" for name, case in CASES.items() if name != "case2" for s in case.studies)


def test_model_based_without_bootstrap_flies_its_own_policy_from_the_first_episode():
    model = build_model(CASE2.methods["model_based_no_bootstrap"], 0)
    assert model.n_bootstrap_episodes == 0 and model._bootstrap_sequences is None and not model.in_bootstrap
    arrays = PAPER_JOBS(Job("case2", "model_based_no_bootstrap", 0, EPISODES), None)
    standard = PAPER_JOBS(Job("case2", "model_based", 0, EPISODES), None)
    assert np.all(np.isfinite(arrays["reward"])) and np.all(arrays["live_model_free"] == 0)
    assert arrays["reward"][0] != standard["reward"][0]  # not the GP bootstrap episode
    assert np.all(np.isfinite(arrays["assimilation_cost"]))  # the twin is fitted from episode 1 on
    assert arrays["buffer_real"].shape == (5, 31, 6)  # its buffer: five of its own seven episodes
    assert np.all(np.isnan(arrays["mean_q"]))  # model-based only: the critic never trains


def test_the_wide_twin_start_is_the_default_draw_scaled():
    method = CASE2.methods["model_based_wide_twin"]
    scale = method.hyperparams["twin_kwargs"]["init_scale"]
    assert scale == pytest.approx(100 * NEAR_ZERO_TWIN_SCALE) and NEAR_ZERO_TWIN_SCALE == 1e-3
    wide = build_model(method, 3)
    near_zero = build_model(CASE2.methods["model_based"], 3)
    np.testing.assert_allclose(wide.twin.get_weights(), 100 * near_zero.twin.get_weights(), rtol=1e-12)
    assert wide.n_bootstrap_episodes == N_BOOTSTRAP
    with pytest.raises(ValueError, match=r"twin_kwargs \['init_scal'\]: .*unexpected keyword argument"):
        build_model(
            rt(twin_kwargs={"init_scal": 0.1}), 0
        )  # the default twin's constructor checks its options


def test_the_ablation_section_of_the_report(tmp_path):
    finals = {m: -8.0 - i for i, m in enumerate(CASE2.methods)}
    results = case_results(CASE2, finals)
    main_figures = figures.case_figures(CASE2, results, tmp_path)
    study_figures = figures.study_figures(CASE2, results, tmp_path)
    ablation_figures = study_figures["ablation"]
    assert not any("ablation" in p.parts for p in main_figures)
    assert [p.relative_to(tmp_path).as_posix() for p in ablation_figures] == [
        "case2/figures/ablation/rewards.png",
        "case2/figures/ablation/assimilation.png",
    ]
    text = write_report(
        tmp_path / "report.md",
        {"case2": results},
        {"case2": main_figures},
        CASES,
        study_figures={"case2": study_figures},
    ).read_text()
    main, ablation = text.split("### ablation\n")
    ablation = ablation.split("### ")[0]  # the next side study's section follows
    assert set(table_column(main, "episode to 90 %")) == set(CASE2.run_methods())
    in_ablation = table_column(ablation, "episode to 90 %")
    assert list(in_ablation) == [
        "model_based",
        "model_based_no_bootstrap",
        "model_based_wide_twin",
        "model_free",
    ]
    rows = {r["method"]: r for r in case_rows(CASE2, results)}
    assert in_ablation == {m: episode_text(rows[m]["episode_90"]) for m in in_ablation}  # one goal for both
    assert in_ablation["model_free"] == table_column(main, "episode to 90 %")["model_free"]
    assert "Hypothesis" in ablation and "Checks:" in ablation
    checks = [line for line in ablation.splitlines() if line.startswith("- **")]
    assert len(checks) == 3 and all("model-free >" in line for line in checks)
    assert "- model_based_no_bootstrap: the mean reward is not compared, its first 5 episodes" in ablation
    assert "J_p on the method's own assimilation buffer after episode 5" in ablation
    assert "- model_based_wide_twin: RTDDPG mode='model_based' from the M3 twin start" in ablation
    assert "figures/ablation/rewards.png" in ablation and "figures/ablation" not in main
    assert "model_based_no_bootstrap" not in main.split("Paper:")[1].split("Claims:")[0]


def test_the_ablation_check_follows_the_data():
    finals = {"model_free": -10.0, "model_based": -8.0, "model_based_no_bootstrap": -12.0}
    finals["model_based_wide_twin"] = -7.0
    lines = ABLATION.check(CASE2, ABLATION, case_results(CASE2, finals))
    verdicts = {
        line.split("model-free > ")[1].split(" on")[0]: "DOES NOT" not in line
        for line in lines
        if "final reward" in line
    }
    assert verdicts == {"model_based_no_bootstrap": True, "model_based_wide_twin": False}


@pytest.fixture()
def fake_training(monkeypatch):
    monkeypatch.setattr(cli, "JOB_FUNCTION", runner_jobs.records)


def test_reproduce_runs_the_ablation_unless_told_not_to(tmp_path, fake_training, capsys):
    argv = f"reproduce case2 --seeds 1 --episodes {EPISODES} --out {tmp_path} --workers 1".split()
    main([*argv, "--no-side-studies"])
    assert not any((tmp_path / "case2" / m).exists() for m in CASE2.side_methods)
    text = (tmp_path / "report.md").read_text()
    assert "### ablation" not in text and "| td3 |" in text
    assert "case2 ablation" not in capsys.readouterr().out
    main(argv)  # resumes the case, trains only the ablation methods
    assert all(Job("case2", m, 0, EPISODES).path(tmp_path).exists() for m in CASE2.side_methods)
    text = (tmp_path / "report.md").read_text()
    assert "### ablation" in text and "case2/figures/ablation/rewards.png" in text
    assert "### tuned DDPG settings" in text and "case2/figures/tuned/rewards.png" in text
    printed = capsys.readouterr().out
    assert "case2 ablation:" in printed and "case2 tuned DDPG settings:" in printed
    main([*argv, "--no-side-studies"])  # results on disk are not reported when not asked for
    assert "### ablation" not in (tmp_path / "report.md").read_text()
