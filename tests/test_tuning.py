"""The tuning keys (:mod:`sb3_twinning.tuning`): what a search samples beyond an RT algorithm's own
arguments, taken by the tunable class that rl-zoo3 and the studies build."""

from __future__ import annotations

import pytest

from sb3_twinning import RTDDPG
from sb3_twinning.algorithms import Choice
from sb3_twinning.common.defaults import GENERIC_MODEL_BASED
from sb3_twinning.common.model_based import ModelBasedConfig
from sb3_twinning.experiments.study import Method, build_model
from sb3_twinning.tuning import is_tuning_key, model_class, tunable


def test_the_model_based_keys_replace_one_option_of_the_envs_default_update():
    """On Pendulum-v1 the default update is the generic one: a key changes that field and keeps the rest;
    on the drone it is the paper's."""
    model = tunable(RTDDPG)("Pendulum-v1", model_based_guard=False, model_based_n_starts=8)
    assert model.model_based == ModelBasedConfig.of(GENERIC_MODEL_BASED).with_(guard=False, n_starts=8)
    model = tunable(RTDDPG)("FWMAV-v0", model_based_terminal_value=True)
    assert model.model_based == ModelBasedConfig(terminal_value=True)
    given = tunable(RTDDPG)("FWMAV-v0", model_based={"starts": "replay"}, model_based_guard=True)
    assert given.model_based == ModelBasedConfig(starts="replay", guard=True)


def test_the_referee_keys_replace_one_field_of_the_envs_referee():
    from sb3_twinning.common.defaults import GENERIC_REFEREE
    from sb3_twinning.common.referee import RefereeConfig

    model = tunable(RTDDPG)("Pendulum-v1", referee_t_j=1.3)
    assert model.referee.config == RefereeConfig(t_j=1.3, **GENERIC_REFEREE)
    assert tunable(RTDDPG)("FWMAV-v0", referee_t_j=1.3).referee.config == RefereeConfig(t_j=1.3)
    given = tunable(RTDDPG)("Pendulum-v1", referee=RefereeConfig(c_pi=3), referee_t_w=0.1)
    assert given.referee.config == RefereeConfig(c_pi=3, t_w=0.1)


def test_bad_tuning_keys_are_refused_by_name():
    with pytest.raises(ValueError, match=r"model_based has no option \['bogus'\]; known: \['discount'"):
        tunable(RTDDPG)("FWMAV-v0", model_based_bogus=1)
    with pytest.raises(ValueError, match="referee_nope: the referee has no such field; known:"):
        tunable(RTDDPG)("FWMAV-v0", referee_nope=1)
    with pytest.raises(ValueError, match="model_based.starts must be one of"):
        tunable(RTDDPG)("FWMAV-v0", model_based_starts="buffer")
    with pytest.raises(ValueError, match="at least two options"):
        Choice((True,))


def test_a_method_with_a_tuning_key_is_built_as_the_tunable_class_and_one_without_as_the_plain_one():
    assert is_tuning_key("twin_lr") and is_tuning_key("referee_t_j") and is_tuning_key("model_based_guard")
    assert not is_tuning_key("gamma") and not is_tuning_key("model_based")
    assert model_class(RTDDPG, {"gamma": 0.9}) is RTDDPG
    assert model_class(RTDDPG, {"twin_lr": 0.1}) is tunable(RTDDPG)
    plain = build_model(Method("rtddpg", "FWMAV-v0", hyperparams={"n_mb_iterations": 3}), 0)
    assert type(plain) is RTDDPG
    keys = {"twin_policy_lr": 0.05, "referee_t_j": 1.2, "model_based_guard": True}
    model = build_model(Method("rtddpg", "FWMAV-v0", hyperparams=keys), 0)
    assert type(model) is tunable(RTDDPG) and isinstance(model, RTDDPG)
    assert model.twin.policy_lr == 0.05 and model.referee.config.t_j == 1.2 and model.model_based.guard
