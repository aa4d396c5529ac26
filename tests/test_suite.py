"""The benchmark suite (``reproduce suite``): its definition, its goals' verdicts, and a tiny run end to end."""

from __future__ import annotations

import numpy as np
import pytest

from sb3_twinning.experiments.cli import main
from sb3_twinning.experiments.comparison import SUITE, SUITE_PAIRS, suite_goals, summary


def test_the_suite_is_three_envs_of_rt_against_its_model_free_peers():
    envs = {c.study.methods["rtddpg"].env_id: c for c in SUITE}
    assert {env: (c.seeds, c.thresholds[-1]) for env, c in envs.items()} == {
        "Pendulum-v1": (10, -200.0),
        "MountainCarContinuous-v0": (5, 90.0),
        "InvertedPendulum-v5": (5, 950.0),
    }
    for comparison in SUITE:
        methods = comparison.study.methods
        assert set(methods) == {*SUITE_PAIRS, *SUITE_PAIRS.values()}
        assert all(
            methods[rt].hyperparams == {} and methods[rt].hyperparams_file is None for rt in SUITE_PAIRS
        )
    assert envs["Pendulum-v1"].goal_by == 1_600
    pytest.importorskip("rl_zoo3")
    tuned = {c.name: {m for m, method in c.study.methods.items() if method.hyperparams_file} for c in SUITE}
    assert tuned["suite-pendulum"] == tuned["suite-mountaincarcontinuous"] == set(SUITE_PAIRS.values())
    assert tuned["suite-invertedpendulum"] == set()  # rl-zoo3 has no settings: SB3's defaults, said so
    assert "SB3 defaults" in SUITE[2].study.methods["sac"].description


def curves(first: float, n: int = 5) -> dict[str, np.ndarray]:
    """Records of 3 seeds evaluated every 400 steps whose returns cross −200 at step ``first``."""
    steps = np.arange(1, n + 1) * 400.0
    ret = np.where(steps >= first, -150.0, -800.0)
    return {
        "eval_steps": np.tile(steps, (3, 1)),
        "eval_points": np.tile(steps, (3, 1)),
        "eval_return": np.tile(ret, (3, 1)) + np.array([[-1.0], [0.0], [1.0]]),
        "eval_std": np.zeros((3, n)),
        "train_seconds": np.tile(steps * 1e-3, (3, 1)),
    }


def test_the_goals_are_judged_on_the_measured_figures():
    comparison = SUITE[0]
    results = {name: curves(2000.0) for name in comparison.study.methods}
    results["rtddpg"] = curves(800.0)  # 0.4x the peers' steps, -200 reached by 1,600
    results["rttd3"] = curves(1e9)  # never
    results["rtsac"]["train_seconds"] = results["rtsac"]["train_seconds"] * 3  # 3x SAC's time per step
    rows = summary(results, comparison.thresholds, {"rtddpg": "ddpg", "rttd3": "td3", "rtsac": "sac"})
    lines = {line.split(":")[0]: line for line in suite_goals(comparison, results, rows)}
    assert set(lines) == {"- rtddpg", "- rttd3", "- rtsac"}
    assert "0.40× the steps of ddpg (800 vs 2000; goal ≤ 0.5): **met**" in lines["- rtddpg"]
    assert "(goal ≥ -200 by 1600): **met**" in lines["- rtddpg"]
    assert "never reached -200" in lines["- rttd3"] and "**missed**" in lines["- rttd3"]
    assert "return at the budget -800.0 vs the peers' floor -151.0: **missed**" in lines["- rttd3"]
    assert "1.00× the steps" in lines["- rtsac"]
    assert "3.00× its model-free peer's time per step (goal ≤ 2): **missed**" in lines["- rtsac"]


def test_a_tiny_suite_runs_end_to_end(tmp_path, capsys):
    """Every env, every method, one seed of a few steps, through the parallel runner; the rerun reuses all."""
    pytest.importorskip("rl_zoo3")
    pytest.importorskip("mujoco")  # the [suite] extra (InvertedPendulum-v5)
    argv = f"reproduce suite --seeds 1 --steps 150 --workers 2 --backend process --out {tmp_path}".split()
    main(argv)
    report = (tmp_path / "suite-report.md").read_text()
    for env in ("Pendulum-v1", "MountainCarContinuous-v0", "InvertedPendulum-v5"):
        assert f"## {env}" in report
    assert report.count("- rt") == 9 and "Cost:" in report
    for comparison in SUITE:
        assert (tmp_path / comparison.name / "report.md").is_file()
        assert (tmp_path / comparison.name / "figures" / "evaluation.png").is_file()
    capsys.readouterr()
    main(argv)
    assert "reusing 18 of 18 runs" in capsys.readouterr().out


def test_each_ablation_method_changes_one_part_of_the_generic_model_based_update():
    from sb3_twinning.common.defaults import GENERIC_MODEL_BASED, GENERIC_N_MB_ITERATIONS
    from sb3_twinning.common.model_based import ModelBasedConfig
    from sb3_twinning.experiments.comparison import MODEL_BASED_ABLATION, PENDULUM_MODEL_BASED
    from sb3_twinning.experiments.study import build_model
    from sb3_twinning.twins.box import GENERIC_POLICY_LR, GENERIC_REWARD_RIDGE

    generic = (
        ModelBasedConfig.of(GENERIC_MODEL_BASED),
        GENERIC_N_MB_ITERATIONS,
        GENERIC_POLICY_LR,
        GENERIC_REWARD_RIDGE,
    )
    seen = {}
    for name in MODEL_BASED_ABLATION:
        model = build_model(PENDULUM_MODEL_BASED.study.methods[name], 0)
        seen[name] = (
            model.model_based,
            model.n_mb_iterations,
            model.twin.policy_lr,
            model.twin._reward_model.ridge,
        )
    assert seen["generic"] == generic
    differs = {name: [i for i in range(4) if got[i] != generic[i]] for name, got in seen.items()}
    assert differs["n_mb_100"] == [1] and differs["policy_lr_1e-3"] == [2]
    assert differs["reward_ridge_1e-10"] == differs["reward_ridge_0.1"] == [3]
    assert differs["previous_default"] == [0, 1, 3]
    assert (
        differs["twin_starts"]
        == differs["no_terminal_value"]
        == differs["papers_referee"]
        == differs["no_guard"]
        == [0]
    )
    one = {"twin_starts": "starts", "no_terminal_value": "terminal_value", "papers_referee": "referee_starts"}
    for name, field in {**one, "no_guard": "guard"}.items():  # exactly one option differs
        mine, default = seen[name][0], generic[0]
        assert [
            f
            for f in ("starts", "terminal_value", "guard", "referee_starts")
            if getattr(mine, f) != getattr(default, f)
        ] == [field]
    assert seen["papers_update"] == (ModelBasedConfig(), 30, 1e-3, GENERIC_REWARD_RIDGE)
