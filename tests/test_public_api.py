"""Every public name the README and docs/ show imports from its one home; the unreleased 0.1 paths are gone."""

from __future__ import annotations

import importlib

import pytest

NAMES = [
    ("sb3_twinning", ("RTDDPG", "RTTD3", "RTPolicy", "make_baseline", "make_ddpg_baseline", "__version__")),
    ("sb3_twinning.rtddpg", ("RTDDPG", "RTPolicy", "MlpPolicy")),
    ("sb3_twinning.rttd3", ("RTTD3", "RTPolicy", "MlpPolicy")),
    (
        "sb3_twinning.common",
        ("DigitalTwin", "Trajectories", "LinearTanhPolicy", "SquashedMLP", "Referee", "AssimilationBuffer"),
    ),
    ("sb3_twinning.envs.fwmav", ("FWMAVEnv", "FWMAVConfig")),
    ("sb3_twinning.envs.fwmav.database", ("generate_database",)),
    ("sb3_twinning.twins", ("PolynomialTwin", "ClosureModel", "PolynomialSystem", "calibrate")),
    ("sb3_twinning.twins.box", ("box_twin", "box_twin_factory", "least_squares_weights")),
    ("sb3_twinning.experiments.records", ("EPISODE_FIELDS", "FINAL_FIELDS")),
    ("sb3_twinning.experiments.model_selection", ("run", "main")),
    ("sb3_twinning.hyperparams", ("default_path",)),
]


@pytest.mark.parametrize(("module", "names"), NAMES)
def test_public_names_import(module, names):
    imported = importlib.import_module(module)
    missing = [n for n in names if not hasattr(imported, n)]
    assert not missing, f"{module} lacks {missing}"


@pytest.mark.parametrize(
    "module",
    [
        "sb3_twinning.twin",
        "sb3_twinning.envs.database",
        "sb3_twinning.envs.analysis",
        "sb3_twinning.envs.gp_actions",
    ],
)
def test_the_unreleased_01_paths_are_gone(module):
    with pytest.raises(ModuleNotFoundError):
        importlib.import_module(module)


def test_no_second_name_for_one_thing():
    import sb3_twinning.common.twin as twin
    import sb3_twinning.rtddpg as rtddpg

    assert not hasattr(twin, "FitReport") and not hasattr(twin, "PolicyReport")
    assert not hasattr(rtddpg, "RefereeConfig") and not hasattr(rtddpg, "make_ddpg_baseline")
