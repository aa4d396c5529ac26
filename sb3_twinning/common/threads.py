"""Keep the user's torch thread count across calls into parallel numba kernels.

numba's OpenMP threading layer and torch can share one OpenMP runtime; a parallel numba region may then
reset the thread count torch uses (reported: ``torch.set_num_threads(1)``, one parallel database call,
and torch is back to 2 threads, which makes the small DDPG updates ~30× slower on a loaded 2-core
machine). :func:`preserve_torch_threads` restores the count the caller had.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def preserve_torch_threads() -> Iterator[None]:
    """Restore torch's intra-op thread count on exit if the block changed it (no-op without torch)."""
    torch = sys.modules.get("torch")
    before = torch.get_num_threads() if torch is not None else None
    try:
        yield
    finally:
        if torch is not None and torch.get_num_threads() != before:
            torch.set_num_threads(before)
