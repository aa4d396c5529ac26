"""The tracking reward of paper eqs. (2)–(3), shared by the environment and the twin's J_a."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class RewardParts(NamedTuple):
    """Reward r_k = position + velocity (both ≤ 0), eq. (2)."""

    reward: np.ndarray
    position: np.ndarray
    velocity: np.ndarray


class TrackingReward:
    """r(e) = −‖e_pos‖² − η ‖e_vel ∘ h(e_pos)‖², h(e_pos) = exp(−e_pos ∘ e_pos / σ²) (eqs. 2–3).

    ``e`` is the tracking error [ẋ, ż, θ̇, x, z, θ] − s̃; its last axis must have length 6. All methods
    are vectorised over leading axes.

    :param eta: η, weight of the velocity term.
    :param sigma: σ = [σ_x, σ_z, σ_θ], width of the Gaussian gate.
    """

    def __init__(self, eta: float, sigma: tuple[float, ...] | np.ndarray) -> None:
        sigma_arr = np.asarray(sigma, dtype=np.float64)
        if sigma_arr.shape != (3,) or np.any(sigma_arr <= 0) or not np.all(np.isfinite(sigma_arr)):
            raise ValueError(f"sigma must be 3 finite positive numbers, got {sigma!r}")
        if not (np.isfinite(eta) and eta >= 0):
            raise ValueError(f"eta must be finite and >= 0, got {eta!r}")
        self.eta = float(eta)
        self.inv_sigma2 = 1.0 / sigma_arr**2

    def parts(self, e: np.ndarray) -> RewardParts:
        """Reward and its position and velocity parts.

        :param e: tracking error(s), shape (..., 6).
        """
        e = np.asarray(e, dtype=np.float64)
        e_vel, e_pos = e[..., :3], e[..., 3:]
        h = np.exp(-e_pos * e_pos * self.inv_sigma2)
        position = -np.sum(e_pos * e_pos, axis=-1)
        velocity = -self.eta * np.sum((e_vel * h) ** 2, axis=-1)
        return RewardParts(position + velocity, position, velocity)

    def __call__(self, e: np.ndarray) -> np.ndarray:
        """r(e), shape (...).

        :param e: tracking error(s), shape (..., 6).
        """
        return self.parts(e).reward

    def gradient(self, e: np.ndarray) -> np.ndarray:
        """∂r/∂e, shape (..., 6).

        :param e: tracking error(s), shape (..., 6).
        """
        e = np.asarray(e, dtype=np.float64)
        e_vel, e_pos = e[..., :3], e[..., 3:]
        h2 = np.exp(-2.0 * e_pos * e_pos * self.inv_sigma2)
        d_vel = -2.0 * self.eta * e_vel * h2
        d_pos = -2.0 * e_pos + self.eta * e_vel * e_vel * h2 * 4.0 * e_pos * self.inv_sigma2
        return np.concatenate([d_vel, d_pos], axis=-1)
