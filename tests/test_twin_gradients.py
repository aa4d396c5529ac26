"""Adjoint gradients of J_p (eqs. 10–12) and J_a (eqs. 13–14) against finite differences and torch autograd.

Tolerances (documented in docs/twin.md): at the default grid (M = 2 RK4 sub-steps per cycle) the adjoint
is the exact gradient of the discrete cost, so it matches central finite differences (h = 1e-6) to
better than 1e-6 relative (max-norm) and torch autograd of the same forward pass to 1e-9. As the grid is
refined the discrete gradient converges to the gradient of the continuous-time cost at 4th order.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from sb3_twinning.common.gp_actions import gp_action_sequences
from sb3_twinning.common.trajectories import Trajectories
from sb3_twinning.common.twin_policies import LinearTanhPolicy
from sb3_twinning.envs.fwmav.config import FWMAVConfig
from sb3_twinning.envs.fwmav.frames import g2, inertial_velocity
from sb3_twinning.envs.fwmav.twin import FWMAVTwin
from sb3_twinning.twins.polynomial import simpson_weights

CFG = FWMAVConfig()
LOW, HIGH = np.array(CFG.action_low), np.array(CFG.action_high)


def _weights(model: str, seed: int = 3) -> np.ndarray:
    n = FWMAVTwin(model, CFG).model.n_weights
    return np.random.default_rng(seed).normal(0.0, 0.02, n)


def _data(n: int = 3, seed: int = 0) -> Trajectories:
    rng = np.random.default_rng(seed)
    actions = gp_action_sequences(rng, n, CFG.n_cycles, LOW, HIGH, length_scale=4.0)  # rough actions
    states = rng.normal(0.0, 0.3, (n, CFG.n_cycles + 1, 6))
    states[:, 0] = rng.normal(0.0, 0.1, (n, 6))  # non-zero initial states exercise the conversion
    return Trajectories(states, actions)


def _policy(seed: int = 1) -> LinearTanhPolicy:
    rng = np.random.default_rng(seed)
    return LinearTanhPolicy(rng.normal(0, 0.5, (3, 6)), rng.normal(0, 0.5, 3), LOW, HIGH)


def _central_fd(fun, x: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    grad = np.zeros_like(x)
    for i in range(x.size):
        step = np.zeros_like(x)
        step[i] = eps
        grad[i] = (fun(x + step) - fun(x - step)) / (2 * eps)
    return grad


def _rel_err(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.mark.parametrize("model", ["M1", "M3", "M5"])
def test_assimilation_gradient_matches_finite_differences(model):
    weights = np.array([0.5, 2.0, 1.0, 3.0, 1.0, 0.2])  # non-uniform state weights q_j of J_p
    twin = FWMAVTwin(model, CFG, weights=_weights(model), alpha_p=1e-3, state_weights=weights)
    data = _data()
    cost, grad = twin.assimilation_gradient(data)
    assert np.isfinite(cost) and grad.shape == (twin.model.n_weights,)
    fd = _central_fd(lambda w: twin.assimilation_gradient(data, w)[0], twin.get_weights())
    assert _rel_err(grad, fd) < 1e-6


@pytest.mark.parametrize("model", ["M3", "M5"])
def test_policy_gradient_matches_finite_differences(model):
    twin = FWMAVTwin(model, CFG, weights=_weights(model))
    policy = _policy()
    cost, grad = twin.policy_gradient(policy)
    assert np.isfinite(cost) and grad.shape == (21,)
    fd = _central_fd(lambda p: twin.policy_cost(policy.with_params(p)), policy.params)
    assert _rel_err(grad, fd) < 1e-6


def test_gradient_converges_as_the_grid_is_refined():
    """Discrete gradients at M = 2, 4, 8 approach the continuous-time one (M = 64) at ≳ 4th order."""
    data, weights = _data(2), _weights("M3")

    def grads(substeps: int) -> tuple[np.ndarray, np.ndarray]:
        twin = FWMAVTwin("M3", CFG, weights=weights, substeps=substeps)
        return twin.assimilation_gradient(data)[1], twin.policy_gradient(_policy())[1]

    ref_p, ref_a = grads(64)
    errors = np.array(
        [[_rel_err(g, r) for g, r in zip(grads(m), (ref_p, ref_a), strict=True)] for m in (2, 4, 8)]
    )
    assert np.all(errors[0] < 3e-2)  # default grid: J_p 0.3 %, J_a 1.9 % from the continuous-time gradient
    assert np.all(errors[1] < errors[0] / 8) and np.all(errors[2] < errors[1] / 8)


def _torch_assimilation_cost(twin: FWMAVTwin, data: Trajectories, w: torch.Tensor) -> torch.Tensor:
    """J_p of the same discrete forward pass (RK4, Simpson cycle averages) written with torch ops."""
    c = torch.as_tensor(twin._constants)
    gravity, a_inv, v_inv, out = c[0], c[1:4], c[4:7], c[7:10]
    weights = w.reshape(3, -1)
    quad, h = torch.as_tensor(simpson_weights(twin.substeps)), twin.dt / twin.substeps

    def rhs(s: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        variables = torch.cat([a * a_inv, s[:, :3] * v_inv], dim=1)
        phi = torch.stack(
            [torch.prod(variables ** torch.as_tensor(m), dim=1) for m in twin.model.monomials], 1
        )
        g1 = (phi @ weights.T) * out
        rows = g2(s[:, 0], s[:, 1], s[:, 2], torch.sin(s[:, 5]), torch.cos(s[:, 5]), gravity)
        return torch.stack([rows[i] + (g1[:, i] if i < 3 else 0.0) for i in range(6)], dim=1)

    def observe(s: torch.Tensor) -> torch.Tensor:
        xd, zd = inertial_velocity(s[:, 0], s[:, 1], torch.sin(s[:, 5]), torch.cos(s[:, 5]))
        return torch.stack([xd, zd, s[:, 2], s[:, 3], s[:, 4], s[:, 5]], dim=1)

    states, actions = torch.as_tensor(data.states), torch.as_tensor(data.actions)
    s0 = states[:, 0]
    th = s0[:, 5]
    u = s0[:, 0] * torch.cos(th) + s0[:, 1] * torch.sin(th)
    wv = s0[:, 0] * torch.sin(th) - s0[:, 1] * torch.cos(th)
    s = torch.stack([u, wv, s0[:, 2], s0[:, 3], s0[:, 4], s0[:, 5]], dim=1)
    cost = torch.zeros((), dtype=torch.float64)
    for k in range(actions.shape[1]):
        a = actions[:, k]
        ybar = quad[0] * observe(s)
        for m in range(twin.substeps):
            k1 = rhs(s, a)
            k2 = rhs(s + 0.5 * h * k1, a)
            k3 = rhs(s + 0.5 * h * k2, a)
            k4 = rhs(s + h * k3, a)
            s = s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            ybar = ybar + quad[m + 1] * observe(s)
        cost = cost + twin.dt * torch.sum((ybar - states[:, k + 1]) ** 2)
    n_cyc = actions.shape[1]
    return cost / len(data) + twin.alpha_p * n_cyc * twin.dt * torch.sum(w * w)


def test_assimilation_gradient_matches_torch_autograd():
    twin = FWMAVTwin("M4", CFG, weights=0.2 * _weights("M4"), alpha_p=1e-2)
    data = _data()
    cost, grad = twin.assimilation_gradient(data)
    w = torch.tensor(twin.get_weights(), requires_grad=True)
    torch_cost = _torch_assimilation_cost(twin, data, w)
    torch_cost.backward()
    assert abs(torch_cost.item() - cost) < 1e-10 * abs(cost)
    assert _rel_err(grad, w.grad.numpy()) < 1e-9


def test_jacobian_kernels_match_finite_differences_of_rhs():
    """The sympy-derived λᵀ∂f/∂s, λᵀ∂f/∂a, λᵀ∂f/∂w_p kernels against differences of the rhs kernel."""
    twin = FWMAVTwin("M5", CFG, weights=_weights("M5"))
    k, rng = twin._kernels, np.random.default_rng(4)
    s, a, lam, wp = (
        rng.normal(0, 1, 6),
        LOW + (HIGH - LOW) * rng.random(3),
        rng.normal(0, 1, 6),
        twin.get_weights(),
    )

    work = k.kernel_scratch(twin._constants)

    def f(s_, a_, w_):
        out = np.zeros(6)
        k.rhs(s_, a_, w_, twin._constants, out, work)
        return lam @ out

    s_bar, w_bar, a_bar, s_bar2 = np.zeros(6), np.zeros(wp.size), np.zeros(3), np.zeros(6)
    k.vjp_w(s, a, wp, twin._constants, lam, s_bar, w_bar, work)
    k.vjp_a(s, a, wp, twin._constants, lam, s_bar2, a_bar, work)
    np.testing.assert_allclose(s_bar, s_bar2)
    assert _rel_err(s_bar, _central_fd(lambda x: f(x, a, wp), s)) < 1e-7
    assert _rel_err(a_bar, _central_fd(lambda x: f(s, x, wp), a, 1e-8)) < 1e-6
    assert _rel_err(w_bar, _central_fd(lambda x: f(s, a, x), wp)) < 1e-7
