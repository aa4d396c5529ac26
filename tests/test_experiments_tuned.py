"""The tuned-DDPG side study of cases 1 and 2: the DDPG baseline and the RT methods with the DDPG settings
of ``hyperparams/ddpg_tuned.yml`` (tuned with rl-zoo3's Optuna integration, docs/tuning.md), reported next
to the paper's settings."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from stable_baselines3.common.noise import OrnsteinUhlenbeckActionNoise
from test_experiments_cases import case_results

from sb3_twinning.common.defaults import N_BOOTSTRAP
from sb3_twinning.experiments.paper import CASES, TUNED_SETTINGS, tuned
from sb3_twinning.experiments.report import case_rows, retuned_pairs, tuned_settings_check
from sb3_twinning.experiments.runner import Job
from sb3_twinning.experiments.study import build_model, canonical_jobs
from sb3_twinning.hyperparams import default_path
from sb3_twinning.hyperparams.reader import DDPG_SETTINGS, ddpg_settings, load_hyperparams

PAIRS = {
    "case1": {"ddpg_tuned": "ddpg", "rt_tuned": "rt"},
    "case2": {
        "model_free_tuned": "model_free",
        "rt_max_variance_tuned": "rt_max_variance",
        "rt_min_error_tuned": "rt_min_error",
    },
}


def study(case: str):
    return next(s for s in CASES[case].studies if s.title == "tuned DDPG settings")


@pytest.mark.parametrize("case", ["case1", "case2"])
def test_the_tuned_methods_are_the_cases_methods_with_the_tuned_file(case):
    tuned = study(case)
    assert retuned_pairs(CASES[case], tuned) == PAIRS[case] and tuned.compared == tuple(PAIRS[case].values())
    for method, default in PAIRS[case].items():
        spec = CASES[case].methods[method]
        assert spec.hyperparams_file == TUNED_SETTINGS
        assert dataclasses.replace(spec, hyperparams_file=None) == CASES[case].methods[default]
    assert not set(PAIRS[case]) & set(CASES[case].paper_methods())  # never in the paper's comparison
    assert set(PAIRS[case]) <= set(CASES[case].run_methods(True)) - set(CASES[case].run_methods(False))


def test_case2s_tuned_baseline_is_case1s_and_trains_once():
    jobs = [Job("case1", "ddpg_tuned", 0, 7), Job("case2", "model_free_tuned", 0, 7)]
    unique, alias = canonical_jobs(jobs, {name: case.study for name, case in CASES.items()})
    assert unique == jobs[:1] and alias == {jobs[1]: jobs[0]}


def test_the_tuned_settings_reach_the_baseline_and_rts_model_free_branch():
    settings = ddpg_settings(default_path(TUNED_SETTINGS.name), "FWMAV-v0", 3)
    assert set(settings) == set(DDPG_SETTINGS)
    for method in ("ddpg_tuned", "rt_tuned"):
        model = build_model(CASES["case1"].methods[method], 0)
        for key in ("learning_rate", "batch_size", "tau", "gamma", "gradient_steps"):
            assert getattr(model, key) == settings[key], (method, key)
        assert type(model.action_noise) is type(settings["action_noise"])
        np.testing.assert_array_equal(model.action_noise._sigma, settings["action_noise"]._sigma)
        assert model.policy.actor is not None and model.buffer_size == 2000  # the paper's otherwise


def test_a_settings_file_must_hold_every_ddpg_setting(tmp_path):
    path = tmp_path / "t.yml"
    path.write_text(
        "FWMAV-v0:\n  learning_rate: 0.001\n  noise_type: 'ornstein-uhlenbeck'\n  noise_std: 0.2\n"
    )
    with pytest.raises(ValueError, match="has no batch_size, tau, gamma, gradient_steps; a DDPG settings"):
        ddpg_settings(path, "FWMAV-v0", 3)
    noise = load_hyperparams(path, "FWMAV-v0", 3)["action_noise"]
    assert isinstance(noise, OrnsteinUhlenbeckActionNoise) and np.allclose(noise._sigma, 0.2)
    path.write_text("FWMAV-v0:\n  noise_type: 'pink'\n  noise_std: 0.2\n")
    with pytest.raises(ValueError, match="noise_type 'pink' is not supported; use one of normal, ornstein"):
        load_hyperparams(path, "FWMAV-v0", 3)
    with pytest.raises(
        ValueError, match="the tuned settings are DDPG's: algorithm 'ddpg' or 'rtddpg', got 'sac'"
    ):
        tuned(CASES["case1"].methods["sac"], "sac")
    missing = dataclasses.replace(TUNED_SETTINGS, name="rttd3", keys=("learning_rate", "nope"))
    with pytest.raises(ValueError, match=r"rttd3.yml \[FWMAV-v0\] has no nope"):
        build_model(dataclasses.replace(CASES["case1"].methods["ddpg"], hyperparams_file=missing), 0)


def test_the_tuned_check_follows_the_data():
    """Tuned DDPG gains, tuned RT loses; the RT − DDPG gap line uses the table's final rewards."""
    finals = {"ddpg": -11.0, "rt": -7.0, "ddpg_tuned": -8.0, "rt_tuned": -7.5, "td3": -9.0, "sac": -9.0}
    results = case_results(CASES["case1"], finals)
    final = {r["method"]: r["final_mean"] for r in case_rows(CASES["case1"], results)}
    lines = tuned_settings_check(CASES["case1"], study("case1"), results)
    assert lines[0].startswith(
        f"- **HOLDS**: ddpg_tuned > ddpg on the final reward ({final['ddpg_tuned']:.2f} vs"
    )
    assert lines[1].startswith("- **DOES NOT HOLD**: rt_tuned > rt on the final reward")
    before, after = final["rt"] - final["ddpg"], final["rt_tuned"] - final["ddpg_tuned"]
    assert 3.5 < before < 4.5 and 0.0 < after < 1.0
    assert lines[2] == (
        f"- rt − ddpg on the final reward: {before:+.2f} with the paper's settings, {after:+.2f} with the "
        f"tuned ones (rt_tuned − ddpg_tuned): the gap shrinks by {100 * (before - after) / before:.0f} %."
    )
    assert lines[3].startswith("- **HOLDS**: rt_tuned > ddpg_tuned on the final reward")
    finals["ddpg_tuned"] = -5.0  # tuned DDPG overtakes tuned RT by more than the default gap
    lines = tuned_settings_check(CASES["case1"], study("case1"), case_results(CASES["case1"], finals))
    after = final["rt_tuned"] - case_rows_final(finals)["ddpg_tuned"]
    assert lines[2].endswith(f"rt's lead is gone: the tuned ddpg ends {-after:.2f} above.")
    assert lines[3].startswith("- **DOES NOT HOLD**: rt_tuned > ddpg_tuned")
    del finals["ddpg_tuned"]  # without the tuned baseline: the per-method line only
    lines = tuned_settings_check(CASES["case1"], study("case1"), case_results(CASES["case1"], finals))
    assert len(lines) == 1 and "rt_tuned > rt" in lines[0]


def case_rows_final(finals):
    results = case_results(CASES["case1"], finals)
    return {r["method"]: r["final_mean"] for r in case_rows(CASES["case1"], results)}


def test_bootstrap_episodes_are_the_papers_in_every_tuned_method():
    for case, pairs in PAIRS.items():
        assert all(CASES[case].methods[m].bootstrap_episodes == N_BOOTSTRAP for m in pairs)
