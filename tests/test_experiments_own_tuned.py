"""The tuned-RT side study of cases 1 and 2: RT with its own settings tuned on FWMAV-v0
(``hyperparams/rtddpg_tuned.yml``, the study 'rtddpg-fwmav' re-validated, docs/tuning.md) against the DDPG
baseline with its own (``ddpg_tuned.yml``), the paper-settings rows beside them."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest
from test_experiments_cases import case_results

from sb3_twinning.algorithms import RT_SEARCH_SPACE
from sb3_twinning.common.model_based import ModelBasedConfig
from sb3_twinning.common.referee import RefereeConfig
from sb3_twinning.experiments.paper import (
    CASES,
    RT_TUNED_SETTINGS,
    RT_TUNED_SETTINGS_PAPER_TWIN_FIT,
    TUNED_SETTINGS,
    TWIN_FIT_SETTINGS,
    own_tuned,
)
from sb3_twinning.experiments.report import OWN_TUNED_EPISODE_90, case_rows, own_tuned_check, retuned_pairs
from sb3_twinning.experiments.study import build_model
from sb3_twinning.hyperparams import default_path
from sb3_twinning.hyperparams.reader import load_hyperparams
from sb3_twinning.zoo import convert_params

ROOT = Path(__file__).resolve().parents[1]
PAIRS = {
    "case1": {"rt_own_tuned": "rt"},
    "case2": {
        "rt_max_variance_own_tuned": "rt_max_variance",
        "rt_max_variance_own_tuned_paper_twin_fit": "rt_max_variance",
    },
}
#: The methods with a part of the tuned settings (the rest: all of them).
PARTLY_TUNED = {"rt_max_variance_own_tuned_paper_twin_fit": RT_TUNED_SETTINGS_PAPER_TWIN_FIT}
BASELINES = {"case1": ("ddpg", "ddpg_tuned"), "case2": ("model_free", "model_free_tuned")}


def study(case: str):
    return next(s for s in CASES[case].studies if s.check is own_tuned_check)


def revalidated(name: str) -> dict:
    """The picked trial of a re-validation (docs/results/tuning/revalidate-<study>.json)."""
    data = json.loads((ROOT / "docs" / "results" / "tuning" / f"revalidate-{name}.json").read_text())
    return next(t for t in data["trials"] if t["trial"] == data["picked"])


@pytest.mark.parametrize("case", ["case1", "case2"])
def test_the_own_tuned_methods_are_the_cases_rt_with_the_tuned_file(case):
    side = study(case)
    assert retuned_pairs(CASES[case], side) == PAIRS[case]
    assert side.compared == (*PAIRS[case].values(), *BASELINES[case])
    for method, default in PAIRS[case].items():
        spec = CASES[case].methods[method]
        assert spec.hyperparams_file == PARTLY_TUNED.get(method, RT_TUNED_SETTINGS)
        assert dataclasses.replace(spec, hyperparams_file=None) == CASES[case].methods[default]
    assert CASES[case].methods[BASELINES[case][1]].hyperparams_file == TUNED_SETTINGS
    assert not set(PAIRS[case]) & set(CASES[case].paper_methods())
    assert set(PAIRS[case]) <= set(CASES[case].run_methods(True)) - set(CASES[case].run_methods(False))


def test_the_shipped_files_hold_the_revalidated_picks():
    """Each tuned file is its study's picked trial, value for value (rl-zoo3's conversion of the sample)."""
    for file, name in (("rtddpg_tuned", "rtddpg-fwmav"), ("ddpg_tuned", "ddpg-fwmav-2")):
        trial = revalidated(name)
        params = load_hyperparams(default_path(file), "FWMAV-v0", 3)
        values = convert_params(dict(trial["params"]))
        noise = (values.pop("noise_type"), values.pop("noise_std"))
        assert {k: params[k] for k in values} == values, file
        assert noise == ("normal", params["action_noise"]._sigma[0])
        text = default_path(file).read_text()
        assert f"trial {trial['trial']}" in text and "1000-1004" in text
        assert f"{trial['final_mean']:.2f} +- {trial['final_std']:.2f}, picked" in text


def test_the_tuned_settings_reach_the_model():
    model = build_model(CASES["case1"].methods["rt_own_tuned"], 0)
    trial = convert_params(dict(revalidated("rtddpg-fwmav")["params"]))
    assert (model.learning_rate, model.batch_size, model.gradient_steps, model.gamma) == tuple(
        trial[k] for k in ("learning_rate", "batch_size", "gradient_steps", "gamma")
    )
    assert (model.n_twin_iterations, model.n_mb_iterations) == (
        trial["n_twin_iterations"],
        trial["n_mb_iterations"],
    )
    assert (model.twin.lr, model.twin.policy_lr) == (trial["twin_lr"], trial["twin_policy_lr"])
    assert model.model_based == ModelBasedConfig(terminal_value=True, starts="replay")
    assert model.referee.config == RefereeConfig(
        t_j=trial["referee_t_j"], t_ji=trial["referee_t_ji"], t_w=trial["referee_t_w"]
    )
    assert model.assimilation_buffer.strategy == "max_variance" and model.buffer_size == 2000
    case2 = build_model(CASES["case2"].methods["rt_max_variance_own_tuned"], 0)
    assert case2.n_mb_iterations == trial["n_mb_iterations"]
    assert set(RT_SEARCH_SPACE) <= set(RT_TUNED_SETTINGS.keys)
    with pytest.raises(ValueError, match="RT's tuned settings are RTDDPG's, got algorithm 'ddpg'"):
        own_tuned(CASES["case1"].methods["ddpg"], "ddpg")


def test_the_paper_twin_fit_variant_keeps_only_the_twin_fit_of_the_paper():
    """Case 2's variant: every tuned setting but n_G and the twin fit's rate, which stay the paper's."""
    tuned = build_model(CASES["case2"].methods["rt_max_variance_own_tuned"], 0)
    variant = build_model(CASES["case2"].methods["rt_max_variance_own_tuned_paper_twin_fit"], 0)
    paper = build_model(CASES["case2"].methods["rt_max_variance"], 0)
    assert set(TWIN_FIT_SETTINGS) == set(RT_TUNED_SETTINGS.keys) - set(RT_TUNED_SETTINGS_PAPER_TWIN_FIT.keys)
    assert (
        (variant.n_twin_iterations, variant.twin.lr) == (paper.n_twin_iterations, paper.twin.lr) == (50, 0.02)
    )
    assert (tuned.n_twin_iterations, tuned.twin.lr) != (50, 0.02)
    assert (variant.twin.policy_lr, variant.n_mb_iterations, variant.batch_size, variant.gradient_steps) == (
        tuned.twin.policy_lr,
        tuned.n_mb_iterations,
        tuned.batch_size,
        tuned.gradient_steps,
    )
    assert variant.model_based == tuned.model_based and variant.referee.config == tuned.referee.config


