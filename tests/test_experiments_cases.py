"""A paper case is one object: roles instead of method names, its figures, its claims, its notes."""

from __future__ import annotations

import dataclasses
from typing import get_args

import numpy as np
import pytest
from stable_baselines3.common.logger import Logger

from sb3_twinning.experiments.case import Case, FigureKind
from sb3_twinning.experiments.episode_stats import EpisodeStatsCallback, RowCapture, episode_arrays
from sb3_twinning.experiments.figures import CASE_FIGURES, case_figures
from sb3_twinning.experiments.paper import CASES
from sb3_twinning.experiments.records import EPISODE_FIELDS, Results
from sb3_twinning.experiments.report import write_report
from sb3_twinning.experiments.study import build_model

EPISODES, N_CYCLES = 60, 30


def records(final: float, twinned: bool, seeds: int = 3) -> dict[str, np.ndarray]:
    """Stacked synthetic records of one method that converges to ``final`` (3 seeds: enough to judge a claim)."""
    rng = np.random.default_rng(int(abs(final) * 10))
    ep = np.arange(EPISODES)
    reward = -30 + (30 + final) * (1 - np.exp(-0.1 * ep)) + rng.normal(0, 0.3, (seeds, EPISODES))
    out = {key: rng.uniform(size=(seeds, EPISODES)) for key in EPISODE_FIELDS}
    out["reward"] = reward
    out["assimilation_cost"] = np.tile(10.0 ** (-3 * ep / 50), (seeds, 1))
    if twinned:
        out["buffer_real"] = rng.normal(size=(seeds, 5, N_CYCLES + 1, 6))
        out["buffer_virtual"] = rng.normal(size=(seeds, 5, N_CYCLES + 1, 6))
    else:
        for key in (
            "switch",
            "clone",
            "model_failure",
            "buffer_updated",
            "assimilation_cost",
            "j_live",
            "j_idle",
        ):
            out[key][:] = np.nan
        out["live_model_free"][:] = 1.0
    t = np.linspace(0, 1.5, 121)
    state = np.zeros((121, 6))
    state[:, 4] = 1 - np.exp(-4 * t)
    out["flight_time"] = np.tile(t, (seeds, 1))
    out["flight_state"] = np.tile(state, (seeds, 1, 1))
    out["flight_cycle_state"] = np.tile(state[::4][: N_CYCLES + 1], (seeds, 1, 1))
    out["flight_actions"] = np.full((seeds, N_CYCLES, 3), 0.5)
    return out


def case_results(case: Case, finals: dict[str, float]) -> Results:
    return {m: records(finals[m], case.methods[m].entry.is_rt) for m in sorted(finals)}


def renamed(case: Case, names: dict[str, str]) -> Case:
    """The same case with its methods renamed (roles follow the new names; unnamed methods keep theirs)."""
    names = {m: names.get(m, m) for m in case.methods}
    studies = tuple(
        dataclasses.replace(
            study,
            methods=tuple(names[m] for m in study.methods),
            compared=tuple(names[m] for m in study.compared),
        )
        for study in case.studies
    )
    return dataclasses.replace(
        case,
        study=dataclasses.replace(case.study, methods={names[m]: spec for m, spec in case.methods.items()}),
        baseline=names.get(case.baseline),
        model_based=names.get(case.model_based),
        rt_methods=tuple(names[m] for m in case.rt_methods),
        matched_twins={names[m]: names[r] for m, r in case.matched_twins.items()},
        reference_method=names.get(case.reference_method),
        extra_baselines=tuple(names[m] for m in case.extra_baselines),
        studies=studies,
    )


def test_every_figure_kind_is_drawable_and_the_registry_is_consistent():
    assert set(CASE_FIGURES) == set(get_args(FigureKind))
    for name, case in CASES.items():
        assert case.name == name and case.figures[0] == "rewards" and case.paper
        assert all(case.methods[m].algorithm == "rtddpg" for m in case.rt_methods)
        assert case.study.name == name and all(m.env == "FWMAV-v0" for m in case.methods.values())
        if case.baseline is not None:
            assert case.methods[case.baseline].algorithm == "ddpg"


@pytest.mark.parametrize(
    "change",
    [
        {"baseline": "nope"},
        {"rt_methods": ("rt", "nope")},
        {"matched_twins": {"rt": "nope"}},
        {"reference_method": "nope"},
        {"figures": ("rewards", "nope")},
    ],
)
def test_roles_and_figures_must_exist(change):
    with pytest.raises(ValueError, match="nope"):
        dataclasses.replace(CASES["case1"], **change)


