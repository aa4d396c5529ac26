"""The hyperparameter files shipped with the package (rl-zoo3 format, keyed by env id).

``rtddpg.yml`` is RTDDPG with paper Table 1 and the documented choices of
:mod:`sb3_twinning.common.defaults` (and a Pendulum-v1 entry), ``rttd3.yml`` the same with TD3 as the
model-free branch; ``ddpg.yml`` is the stand-alone DDPG with the same DDPG settings (rl-zoo3's
``ddpg``, no bootstrap) and ``ddpg_bootstrap.yml`` the paper's baseline (the same, from the N_e GP bootstrap
episodes). They are package data, so they are found from an installed wheel as well as from a checkout
(where the top-level ``hyperparams/`` folder is a symlink to this one)::

    from sb3_twinning.hyperparams import default_path

    default_path("rtddpg")  # .../site-packages/sb3_twinning/hyperparams/rtddpg.yml

This module imports nothing from the rest of the package (it is a leaf of the layer graph).
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

__all__ = ["ALGORITHMS", "default_path"]

#: Algorithms with a shipped hyperparameter file ``<algo>.yml``.
ALGORITHMS: tuple[str, ...] = ("rtddpg", "rttd3", "ddpg", "ddpg_bootstrap", "ddpg_tuned")


def default_path(algo: str) -> Path:
    """The shipped hyperparameter YAML of ``algo``.

    :param algo: one of :data:`ALGORITHMS`.
    :return: the path of ``<algo>.yml`` inside the installed package.
    :raises ValueError: ``algo`` has no shipped file.
    :raises FileNotFoundError: the file is missing (a broken installation) or the package is not installed
        on a file system (e.g. imported from a zip archive), so there is no path to return.
    """
    if algo not in ALGORITHMS:
        raise ValueError(
            f"no shipped hyperparameter file for algo {algo!r}; available: {', '.join(ALGORITHMS)}"
        )
    resource = files(__name__) / f"{algo}.yml"
    if not isinstance(resource, Path) or not resource.is_file():
        raise FileNotFoundError(f"{algo}.yml is not a file of the installed package: {resource}")
    return resource
