"""The one way the package writes a file: a unique temporary file in the same folder, fsync, rename.

Readers see either the old file or the whole new one, never a partial write, and concurrent writers of the
same path cannot collide on a temporary name (each gets its own from ``tempfile.mkstemp``). The rename
replaces the destination's directory entry: a symlink at the destination is replaced, never written through.
:func:`real_folder` gives the folders to write into, each a real folder (never a symlink).
"""

from __future__ import annotations

import os
import stat
import tempfile
import warnings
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


def entry_kind(mode: int) -> str:
    """What a directory entry of ``st_mode`` ``mode`` is, for a message (``"a symlink"``, ``"a FIFO"``, ...).

    :param mode: its ``os.lstat`` ``st_mode``.
    """
    kinds = (
        (stat.S_ISLNK, "a symlink"),
        (stat.S_ISDIR, "a folder"),
        (stat.S_ISREG, "a file"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISSOCK, "a socket"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
    )
    return next((name for test, name in kinds if test(mode)), "not a regular file")


def non_folder_entry(root: str | Path, path: str | Path) -> Path | None:
    """The first entry between ``root`` and ``path`` (``path`` itself excluded) that exists but is not a real
    folder (a symlink, even to a folder; a file, a FIFO, ...), or None. Links are never followed.

    :param root: the folder ``path`` is inside (itself not checked: it is the caller's).
    :param path: a path below ``root``.
    """
    folder = Path(root)
    for part in Path(path).relative_to(root).parts[:-1]:
        folder = folder / part
        try:
            mode = os.lstat(folder).st_mode
        except FileNotFoundError:
            return None  # nothing deeper exists
        if not stat.S_ISDIR(mode):
            return folder
    return None


def real_folder(root: str | Path, *parts: str) -> Path:
    """The folder ``root/parts[0]/parts[1]/...``, every part a real folder: ``root`` is created if missing
    (with its parents; it is the caller's, e.g. ``--out``, and may be a link), each part is created if
    missing, and anything else in place of a part (a symlink, a file, a FIFO, ...) is moved aside to
    ``<name>.invalid`` (renamed, never followed or opened; a warning names it) and replaced by a real folder.

    :param root: the folder the parts are inside.
    :param parts: folder names, outermost first.
    :return: the innermost folder.
    """
    folder = Path(root)
    folder.mkdir(parents=True, exist_ok=True)
    for part in parts:
        folder = folder / part
        try:
            mode = os.lstat(folder).st_mode
        except FileNotFoundError:
            folder.mkdir(exist_ok=True)
            continue
        if not stat.S_ISDIR(mode):
            aside = folder.with_name(folder.name + ".invalid")
            os.replace(folder, aside)
            warnings.warn(
                f"{folder} was {entry_kind(mode)}; moved it to {aside.name} and made a real folder in its place "
                "(the package writes only to real folders inside the output folder)",
                stacklevel=2,
            )
            folder.mkdir()
    return folder
