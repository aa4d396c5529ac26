"""Default digital twin of ``FWMAV-v0``: the M3 polynomial surrogate built from the env's own config.

The only drone-specific glue of RTDDPG; it is imported lazily when no ``twin`` is passed.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

from stable_baselines3.common.vec_env import VecEnv

from sb3_twinning.twin.base import DigitalTwin

#: The paper's closure model set (Table 1: 39 parameters).
DEFAULT_MODEL_SET = "M3"


def default_twin_factory(env: VecEnv) -> Callable[[], DigitalTwin]:
    """A picklable factory of the M3 ``PolynomialTwin`` with the config of the (wrapped) ``FWMAV-v0``.

    :param env: the training VecEnv; must wrap ``FWMAVEnv``, otherwise pass ``twin=`` to RTDDPG.
    """
    from sb3_twinning.envs.fwmav import FWMAVEnv
    from sb3_twinning.twin.surrogate import PolynomialTwin

    unwrapped = env.get_attr("unwrapped")[0]
    if not isinstance(unwrapped, FWMAVEnv):
        raise ValueError(
            f"no default twin for {type(unwrapped).__name__}: pass twin=<DigitalTwin or factory> to RTDDPG "
            "(the default M3 twin only exists for FWMAV-v0)"
        )
    return functools.partial(PolynomialTwin, DEFAULT_MODEL_SET, unwrapped.config)
