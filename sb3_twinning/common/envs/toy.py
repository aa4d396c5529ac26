"""A drone-free toy for the RT machinery: a linear gymnasium env and an exact linear DigitalTwin.

The template for a new environment (``docs/architecture.md``) and the proof that the core runs without
the drone: ``RTDDPG(ToyLinearEnv(), bootstrap_actions=toy_bootstrap)`` trains with the env's own twin.

Env: s_{k+1} = A s_k + B a_k (position/velocity, one force), target s̃ = [1, 0], observation e = s − s̃,
reward r = −‖e‖², ``info["state"] = s``, episodes of ``N_STEPS`` steps ending by truncation.
Twin: the same model class with weights w = [vec(A), vec(B)]; J_p (eq. 10 without Δt and α_p) and J_a
(eq. 13) are differentiated with torch autograd, and both loops run ADAM (eqs. 11–14 by autograd instead of
an adjoint: fine for 6 weights and 10 steps). The policies it evaluates and optimises are eq. (6)
(:class:`~sb3_twinning.common.twin_policies.LinearTanhPolicy`) or a squashed MLP
(:class:`~sb3_twinning.common.twin_policies.SquashedMLP`), evaluated in torch layer by layer.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from gymnasium import spaces

from sb3_twinning.common.trajectories import Trajectories
from sb3_twinning.common.twin import DigitalTwin, OptimizationReport
from sb3_twinning.common.twin_policies import LinearTanhPolicy, TwinPolicy

N_STEPS = 10
A_TRUE = np.array([[1.0, 0.1], [0.0, 0.9]])
B_TRUE = np.array([[0.0], [0.1]])
TARGET = np.array([1.0, 0.0])
LOW, HIGH = np.array([-1.0]), np.array([2.0])


class ToyLinearEnv(gym.Env):
    """Linear point mass driven to s̃ = [1, 0]; the dynamics are deterministic."""

    def __init__(self) -> None:
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(2,), dtype=np.float32)
        self.action_space = spaces.Box(LOW.astype(np.float32), HIGH.astype(np.float32), dtype=np.float32)
        self._s = np.zeros(2)
        self._k = 0

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        """Start at rest at the origin.

        :param seed: seed for ``self.np_random``.
        :param options: unused.
        """
        super().reset(seed=seed)
        self._s, self._k = np.zeros(2), 0
        return (self._s - TARGET).astype(np.float32), {"state": self._s.copy()}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        """One step of s ← A s + B a (action clipped to the bounds).

        :param action: the force, shape (1,).
        """
        a = np.clip(np.asarray(action, dtype=np.float64), LOW, HIGH)
        self._s = A_TRUE @ self._s + B_TRUE @ a
        self._k += 1
        e = self._s - TARGET
        return e.astype(np.float32), -float(e @ e), False, self._k >= N_STEPS, {"state": self._s.copy()}

    def recommended_settings(self) -> dict[str, Any]:
        """RT's settings on this env (``sb3_twinning.common.settings.SettingsProvider``): the paper's (the toy env is the template of an env like the drone)."""
        from sb3_twinning.common.defaults import PAPER_SETTINGS

        return dict(PAPER_SETTINGS)

    def default_twin(
        self, start: str | Path, seed: int | None, **twin_kwargs: Any
    ) -> tuple[DigitalTwin, Callable[[], DigitalTwin], bool]:
        """The exact twin (``sb3_twinning.common.twin_start.DefaultTwinProvider``); RT applies ``start``.

        :param start: ``twin_start`` (none is handled here).
        :param seed: unused (the default twin is the true model).
        :param twin_kwargs: :class:`ToyTwin` options (``weights``, ``lr``, ``policy_lr``).
        """
        factory = functools.partial(ToyTwin, **twin_kwargs) if twin_kwargs else ToyTwin
        return factory(), factory, False


#: Hidden activations of :data:`~sb3_twinning.common.twin_policies.ACTIVATIONS` in torch (torch's defaults).
_TORCH_ACTIVATIONS: dict[str, Callable[[th.Tensor], th.Tensor]] = {
    "Identity": lambda z: z,
    "ReLU": th.relu,
    "Tanh": th.tanh,
    "LeakyReLU": lambda z: th.nn.functional.leaky_relu(z, 0.01),
    "ELU": th.nn.functional.elu,
}


def torch_policy(policy: TwinPolicy, params: th.Tensor, e: th.Tensor) -> th.Tensor:
    """π(e; w_a) of eq. (6) or its MLP form (``SquashedMLP``) in torch, with the flat parameters ``params``
    (differentiable in them: a twin written in torch gets its policy gradient by autograd).

    Both forms store W_0, b_0, W_1, b_1, … flat (for eq. 6 that is [vec(W), b]).

    :param policy: the policy (its sizes, activation and action bounds).
    :param params: its flat parameters w_a as a tensor.
    :param e: inputs, shape (..., obs_dim).
    """
    if isinstance(policy, LinearTanhPolicy):
        sizes, activation = (policy.weight.shape[1], policy.weight.shape[0]), "Identity"
    else:
        sizes, activation = policy.sizes, policy.activation
    h, start = e, 0
    for layer, (n_in, n_out) in enumerate(zip(sizes[:-1], sizes[1:], strict=True)):
        weight = params[start : start + n_out * n_in].reshape(n_out, n_in)
        start += n_out * n_in
        h = h @ weight.T + params[start : start + n_out]
        start += n_out
        if layer < len(sizes) - 2:
            h = _TORCH_ACTIVATIONS[activation](h)
    low, high = th.as_tensor(policy.low), th.as_tensor(policy.high)
    return low + 0.5 * (th.tanh(h) + 1.0) * (high - low)


class ToyTwin(DigitalTwin):
    """Exact-class linear twin s_{k+1} = A_w s + B_w a with ADAM on w (persistent moments for the fit).

    ``calls`` logs the interface methods RT called, in order (the event order of ``docs/rtddpg.md``).

    :param weights: initial w = [vec(A), vec(B)] (6 entries); default the true model.
    :param lr: ADAM step of the fit.
    :param policy_lr: ADAM step of the policy optimisation.
    """

    state_dim = 2
    action_dim = 1
    horizon = N_STEPS

    def __init__(self, weights: np.ndarray | None = None, lr: float = 0.01, policy_lr: float = 0.05) -> None:
        true = np.concatenate([A_TRUE.ravel(), B_TRUE.ravel()])
        self._w = th.tensor(true if weights is None else weights, dtype=th.float64)
        self.lr, self.policy_lr = lr, policy_lr
        self._m = th.zeros(6, dtype=th.float64)
        self._v = th.zeros(6, dtype=th.float64)
        self._t = 0
        self.calls: list[str] = []

    def _step(self, w: th.Tensor, s: th.Tensor, a: th.Tensor) -> th.Tensor:
        """s_{k+1} = A_w s_k + B_w a_k, batched over leading axes."""
        return s @ w[:4].reshape(2, 2).T + a @ w[4:].reshape(2, 1).T

    def _jp(self, data: Trajectories, w: th.Tensor) -> th.Tensor:
        """J_p: open-loop replay mismatch summed over the steps each trajectory has, mean over trajectories."""
        loss = th.zeros((), dtype=th.float64)
        for batch in data.by_length():  # an early-ended episode's padding is not data
            states, actions = th.as_tensor(batch.states), th.as_tensor(batch.actions)
            s, part = states[:, 0], th.zeros((), dtype=th.float64)
            for k in range(actions.shape[1]):
                s = self._step(w, s, actions[:, k])
                part = part + ((s - states[:, k + 1]) ** 2).sum(dim=1).mean()
            loss = loss + part * (len(batch) / len(data))
        return loss

    def _ja(self, policy: TwinPolicy, params: th.Tensor, w: th.Tensor) -> th.Tensor:
        """J_a = Σ_k ‖s_k − s̃‖² of the closed-loop episode of ``policy`` with parameters ``params``."""
        target = th.as_tensor(TARGET)
        s, cost = th.zeros(2, dtype=th.float64), th.zeros((), dtype=th.float64)
        for _ in range(N_STEPS):
            s = self._step(w, s, torch_policy(policy, params, s - target))
            cost = cost + ((s - target) ** 2).sum()
        return cost

    def assimilation_cost(self, data: Trajectories) -> float:
        """J_p of the current weights.

        :param data: recorded trajectories.
        """
        self.calls.append("assimilation_cost")
        return float(self._jp(data, self._w))

    def fit(self, data: Trajectories, n_iter: int) -> OptimizationReport:
        """``n_iter`` ADAM steps on w (persistent moments).

        :param data: the assimilation buffer.
        :param n_iter: n_G.
        """
        self.calls.append("fit")
        costs = []
        for _ in range(n_iter):
            w = self._w.clone().requires_grad_(True)
            loss = self._jp(data, w)
            (grad,) = th.autograd.grad(loss, w)
            costs.append(float(loss.detach()))
            self._t += 1
            self._m = 0.9 * self._m + 0.1 * grad
            self._v = 0.999 * self._v + 0.001 * grad**2
            m_hat, v_hat = self._m / (1 - 0.9**self._t), self._v / (1 - 0.999**self._t)
            self._w = self._w - self.lr * m_hat / (th.sqrt(v_hat) + 1e-8)
        costs.append(float(self._jp(data, self._w)))
        return OptimizationReport(np.array(costs))

    def policy_cost(self, policy: TwinPolicy) -> float:
        """J_a of ``policy`` (inf if not finite).

        :param policy: the eq.-(6) or MLP policy.
        """
        self.calls.append("policy_cost")
        cost = float(self._ja(policy, th.as_tensor(policy.params), self._w))
        return cost if math.isfinite(cost) else math.inf

    def optimize_policy(self, policy: TwinPolicy, n_iter: int) -> tuple[TwinPolicy, OptimizationReport]:
        """``n_iter`` ADAM steps on w_a (fresh moments).

        :param policy: the starting eq.-(6) or MLP policy (not modified).
        :param n_iter: n_mb.
        """
        self.calls.append("optimize_policy")
        params = th.as_tensor(policy.params).clone()
        m, v, costs = th.zeros_like(params), th.zeros_like(params), []
        for t in range(1, n_iter + 1):
            p = params.clone().requires_grad_(True)
            cost = self._ja(policy, p, self._w)
            (grad,) = th.autograd.grad(cost, p)
            costs.append(float(cost.detach()))
            m, v = 0.9 * m + 0.1 * grad, 0.999 * v + 0.001 * grad**2
            params = params - self.policy_lr * (m / (1 - 0.9**t)) / (th.sqrt(v / (1 - 0.999**t)) + 1e-8)
        new = policy.with_params(params.numpy())
        costs.append(float(self._ja(policy, params, self._w)))
        return new, OptimizationReport(np.array(costs))

    def get_weights(self) -> np.ndarray:
        """w = [vec(A), vec(B)] as a copy."""
        return self._w.numpy().copy()

    def set_weights(self, weights: np.ndarray) -> None:
        """Replace w.

        :param weights: 6 numbers.
        """
        w = np.asarray(weights, dtype=np.float64).reshape(-1)
        if w.shape != (6,):
            raise ValueError(f"toy twin weights must have 6 entries, got {w.shape}")
        self._w = th.tensor(w)

    def get_state(self) -> dict:
        """Weights and the fit's ADAM moments."""
        return {
            "w": self.get_weights(),
            "m": self._m.numpy().copy(),
            "v": self._v.numpy().copy(),
            "t": self._t,
        }

    def set_state(self, state: dict) -> None:
        """Restore :meth:`get_state`.

        :param state: a dict from :meth:`get_state`.
        """
        self.set_weights(state["w"])
        self._m, self._v, self._t = th.tensor(state["m"]), th.tensor(state["v"]), int(state["t"])


def toy_bootstrap(
    rng: np.random.Generator, n: int, n_steps: int, low: np.ndarray, high: np.ndarray
) -> np.ndarray:
    """Uniform random open-loop actions (stands in for the GP sequences of the drone).

    :param rng: the generator.
    :param n: number of sequences.
    :param n_steps: actions per sequence.
    :param low: lower bounds.
    :param high: upper bounds.
    """
    return rng.uniform(low, high, size=(n, n_steps, low.shape[0]))
