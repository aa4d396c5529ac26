"""Every public name the README and docs/ show keeps working, including the 0.1 paths kept as re-exports."""

from __future__ import annotations

import importlib

import pytest

NAMES = [
    ("sb3_twinning", ("RTDDPG", "RTTD3", "RTPolicy", "make_ddpg_baseline", "__version__")),
    ("sb3_twinning.rtddpg", ("RTDDPG", "RTPolicy", "MlpPolicy", "make_ddpg_baseline", "RefereeConfig")),
    ("sb3_twinning.rttd3", ("RTTD3", "RTPolicy", "MlpPolicy")),
    (
        "sb3_twinning.common",
        ("DigitalTwin", "Trajectories", "LinearTanhPolicy", "Referee", "AssimilationBuffer"),
    ),
    ("sb3_twinning.envs.fwmav", ("FWMAVEnv", "FWMAVConfig")),
    ("sb3_twinning.envs.fwmav.database", ("generate_database",)),
    ("sb3_twinning.twins", ("PolynomialTwin", "ClosureModel", "PolynomialSystem", "calibrate")),
    ("sb3_twinning.twins.box", ("box_twin", "box_twin_factory", "least_squares_weights")),
    ("sb3_twinning.experiments.records", ("EPISODE_FIELDS", "FINAL_FIELDS")),
    ("sb3_twinning.experiments.model_selection", ("run", "main")),
    ("sb3_twinning.hyperparams", ("default_path", "ALGORITHMS")),
    # 0.1 paths (CHANGELOG, "Deprecated")
    ("sb3_twinning.twin", ("PolynomialTwin", "load_twin", "save_twin", "calibrate")),
    (
        "sb3_twinning.twin.base",
        ("DigitalTwin", "LinearTanhPolicy", "Trajectories", "FitReport", "PolicyReport"),
    ),
    ("sb3_twinning.envs.database", ("generate_database",)),
    ("sb3_twinning.envs.analysis", ("pitch_authority", "cop_moment_at_hover")),
    ("sb3_twinning.envs.gp_actions", ("GP_LENGTH_SCALE", "gp_action_sequences")),
]


@pytest.mark.parametrize(("module", "names"), NAMES)
def test_public_names_import(module, names):
    imported = importlib.import_module(module)
    missing = [n for n in names if not hasattr(imported, n)]
    assert not missing, f"{module} lacks {missing}"


def test_the_01_aliases_are_the_new_objects():
    from sb3_twinning.common.twin import DigitalTwin, OptimizationReport
    from sb3_twinning.envs.fwmav.twin import FWMAVTwin
    from sb3_twinning.twin import PolynomialTwin
    from sb3_twinning.twin.base import DigitalTwin as OldDigitalTwin
    from sb3_twinning.twin.base import FitReport

    assert PolynomialTwin is FWMAVTwin and OldDigitalTwin is DigitalTwin and FitReport is OptimizationReport