def test_case_figures_follow_the_roles(tmp_path):
    case = CASES["case2"]
    results = case_results(case, {"model_free": -10.0, "model_based": -8.0, "rt_max_variance": -5.0})
    paths = case_figures(case, results, tmp_path)
    assert [p.name for p in paths] == [
        "rewards.png",
        "model_free_and_failure.png",
        "twin_rewards_model_based.png",  # twinned: RTDDPG in model-based mode
        "twin_rewards_rt_max_variance.png",
        "assimilation.png",
        "q_value.png",
        "buffer_rt_max_variance.png",  # an RT method of the case; model_based is not one
        "flight_rt_max_variance.png",  # the best final reward
    ]
    assert all(p.parent == tmp_path / "case2" / "figures" and p.stat().st_size > 10_000 for p in paths)


def test_case_without_twinned_methods_draws_no_referee_figures(tmp_path):
    case = CASES["case1"]
    paths = case_figures(case, case_results(case, {"ddpg": -10.0}), tmp_path)
    assert [p.name for p in paths] == ["rewards.png", "flight_ddpg.png"]


@pytest.mark.parametrize(
    ("name", "finals", "names"),
    [
        ("case1", {"rt": -7.0, "ddpg": -10.0}, {"rt": "rt_offline", "ddpg": "plain"}),
        (
            "case2",
            {"model_free": -10.0, "model_based": -8.0, "rt_max_variance": -5.0, "rt_min_error": -6.0},
            {"model_free": "mf", "model_based": "mb", "rt_max_variance": "rt_a", "rt_min_error": "rt_b"},
        ),
        (
            "case3",
            {"rt_mass_bias": -9.0, "rt_cop_bias": -300.0, "rt_mass_bias_matched_twin": -9.5},
            {"rt_mass_bias": "heavy", "rt_cop_bias": "shifted", "rt_mass_bias_matched_twin": "heavy_ref"},
        ),
    ],
)
def test_claims_depend_on_roles_not_on_method_names(name, finals, names):
    case = CASES[name]
    results = case_results(case, finals)
    lines = case.claims(results, -7.0)
    assert lines and all(line.startswith("- **") for line in lines)
    other = renamed(case, names)
    other_results = {names[m]: rec for m, rec in results.items()}
    renamed_lines = other.claims(other_results, -7.0)
    for old, new in names.items():  # only the method names in the text differ
        lines = [line.replace(old, new) for line in lines]
    assert sorted(renamed_lines) == sorted(lines)


def test_report_compares_case3_with_the_reference_of_case1(tmp_path):
    results = {
        "case1": case_results(CASES["case1"], {"rt": -7.0, "ddpg": -10.0}),
        "case3": case_results(CASES["case3"], {"rt_mass_bias": -7.5, "rt_mass_bias_matched_twin": -7.6}),
    }
    text = write_report(tmp_path / "report.md", results, {}, CASES).read_text()
    assert "rt_mass_bias final reward" in text and "of the unbiased RT final -7." in text
    assert "RT with a twin matched to this drone -7." in text
    alone = write_report(tmp_path / "alone.md", {"case3": results["case3"]}, {}, CASES).read_text()
    assert "unbiased RT final" not in alone and "matched to this drone" in alone


def test_case1_notes_give_the_nominal_offline_twins_accuracy():
    (note,) = CASES["case1"].notes()
    assert note.startswith("- Offline M3 twin of the nominal drone (twin_start='offline_nominal')")
    assert "test error" in note
    assert CASES["case2"].notes() == []  # case 2 does not start from the offline twin


def test_episode_stats_mean_q_is_rtddpgs_mean_q():
    model = build_model(CASES["case2"].methods["rt_max_variance"], 0)
    capture = RowCapture()
    model.set_logger(Logger(folder=None, output_formats=[capture]))
    callback = EpisodeStatsCallback()
    model.learn(7 * N_CYCLES, callback=callback)
    rewards = np.array(model.env.envs[0].get_episode_rewards())
    arrays = episode_arrays(rewards, callback, capture.rows, initially_model_free=True)
    logged = np.full(7, np.nan)
    for row in capture.rows:
        if "rt/mean_q" in row:
            logged[int(row["rt/episode"]) - 1] = row["rt/mean_q"]
    assert np.isfinite(logged).sum() == 2  # the two episodes after the 5 bootstrap ones
    np.testing.assert_array_equal(arrays["mean_q"], logged)
    assert not model.critic._forward_hooks  # the callback detached its hook
