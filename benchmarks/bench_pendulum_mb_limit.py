"""Does the model-based optimiser limit RT on Pendulum-v1? The model-based branch with a perfect twin.

Run: ``python benchmarks/bench_pendulum_mb_limit.py --seeds 3 --iterations 1500``. The twin here has
Pendulum-v1's exact ODE and reward (the degree-2 closure of ``docs/any-env.md`` with its true
coefficients), so twin accuracy plays no part. Per seed, the shipped 64×64 actor, initialised as SB3
initialises it, is optimised in that twin by the model-based update (:meth:`PolynomialTwin.optimize_policy`,
adjoint gradients, ADAM at ``--policy-lr``), and every ``--every`` iterations the actor is
evaluated in the real env on the study's 10 fixed-seed deterministic episodes
(the seeds of :data:`sb3_twinning.experiments.comparison.PENDULUM`'s evaluation). Variants of what J_a averages over:

- ``starts-5 H50``: the shipped setting, the start states of 5 recorded episodes (the env's reset
  distribution), H = 50 steps;
- ``starts-5 H100``: the same starts, H = 100;
- ``visited-40 H50``: 40 states visited by 5 random-action episodes (every 25th step), H = 50.

Prints the seed-mean evaluation return per variant and iteration count, the iterations until it first
reaches −400 and −200, and the time per iteration. RT runs ``n_mb`` iterations per real episode (30 in the
generic defaults).
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3 import DDPG

from sb3_twinning.common.conversion import actor_to_policy
from sb3_twinning.common.gp_actions import gp_action_sequences
from sb3_twinning.experiments.comparison import PENDULUM
from sb3_twinning.twins.box import PENDULUM_ODE, box_twin, closure_weights
from sb3_twinning.twins.reward import pendulum_reward, user_reward

ENV_ID = "Pendulum-v1"
EVAL_EPISODES, EVAL_SEED = PENDULUM.protocol.episodes, PENDULUM.protocol.seed
#: variant name -> (start-state source, states taken per episode, horizon H)
VARIANTS = {
    "starts-5 H50": ("starts", 1, 50),
    "starts-5 H100": ("starts", 1, 100),
    "visited-40 H50": ("visited", 8, 50),
}


def exact_twin(horizon: int, policy_lr: float):
    """A box twin of Pendulum-v1 with the true coefficients of its ODE in (cos θ, sin θ, θ̇) and its reward.

    :param horizon: H.
    :param policy_lr: ADAM learning rate of the model-based update.
    """
    env = gym.make(ENV_ID)
    twin = box_twin(
        env.observation_space,
        env.action_space,
        dt=0.05,
        horizon=horizon,
        policy_lr=policy_lr,
        reward=user_reward("pendulum", pendulum_reward),
    )
    twin.set_weights(closure_weights(twin, PENDULUM_ODE))
    return twin


def recorded_starts(seed: int, source: str, per_episode: int) -> np.ndarray:
    """Start states of J_a from 5 random-action (GP) episodes of the real env.

    :param seed: seed of the episodes.
    :param source: ``starts`` (each episode's initial state) or ``visited`` (states along the episodes).
    :param per_episode: states taken per episode for ``visited``.
    """
    env = gym.make(ENV_ID)
    rng = np.random.default_rng(seed)
    actions = gp_action_sequences(
        rng, 5, 200, env.action_space.low.astype(float), env.action_space.high.astype(float)
    )
    states = []
    for i, sequence in enumerate(actions):
        obs, _ = env.reset(seed=seed * 100 + i)
        episode = [obs]
        for action in sequence:
            obs, *_ = env.step(action.astype(np.float32))
            episode.append(obs)
        episode = np.array(episode, dtype=np.float64)
        states.append(episode[:1] if source == "starts" else episode[:: 200 // per_episode][:per_episode])
    return np.concatenate(states)


def evaluate(policy, env: gym.Env) -> float:
    """Mean return of the study's fixed-seed deterministic evaluation episodes.

    :param policy: a twin policy (numpy MLP).
    :param env: Pendulum-v1.
    """
    returns = []
    for i in range(EVAL_EPISODES):
        obs, _ = env.reset(seed=EVAL_SEED + i)
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(
                policy(obs.astype(np.float64)).astype(np.float32)
            )
            total, done = total + float(reward), terminated or truncated
        returns.append(total)
    return float(np.mean(returns))


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--iterations", type=int, default=1500)
    parser.add_argument("--every", type=int, default=100)
    parser.add_argument("--policy-lr", type=float, default=0.01, help="the shipped policy_lr is 0.01")
    parser.add_argument("--variants", nargs="*", default=list(VARIANTS), choices=list(VARIANTS))
    args = parser.parse_args()
    th.set_num_threads(1)
    env = gym.make(ENV_ID)
    checkpoints = np.arange(args.every, args.iterations + 1, args.every)
    for name in args.variants:
        source, per_episode, horizon = VARIANTS[name]
        twin = exact_twin(horizon, args.policy_lr)
        curves, seconds = [], []
        for seed in range(args.seeds):
            actor = DDPG(
                "MlpPolicy", env, policy_kwargs={"net_arch": [64, 64]}, seed=seed, device="cpu"
            ).actor
            policy = actor_to_policy(actor, env.action_space)
            twin._recorded_starts = np.ascontiguousarray(recorded_starts(seed, source, per_episode))
            curve = []
            for _ in checkpoints:
                start = time.perf_counter()
                policy, report = twin.optimize_policy(policy, args.every)
                seconds.append((time.perf_counter() - start) / args.every)
                curve.append(evaluate(policy, env))
            curves.append(curve)
            print(f"{name:<15} seed {seed} " + " ".join(f"{v:6.0f}" for v in curve), flush=True)
        mean = np.mean(curves, axis=0)
        firsts = [
            next((int(n) for n, v in zip(checkpoints, mean, strict=True) if v >= t), None)
            for t in (-400, -200)
        ]
        print(f"{name:<15} mean   " + " ".join(f"{v:6.0f}" for v in mean))
        print(
            f"{name:<15} iterations to -400: {firsts[0]}, to -200: {firsts[1]}; "
            f"{1e3 * float(np.median(seconds)):.1f} ms per iteration\n",
            flush=True,
        )


if __name__ == "__main__":
    main()
