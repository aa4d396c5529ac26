"""The hyperparameter files shipped with the package (rl-zoo3 format, keyed by env id), and their reader.

``rtddpg.yml`` is RTDDPG with paper Table 1 and the documented choices of
:mod:`sb3_twinning.common.defaults` (and a Pendulum-v1 entry), ``rttd3.yml`` the same with TD3 as the
model-free branch; ``ddpg.yml`` is the stand-alone DDPG with the same DDPG settings (rl-zoo3's
``ddpg``, no bootstrap), ``ddpg_bootstrap.yml`` the paper's baseline (the same, from the N_e GP bootstrap
episodes) and ``ddpg_tuned.yml`` its settings tuned on FWMAV-v0 (``docs/tuning.md``). Which algorithm
reads which file is the registry's :attr:`sb3_twinning.algorithms.Algorithm.hyperparams`. They are package
data, so they are found from an installed wheel as well as from a checkout (where the top-level
``hyperparams/`` folder is a symlink to this one)::

    from sb3_twinning.hyperparams import default_path

    default_path("rtddpg")  # .../site-packages/sb3_twinning/hyperparams/rtddpg.yml

:mod:`sb3_twinning.hyperparams.reader` reads such a file safely (the file is data, never code).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

__all__ = ["default_path", "shipped_files"]


def shipped_files() -> tuple[str, ...]:
    """The stems of the shipped ``*.yml`` files, sorted."""
    return tuple(sorted(r.name[:-4] for r in resources.files(__name__).iterdir() if r.name.endswith(".yml")))


def default_path(name: str) -> Path:
    """The shipped hyperparameter YAML ``<name>.yml``.

    :param name: one of :func:`shipped_files` (e.g. ``"rtddpg"``, ``"ddpg_tuned"``).
    :return: the path of the file inside the installed package.
    :raises ValueError: no such file is shipped.
    :raises FileNotFoundError: the package is not installed on a file system (e.g. imported from a zip
        archive), so there is no path to return.
    """
    if name not in shipped_files():
        raise ValueError(f"no shipped hyperparameter file {name!r}; shipped: {', '.join(shipped_files())}")
    resource = resources.files(__name__) / f"{name}.yml"
    if not isinstance(resource, Path) or not resource.is_file():
        raise FileNotFoundError(f"{name}.yml is not a file of the installed package: {resource}")
    return resource
