"""Physics check of the generic polynomial twin on Pendulum-v1 (docs/any-env.md).

Pendulum-v1's dynamics in y = (cos θ, sin θ, θ̇) are exactly a degree-2 polynomial in continuous time,
d cos θ/dt = −sin θ θ̇, d sin θ/dt = cos θ θ̇, dθ̇/dt = 3g/(2l) sin θ + 3/(m l²) u = 15 sin θ + 3 u, up to
the env's clip of θ̇ to ±8 and its semi-implicit Euler step. This script records random-action (GP)
episodes, fits the degree-2 Box twin with the RT fit (least-squares start, then ADAM on J_p over the 10-step
windows in which θ̇ is not at its clip), and prints the recovered coefficients, one-step and whole-episode
errors on fresh episodes, and the same errors of the true ODE integrated by the twin's RK4 (the floor the
env's own integrator sets).

Run: ``python examples/pendulum_twin.py --train 5 --test 20 --iterations 2000``.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

from sb3_twinning.common.gp_actions import gp_action_sequences
from sb3_twinning.common.trajectories import Trajectories
from sb3_twinning.twins.box import PENDULUM_ODE, box_twin, closure_weights, least_squares_weights
from sb3_twinning.twins.calibration import calibrate

OUTPUTS = ("dcos", "dsin", "dthdot")
#: The true right-hand side: (output, monomial) -> coefficient in physical units.
TRUE_TERMS = {(OUTPUTS[i], monomial): value for (i, monomial), value in PENDULUM_ODE.items()}


def record(env: gym.Env, n: int, steps: int, seed: int) -> Trajectories:
    """``n`` episodes of ``steps`` steps under GP actions (length scale 4 steps), with their rewards.

    :param env: Pendulum-v1.
    :param n: episodes.
    :param steps: steps per episode.
    :param seed: seed of the actions and of the start states.
    """
    low, high = env.action_space.low.astype(float), env.action_space.high.astype(float)
    actions = gp_action_sequences(np.random.default_rng(seed), n, steps, low, high, length_scale=4)
    states, rewards = [], []
    for i in range(n):
        obs, _ = env.reset(seed=seed * 1000 + i)
        episode, gains = [obs], []
        for k in range(steps):
            obs, reward, *_ = env.step(actions[i, k].astype(np.float32))
            episode.append(obs)
            gains.append(reward)
        states.append(episode)
        rewards.append(gains)
    return Trajectories(np.array(states, dtype=float), actions, np.array(rewards))


def physical_coefficients(twin) -> dict[tuple[str, str], float]:
    """The fitted right-hand side in physical units: o_i W_ij Π_v (1/y_ref_v)^p_v per (output, monomial).

    :param twin: a fitted Box twin.
    """
    weights = twin.get_weights().reshape(len(OUTPUTS), -1)
    inverse = twin._constants[: twin.state_dim + twin.action_dim]
    rates = twin._constants[twin.state_dim + twin.action_dim :]
    out = {}
    for i, name in enumerate(OUTPUTS):
        for j, (monomial, mono) in enumerate(
            zip(twin.model.feature_names, twin.model.monomials, strict=True)
        ):
            out[(name, monomial)] = float(rates[i] * weights[i, j] * np.prod(inverse ** np.array(mono)))
    return out


def errors(twin, data: Trajectories) -> tuple[np.ndarray, np.ndarray, int]:
    """RMS errors per state entry: one step from every recorded state, and whole open-loop episodes.

    :param twin: the twin.
    :param data: recorded episodes.
    """
    d = data.states.shape[2]
    steps = Trajectories(
        np.stack([data.states[:, :-1].reshape(-1, d), data.states[:, 1:].reshape(-1, d)], axis=1),
        data.actions.reshape(-1, 1, data.actions.shape[2]),
    )
    one, ok1 = twin.replay(steps)
    whole, ok = twin.replay(data)
    one_rms = np.sqrt(np.mean((one[ok1, 1] - steps.states[ok1, 1]) ** 2, axis=0))
    whole_rms = np.sqrt(np.mean((whole[ok, 1:] - data.states[ok, 1:]) ** 2, axis=(0, 1)))
    return one_rms, whole_rms, int(np.sum(~ok))


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--train", type=int, default=5, help="training episodes (RT's N_e = 5)")
    parser.add_argument("--test", type=int, default=20, help="test episodes")
    parser.add_argument("--steps", type=int, default=200, help="steps per episode")
    parser.add_argument("--iterations", type=int, default=2000, help="ADAM iterations of the fit")
    args = parser.parse_args()
    env = gym.make("Pendulum-v1")
    train, test = record(env, args.train, args.steps, seed=0), record(env, args.test, args.steps, seed=1)
    twin = box_twin(env.observation_space, env.action_space, dt=env.unwrapped.dt, fit_window=10, clipped=(2,))
    twin.set_weights(least_squares_weights(twin, train))
    regression = physical_coefficients(twin)
    report = calibrate(twin, train, n_iter=args.iterations, lr=0.01, lr_final=1e-3)
    fitted = physical_coefficients(twin)
    print(f"J_p (10-step windows): {report.costs[0]:.4g} (least squares) -> {report.costs[-1]:.4g} (ADAM)")
    print(f"{'term':<18} {'true':>7} {'regression':>11} {'fitted':>8}")
    shown = set(TRUE_TERMS) | {k for k, v in fitted.items() if abs(v) > 0.1}
    for key in sorted(shown, key=lambda k: (OUTPUTS.index(k[0]), k[1])):
        print(
            f"{key[0] + ' ' + key[1]:<18} {TRUE_TERMS.get(key, 0.0):7.2f} {regression[key]:11.3f} {fitted[key]:8.3f}"
        )
    one, whole, diverged = errors(twin, test)
    print(
        f"fitted twin   one-step RMS (cos, sin, θ̇) {np.array2string(one, precision=4)}, "
        f"whole-episode RMS {np.array2string(whole, precision=3)}, diverged {diverged}/{len(test)}"
    )
    twin.set_weights(closure_weights(twin, PENDULUM_ODE))
    one, whole, diverged = errors(twin, test)
    print(
        f"true ODE, RK4 one-step RMS (cos, sin, θ̇) {np.array2string(one, precision=4)}, "
        f"whole-episode RMS {np.array2string(whole, precision=3)}, diverged {diverged}/{len(test)}"
    )
    clipped = float(np.mean(np.abs(test.states[..., 2]) > 7.99))
    print(f"test states at the env's velocity clip |θ̇| = 8: {100 * clipped:.1f} %")


if __name__ == "__main__":
    main()
