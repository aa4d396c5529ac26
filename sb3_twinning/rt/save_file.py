"""What an RT save file holds beyond SB3's, and the check that a file is one.

SB3's ``save`` writes a zip with ``data`` (the pickled attributes) and ``policy.pth`` (the policy's state
dict: both actors, critic, targets, the live flag). RT adds the twin's state and the global RNG states
(:func:`capture_rng`), which ``load`` restores so that training continued after a load equals not stopping.
"""

from __future__ import annotations

import random
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import torch as th


def capture_rng() -> dict[str, Any]:
    """The global numpy, torch and Python RNG states (SB3 seeds and draws from all three)."""
    return {
        "numpy": np.random.get_state(),  # noqa: NPY002 (SB3 seeds the legacy global RNG)
        "torch": th.get_rng_state(),
        "python": random.getstate(),
    }


def restore_rng(state: dict[str, Any]) -> None:
    """Restore what :func:`capture_rng` returned.

    :param state: the captured states.
    """
    np.random.set_state(state["numpy"])  # noqa: NPY002
    th.set_rng_state(state["torch"])
    random.setstate(state["python"])


def check_save_file(path: str | Path, algorithm: str) -> None:
    """ValueError naming ``path`` unless it is a readable zip holding SB3's ``data`` and ``policy.pth``.

    :param path: a save file (``.zip`` added if missing, like SB3).
    :param algorithm: the algorithm's name, for the message (``"RTDDPG"``).
    """
    file = Path(path)
    if not file.exists() and file.suffix != ".zip":
        file = file.with_suffix(file.suffix + ".zip") if file.suffix else file.with_suffix(".zip")
    if not file.is_file():
        raise ValueError(f"no {algorithm} save file at {path!s} (nor {file})")
    if not zipfile.is_zipfile(file):
        raise ValueError(f"{file} is not a zip file: not an {algorithm} save (truncated or another format)")
    try:
        with zipfile.ZipFile(file) as archive:
            names, broken = set(archive.namelist()), archive.testzip()
    except (zipfile.BadZipFile, OSError, EOFError) as exc:
        raise ValueError(f"{file} is a damaged zip file: {exc}") from exc
    missing = sorted({"data", "policy.pth"} - names)
    if broken is not None or missing:
        what = f"a corrupt member {broken!r}" if broken is not None else f"no {missing}"
        raise ValueError(f"{file} is not a complete {algorithm} save: it has {what}")
