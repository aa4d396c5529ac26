"""The side study of cases 1 and 2 with the generic model-based update on the drone (:data:`GENERIC_UPDATE`):
RT (and model-based only) with the update that won on Pendulum-v1, next to the same methods with the
paper's update."""

from __future__ import annotations

import dataclasses

import pytest
from test_experiments_cases import case_results

from sb3_twinning.common.model_based import ModelBasedConfig
from sb3_twinning.experiments.paper import CASES, GENERIC_UPDATE, GENERIC_UPDATE_NO_CRITIC
from sb3_twinning.experiments.report import generic_update_check, generic_update_pairs
from sb3_twinning.experiments.study import build_model

PAIRS = {
    "case1": {"rt_generic_update": "rt"},
    "case2": {
        "model_based_generic_update": "model_based",
        "rt_max_variance_generic_update": "rt_max_variance",
    },
}


def study(case: str):
    return next(s for s in CASES[case].studies if s.title == "generic model-based update")


@pytest.mark.parametrize("case", ["case1", "case2"])
def test_the_generic_update_methods_are_the_cases_methods_with_another_update(case):
    side = study(case)
    assert generic_update_pairs(CASES[case], side) == PAIRS[case]
    for method, plain in PAIRS[case].items():
        spec = CASES[case].methods[method]
        others = {k: v for k, v in spec.hyperparams.items() if k != "model_based"}
        assert dataclasses.replace(spec, hyperparams=others) == CASES[case].methods[plain]
    assert not set(PAIRS[case]) & set(CASES[case].paper_methods())
    assert set(PAIRS[case]) <= set(CASES[case].run_methods(True)) - set(CASES[case].run_methods(False))


def test_the_models_get_the_generic_update_and_model_based_only_no_terminal_value():
    rt = build_model(CASES["case1"].methods["rt_generic_update"], 0)
    assert rt.model_based == ModelBasedConfig.of(GENERIC_UPDATE) and rt.model_based.terminal_value
    mb = build_model(CASES["case2"].methods["model_based_generic_update"], 0)
    assert (
        mb.model_based == ModelBasedConfig.of(GENERIC_UPDATE_NO_CRITIC) and not mb.model_based.terminal_value
    )
    assert mb.mode == "model_based" and mb.model_based.starts == "replay" and mb.model_based.guard


def test_the_check_follows_the_data():
    case = CASES["case2"]
    finals = {"model_based": -8.0, "model_based_generic_update": -7.0, "rt_max_variance": -6.5}
    finals["rt_max_variance_generic_update"] = -9.0
    lines = generic_update_check(case, study("case2"), case_results(case, finals))
    assert len(lines) == 2
    assert lines[0].startswith("- **HOLDS**: model_based_generic_update > model_based on the final reward (")
    assert lines[1].startswith("- **DOES NOT HOLD**: rt_max_variance_generic_update > rt_max_variance on the")
    del finals["rt_max_variance"]  # a pair without its compared method's results: no line
    assert len(generic_update_check(case, study("case2"), case_results(case, finals))) == 1