def test_the_own_tuned_check_follows_the_data():
    case = CASES["case1"]
    finals = {"ddpg": -11.0, "rt": -7.0, "ddpg_tuned": -6.7, "rt_own_tuned": -6.4, "td3": -9.0, "sac": -9.0}
    rows = {r["method"]: r for r in case_rows(case, case_results(case, finals))}
    lines = own_tuned_check(case, study("case1"), case_results(case, finals))
    assert len(lines) == 3
    assert lines[0].startswith("- **HOLDS**: rt_own_tuned ≥ ddpg_tuned on the final reward (")
    e90 = rows["rt_own_tuned"]["episode_90"]
    verdict = "HOLDS" if e90 is not None and e90 <= OWN_TUNED_EPISODE_90 else "DOES NOT HOLD"
    assert lines[1].startswith(
        f"- **{verdict}**: rt_own_tuned reaches 90 % by episode {OWN_TUNED_EPISODE_90}"
    )
    before = rows["rt"]["final_mean"] - rows["ddpg"]["final_mean"]
    after = rows["rt_own_tuned"]["final_mean"] - rows["ddpg_tuned"]["final_mean"]
    assert 3.5 < before < 4.5 and 0.0 < after < 0.6
    assert lines[2].startswith(f"- rt − ddpg on the final reward: {before:+.2f} with the paper's settings;")
    assert lines[2].endswith(f"{after:+.2f} (the gap shrinks by {100 * (before - after) / before:.0f} %).")
    finals["ddpg_tuned"] = -5.0
    lines = own_tuned_check(case, study("case1"), case_results(case, finals))
    assert lines[0].startswith("- **DOES NOT HOLD**: rt_own_tuned ≥ ddpg_tuned")
    assert "rt's lead is gone: the tuned ddpg ends" in lines[2]
    del finals["ddpg_tuned"]  # without the tuned baseline nothing can be said
    assert own_tuned_check(case, study("case1"), case_results(case, finals)) == []
