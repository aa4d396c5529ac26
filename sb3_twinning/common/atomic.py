"""The one way the package writes a file: a unique temporary file in the same folder, fsync, rename.

Readers see either the old file or the whole new one, never a partial write, and concurrent writers of the
same path cannot collide on a temporary name (each gets its own from ``tempfile.mkstemp``).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO


def atomic_write(path: str | Path, write: Callable[[IO[bytes]], object]) -> Path:
    """Create ``path`` atomically with the bytes ``write(handle)`` puts into a binary file handle.

    :param path: destination (its folder is created if needed).
    :param write: called once with the open temporary file.
    :return: the destination path.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            write(handle)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically.

    :param path: destination.
    :param text: the content.
    """
    return atomic_write(path, lambda handle: handle.write(text.encode("utf-8")))
