"""A small ADAM optimiser (Kingma & Ba 2014) for the twin's two loops (paper §3.3, Algorithm 1 steps 4, 6).

The proposal is separate from the commit so a step whose rollout diverges can be rejected without
touching the moments (see :meth:`Adam.propose` / :meth:`Adam.commit`); :func:`descend` is the one
propose/reject/commit loop that both twin loops (closure fit, policy optimisation) run.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

#: ``f(x) -> (cost, gradient)``; gradient None marks an unusable point (diverged or non-finite).
CostAndGradient = Callable[[np.ndarray], tuple[float, np.ndarray | None]]


class Adam:
    """ADAM with bias correction: m ← β1 m + (1−β1) g, v ← β2 v + (1−β2) g², x ← x − lr m̂ / (√v̂ + ε).

    :param size: number of parameters.
    :param lr: learning rate (> 0).
    :param beta1: first-moment decay in [0, 1).
    :param beta2: second-moment decay in [0, 1).
    :param eps: ε > 0.
    """

    def __init__(
        self, size: int, lr: float, beta1: float = 0.9, beta2: float = 0.999, eps: float = 1e-8
    ) -> None:
        if not (math.isfinite(lr) and lr > 0):
            raise ValueError(f"ADAM learning rate must be finite and > 0, got {lr!r}")
        if not (0 <= beta1 < 1 and 0 <= beta2 < 1):
            raise ValueError(f"ADAM betas must be in [0, 1), got {beta1!r}, {beta2!r}")
        if not (math.isfinite(eps) and eps > 0):
            raise ValueError(f"ADAM eps must be finite and > 0, got {eps!r}")
        self.lr, self.beta1, self.beta2, self.eps = float(lr), float(beta1), float(beta2), float(eps)
        self.m = np.zeros(size)
        self.v = np.zeros(size)
        self.t = 0

    def propose(self, x: np.ndarray, grad: np.ndarray, lr_scale: float = 1.0) -> tuple[np.ndarray, tuple]:
        """The next iterate and the moments that :meth:`commit` stores if it is accepted.

        :param x: current parameters.
        :param grad: gradient at ``x`` (must be finite).
        :param lr_scale: multiplies the learning rate for this step (step-size back-off after rejections).
        :return: (new parameters, pending moments).
        """
        if not np.all(np.isfinite(grad)):
            raise ValueError("ADAM got a non-finite gradient")
        t = self.t + 1
        m = self.beta1 * self.m + (1.0 - self.beta1) * grad
        v = self.beta2 * self.v + (1.0 - self.beta2) * grad * grad
        m_hat = m / (1.0 - self.beta1**t)
        v_hat = v / (1.0 - self.beta2**t)
        return x - self.lr * lr_scale * m_hat / (np.sqrt(v_hat) + self.eps), (m, v, t)

    def commit(self, pending: tuple) -> None:
        """Store the moments of an accepted proposal.

        :param pending: the second value returned by :meth:`propose`.
        """
        self.m, self.v, self.t = pending

    def state_dict(self) -> dict:
        """Moments, step count and hyperparameters (picklable copies)."""
        return {
            "lr": self.lr,
            "beta1": self.beta1,
            "beta2": self.beta2,
            "eps": self.eps,
            "m": self.m.copy(),
            "v": self.v.copy(),
            "t": self.t,
        }

    def load_state_dict(self, state: dict) -> None:
        """Restore :meth:`state_dict`.

        :param state: as returned by :meth:`state_dict`.
        """
        if np.shape(state["m"]) != self.m.shape:
            raise ValueError(f"ADAM state has {np.shape(state['m'])} moments, expected {self.m.shape}")
        self.lr, self.beta1, self.beta2, self.eps = state["lr"], state["beta1"], state["beta2"], state["eps"]
        self.m, self.v, self.t = np.array(state["m"]), np.array(state["v"]), int(state["t"])


def descend(
    adam: Adam, x: np.ndarray, cost: float, grad: np.ndarray, cost_and_gradient: CostAndGradient, n_iter: int
) -> tuple[np.ndarray, list[float], int]:
    """``n_iter`` ADAM iterations from ``x`` (with its finite ``cost`` and ``grad``), rejecting unusable steps.

    A step whose point gives no gradient (diverged rollout, non-finite cost or gradient) is rejected: the
    parameters and the moments stay, and the step size of the rest of the call is halved.

    :param adam: the optimiser (its moments are updated by accepted steps only).
    :param x: starting parameters.
    :param cost: cost at ``x``.
    :param grad: gradient at ``x``.
    :param cost_and_gradient: the objective.
    :param n_iter: iterations (accepted or rejected).
    :return: the last accepted parameters, the costs at ``x`` and after each accepted step, the rejections.
    """
    costs, rejected, lr_scale = [cost], 0, 1.0
    for _ in range(int(n_iter)):
        proposal, pending = adam.propose(x, grad, lr_scale)
        new_cost, new_grad = cost_and_gradient(proposal)
        if new_grad is None:
            rejected += 1
            lr_scale *= 0.5
            continue
        adam.commit(pending)
        x, grad = proposal, new_grad
        costs.append(new_cost)
    return x, costs, rejected
