"""The two policy types of reinforcement twinning (paper §3.1) and how to name the other one."""

from __future__ import annotations

#: The policy trained by the model-free (DDPG/TD3) branch.
MODEL_FREE = "model_free"
#: The policy trained by the adjoint loop through the twin.
MODEL_BASED = "model_based"
POLICY_TYPES = (MODEL_FREE, MODEL_BASED)


def check_policy_type(which: str) -> str:
    """``which`` if it is a policy type, else ValueError naming the allowed ones.

    :param which: ``"model_free"`` or ``"model_based"``.
    """
    if which not in POLICY_TYPES:
        raise ValueError(f"policy type must be one of {POLICY_TYPES}, got {which!r}")
    return which


def counterpart(which: str) -> str:
    """The other policy type: model-free ⇄ model-based.

    :param which: ``"model_free"`` or ``"model_based"``.
    """
    return MODEL_FREE if check_policy_type(which) == MODEL_BASED else MODEL_BASED
