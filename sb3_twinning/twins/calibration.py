"""Offline calibration of a twin: ADAM on J_p (eq. 10) with a geometrically decaying learning rate.

Paper §5.1 and case 1 start RT from an offline-calibrated M3. :meth:`DigitalTwin.fit` runs a fixed
learning rate (RT's n_G = 50 iterations per episode); an offline fit from near-zero weights converges
much further when the rate decays, so :func:`calibrate` runs ``fit`` in blocks of decreasing rate.
"""

from __future__ import annotations

import numpy as np
from tqdm.auto import tqdm

from sb3_twinning.common.trajectories import Trajectories
from sb3_twinning.common.twin import OptimizationReport
from sb3_twinning.twins.polynomial import PolynomialTwin


def calibrate(
    twin: PolynomialTwin,
    data: Trajectories,
    n_iter: int = 10000,
    lr: float = 0.02,
    lr_final: float = 2e-3,
    blocks: int = 20,
    progress: bool = False,
) -> OptimizationReport:
    """``n_iter`` ADAM iterations on w_p, the rate decaying from ``lr`` to ``lr_final`` over ``blocks``.

    The twin's own learning rate is restored afterwards; its ADAM moments carry the calibration.

    :param twin: the twin to calibrate (weights updated in place).
    :param data: recorded trajectories.
    :param n_iter: total iterations (≥ ``blocks``).
    :param lr: first block's learning rate.
    :param lr_final: last block's learning rate (0 < lr_final ≤ lr).
    :param blocks: number of constant-rate blocks (≥ 2).
    :param progress: show a progress bar over the iterations.
    :return: the costs of all blocks concatenated, the total rejections, and whether the last block diverged.
    """
    if int(blocks) != blocks or blocks < 2:
        raise ValueError(f"blocks must be an integer >= 2, got {blocks!r}")
    if int(n_iter) != n_iter or n_iter < blocks:
        raise ValueError(f"n_iter must be an integer >= blocks = {blocks}, got {n_iter!r}")
    if not (0 < lr_final <= lr):
        raise ValueError(f"need 0 < lr_final <= lr, got lr={lr!r}, lr_final={lr_final!r}")
    base_lr, costs, rejected = twin.lr, [], 0
    sizes = np.diff(np.linspace(0, n_iter, blocks + 1).round().astype(int))
    bar = tqdm(
        total=int(n_iter), desc="offline twin calibration", unit="it", disable=not progress, mininterval=2.0
    )
    try:
        for block, size in enumerate(sizes):
            twin.lr = lr * (lr_final / lr) ** (block / (blocks - 1))
            report = twin.fit(data, int(size))
            costs.append(report.costs if block == 0 else report.costs[1:])
            rejected += report.n_rejected
            bar.update(int(size))
            bar.set_postfix(J_p=f"{report.costs[-1]:.3g}")
    finally:
        twin.lr = base_lr
        bar.close()
    return OptimizationReport(np.concatenate(costs), rejected, report.diverged)
