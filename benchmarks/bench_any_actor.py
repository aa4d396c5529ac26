"""The twin's policy gradient for an MLP actor: compiled adjoint vs torch autograd of the same rollout.

Run: ``python benchmarks/bench_any_actor.py``. On Pendulum-v1's generic polynomial twin (degree 2, RK4 with
2 sub-steps, H = 50 steps from 5 start states, the exact reward), for an actor of sizes 3-64-64-1 (ReLU),
prints the median time of one J_a gradient by the compiled path (the twin's adjoint composed with the MLP's
reverse pass, ``integrator.backward_closed_mlp``) and by torch autograd through the same discrete forward
pass written in torch, their ratio, and the largest relative difference of the two gradients.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch as th
from bench_twin import median_seconds

from sb3_twinning.common.envs.toy import torch_policy
from sb3_twinning.common.twin_policies import SquashedMLP
from sb3_twinning.twins.box import box_twin
from sb3_twinning.twins.reward import pendulum_reward, user_reward


def torch_cost(twin, policy: SquashedMLP, params: th.Tensor, starts: np.ndarray) -> th.Tensor:
    """J_a of the same discrete rollout as the compiled kernels (RK4, end-of-step reporting), in torch."""
    c = th.as_tensor(twin.system_constants)
    d, m = twin.state_dim, twin.action_dim
    weights = th.as_tensor(twin.get_weights()).reshape(d, -1)
    exps = th.as_tensor(np.array(twin.model.monomials), dtype=th.float64)

    def rhs(s: th.Tensor, a: th.Tensor) -> th.Tensor:
        z = th.cat([s * c[:d], a * c[d : d + m]], dim=1)
        phi = th.prod(z[:, None, :] ** exps[None], dim=2)
        return (phi @ weights.T) * c[d + m :]

    s = th.as_tensor(starts)
    h = twin.dt / twin.substeps
    cost = th.zeros((), dtype=th.float64)
    for _ in range(twin.horizon):
        a = torch_policy(policy, params, s)
        before = s
        for _ in range(twin.substeps):
            k1 = rhs(s, a)
            k2 = rhs(s + 0.5 * h * k1, a)
            k3 = rhs(s + 0.5 * h * k2, a)
            k4 = rhs(s + h * k3, a)
            s = s + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        reward = -(th.atan2(before[:, 1], before[:, 0]) ** 2 + 0.1 * before[:, 2] ** 2 + 0.001 * a[:, 0] ** 2)
        cost = cost - reward.mean()
    return cost


def main() -> None:
    th.set_num_threads(1)
    env = gym.make("Pendulum-v1")
    twin = box_twin(
        env.observation_space,
        env.action_space,
        dt=0.05,
        horizon=50,
        reward=user_reward("pendulum", pendulum_reward),
        seed=0,
        init_scale=0.05,
    )
    rng = np.random.default_rng(0)
    theta = rng.uniform(-np.pi, np.pi, 5)
    twin._recorded_starts = np.stack([np.cos(theta), np.sin(theta), rng.uniform(-1, 1, 5)], axis=1)
    sizes = (3, 64, 64, 1)
    policy = SquashedMLP(sizes, "ReLU", rng.normal(0, 0.1, SquashedMLP.n_params(sizes)), [-2.0], [2.0])
    cost, grad = twin.policy_gradient(policy)

    def autograd() -> tuple[float, np.ndarray]:
        params = th.as_tensor(policy.params).requires_grad_(True)
        value = torch_cost(twin, policy, params, twin._recorded_starts)
        value.backward()
        return float(value.detach()), params.grad.numpy()

    torch_value, torch_grad = autograd()
    t_adjoint = median_seconds(lambda: twin.policy_gradient(policy), 20)
    t_autograd = median_seconds(autograd, 5)
    print(f"J_a: compiled {cost:.10g}, torch {torch_value:.10g}")
    print(
        f"gradient max relative difference: {np.max(np.abs(grad - torch_grad)) / np.max(np.abs(torch_grad)):.2e}"
    )
    print(
        f"one J_a gradient, actor {sizes}, H = 50, 5 starts: compiled adjoint {1e3 * t_adjoint:.2f} ms, "
        f"torch autograd {1e3 * t_autograd:.1f} ms, ratio {t_autograd / t_adjoint:.0f}x"
    )


if __name__ == "__main__":
    main()
