"""PETS (mbrl-lib 0.2.0) on Pendulum-v1 under the suite's periodic evaluation, in its own virtual environment.

What PETS is given (Chua et al. 2018, "Deep Reinforcement Learning in a Handful of Trials using Probabilistic
Dynamics Models"; here mbrl-lib's implementation):

- the dynamics are learned: an ensemble of probabilistic MLPs (``mbrl.models.GaussianMLP``) wrapped by
  ``mbrl.util.common.create_one_dim_tr_model`` into a ``OneDTransitionRewardModel`` that predicts the change
  of the observation (``target_is_delta``) from normalised inputs (``normalize``,
  ``normalize_double_precision``);
  the reward is not learned (``learned_rewards=False``);
- the reward is known, as a function of the action and the model's predicted next observation
  (:func:`pendulum_reward`): ``r = -(θ² + 0.1 θ̇² + 0.001 a²)`` with ``θ = atan2(sin θ, cos θ)`` read from
  ``obs = (cos θ, sin θ, θ̇)``. Pendulum-v1 itself scores the state *before* the step; mbrl-lib's reward
  functions only see the next observation, so PETS scores the state it moves into, a one-step shift (see
  :func:`pendulum_reward`);
- no termination (``mbrl.env.termination_fns.no_termination``; Pendulum-v1 only truncates at 200 steps).

Settings (:class:`PetsSettings`), following mbrl-lib's PETS example (``notebooks/pets_example.ipynb``:
``create_one_dim_tr_model`` → ``ModelEnv`` → ``create_trajectory_optim_agent_for_model`` with CEM, a
``ModelTrainer`` retraining the model once per episode) and the PETS paper's, scaled down for 2 CPU cores:

- model: ensemble of 5 Gaussian MLPs (the paper's B = 5), 3 hidden layers of 200 (the notebook), SiLU/swish
  activations (mbrl-lib's ``conf/dynamics_model/gaussian_mlp_ensemble.yaml``), log-variance bounds fixed;
- propagation: trajectory sampling ``"fixed_model"`` (TS∞) with 20 particles per action sequence (the paper,
  mbrl-lib's ``conf/algorithm/pets.yaml``);
- planner: CEM, ``--horizon`` 15 steps and ``--population`` 350, 5 iterations, 10 % elites, momentum 0.1, the
  mean of the last elites as the plan, replanning at every step (mbrl-lib's
  ``conf/overrides/pets_cartpole.yaml`` and ``conf/action_optimizer/cem.yaml``; the paper used a horizon of
  25-30 and a population of 400, reachable with the flags, at a proportionally higher cost);
- model training: Adam, learning rate 1e-3, weight decay 5e-5, batch 32, 5 % of the data held out to keep
  the best weights and pick the elites (the notebook), bootstrapped members; 5 epochs per retraining (the
  paper's "a few epochs"); retrained on all data after every episode (200 steps), i.e. before each episode
  PETS plays, as in mbrl-lib's loop;
- one episode (200 steps) of uniformly random actions first; it counts in the budget.

Protocol (that of ``sb3_twinning.experiments.protocols.PeriodicEvaluation``, reproduced here): train in chunks
of ``--every`` env steps up to ``--steps`` (a chunk may end inside an episode: the training episode goes on
in the next chunk); after each chunk, evaluate on ``--episodes`` episodes of a fresh Pendulum-v1 with
``env.reset(seed=10000 + i)``, summing the rewards until terminated or truncated (200 steps); record
``eval_points`` and ``eval_steps`` (env steps trained, random episode included; equal here, as a chunk ends
exactly at its point), ``eval_return`` (mean), ``eval_std`` and
``train_seconds`` (cumulative training wall time: acting, planning and model fitting; evaluations excluded).
The CEM planner is stochastic: before each evaluation episode torch's, numpy's and Python's global generators
and the evaluation model env's generator are seeded with the episode's seed (and the training streams
restored afterwards), so a rerun evaluates identically; the evaluation uses its own planner, so it leaves the
training episode's warm-started plan alone. Training is seeded by the run's seed (torch, the replay
buffer's generator, the env's first reset and its action space). One torch thread
(``torch.set_num_threads(1)``), device ``cpu``. ``train_seconds`` is wall time: run next to other jobs, it
grows with their load.

Records: one file per seed, ``OUT/suite-pendulum/pets/seed_{seed:03d}_steps{steps}.npz``, holding exactly the
five float64 arrays above (``np.savez``, no pickles), written atomically (a temporary file in the same folder,
then ``os.replace``): the file name, folder and fields of the suite's own runs
(``OUT/<study>/<method>/seed_<seed:03d>_<unit><budget>.npz`` with study ``suite-pendulum``), seeds 0, 1, ...
as the suite numbers them, so the suite's records and these sit side by side. The evaluation episodes are
the suite's: Pendulum-v1 of gymnasium 0.26.3 and of the suite's gymnasium give the same start states and
dynamics for these seeds. A seed whose file exists, loads, and has the five fields of equal length with a
last ``eval_steps`` at or beyond ``--steps`` is skipped (resumable); any other file is recomputed.

Why a separate venv, outside CI: mbrl 0.2.0 pins gymnasium 0.26.3, hydra-core 1.0.3 and omegaconf < 2.1;
hydra-core 1.0.3 does not import on Python 3.11 (hydra-core 1.3.2 and omegaconf 2.3.0 do, and run this
script), and the suite needs a newer gymnasium. So this script does not import ``sb3_twinning``, CI does not
run it, and it has its own venv (Python 3.11, mbrl installed without its pinned dependencies)::

    python3.11 -m venv pets-venv
    pets-venv/bin/pip install torch==2.13.0 --index-url https://download.pytorch.org/whl/cpu
    pets-venv/bin/pip install --no-deps mbrl==0.2.0
    pets-venv/bin/pip install gymnasium==0.26.3 hydra-core==1.3.2 omegaconf==2.3.0 \\
        antlr4-python3-runtime==4.9.3 PyYAML numpy tqdm termcolor

Two consequences of the newer versions, handled here: hydra-core 1.3 instantiates nested ``_target_``
configs first, which mbrl 0.2.0's model and agent configs do not expect, so both set ``_recursive_: False``;
with numpy 2, gymnasium 0.26.3's passive env checker uses the removed ``np.bool8``, so the env is made with
``disable_env_checker=True`` (the checker only inspects; the env is the same).

Run::

    pets-venv/bin/python benchmarks/pets_pendulum.py --seeds 3 --steps 2000 --out out/suite

``--time-actions N`` instead times N planned actions at the given settings (after one random episode and
one model fit) and exits.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import random
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import mbrl.env.termination_fns as termination_fns
import mbrl.models
import mbrl.planning
import mbrl.util.common
import numpy as np
import omegaconf
import torch

ENV_ID = "Pendulum-v1"
STUDY = "suite-pendulum"
METHOD = "pets"
#: The fields of one run, as ``PeriodicEvaluation`` records them.
FIELDS = ("eval_points", "eval_steps", "eval_return", "eval_std", "train_seconds")
#: The evaluation episodes' seeds are EVAL_SEED, EVAL_SEED + 1, ... (the suite's).
EVAL_SEED = 10_000
#: The return whose first crossing the summary gives (the suite's Pendulum goal).
GOAL = -200.0
DEVICE = "cpu"


@dataclass(frozen=True)
class PetsSettings:
    """PETS settings (module docstring: where each comes from).

    :param horizon: CEM planning horizon (steps).
    :param population: CEM population (action sequences per iteration).
    :param iterations: CEM iterations per planned action.
    :param elite_ratio: fraction of the population kept as elites.
    :param alpha: CEM momentum.
    :param particles: trajectory-sampling particles per action sequence.
    :param ensemble: ensemble members.
    :param hidden_layers: hidden layers per member.
    :param hidden_size: units per hidden layer.
    :param lr: Adam learning rate of the model.
    :param weight_decay: Adam weight decay of the model.
    :param batch_size: model training batch size.
    :param epochs: model training epochs per retraining.
    :param validation_ratio: fraction of the data held out for the best weights and the elites.
    :param random_steps: steps of uniformly random actions first (one episode).
    """

    horizon: int = 15
    population: int = 350
    iterations: int = 5
    elite_ratio: float = 0.1
    alpha: float = 0.1
    particles: int = 20
    ensemble: int = 5
    hidden_layers: int = 3
    hidden_size: int = 200
    lr: float = 1e-3
    weight_decay: float = 5e-5
    batch_size: int = 32
    epochs: int = 5
    validation_ratio: float = 0.05
    random_steps: int = 200


def pendulum_reward(act: torch.Tensor, next_obs: torch.Tensor) -> torch.Tensor:
    """Pendulum-v1's reward ``-(θ² + 0.1 θ̇² + 0.001 a²)`` as mbrl-lib's ``reward_fn(act, next_obs)``.

    ``θ = atan2(sin θ, cos θ)`` ∈ (-π, π] (Pendulum's ``angle_normalize``) and ``θ̇`` are read from the
    *next* observation ``(cos θ, sin θ, θ̇)``, the only one mbrl-lib passes; Pendulum-v1 scores the state
    before the step, so this is an approximation: the cost of a step is that of the state it leads to (a
    one-step shift of the state cost along the planned trajectory; the action cost is exact). The action is
    clipped to [-2, 2] as the env clips it (CEM samples within the bounds anyway).

    :param act: actions, ``B × 1``.
    :param next_obs: predicted next observations, ``B × 3``.
    :return: rewards, ``B × 1``.
    """
    theta = torch.atan2(next_obs[:, 1], next_obs[:, 0])
    theta_dot = next_obs[:, 2]
    torque = act[:, 0].clamp(-2.0, 2.0)
    return -(theta**2 + 0.1 * theta_dot**2 + 0.001 * torque**2).view(-1, 1)


def make_env() -> gym.Env:
    """A Pendulum-v1 env, with its 200-step time limit, without the passive checker (module docstring)."""
    return gym.make(ENV_ID, disable_env_checker=True)


def model_config(settings: PetsSettings, steps: int) -> omegaconf.DictConfig:
    """The configuration ``create_one_dim_tr_model``, ``create_replay_buffer`` and
    ``train_model_and_save_model_and_data`` read.

    :param settings: the settings.
    :param steps: the budget (the replay buffer's capacity).
    """
    return omegaconf.OmegaConf.create(
        {
            "dynamics_model": {
                "_target_": "mbrl.models.GaussianMLP",
                # GaussianMLP builds its activation from this config itself: hydra-core 1.3 would otherwise
                # instantiate the nested ``_target_`` first and hand it an nn.SiLU it cannot read.
                "_recursive_": False,
                "device": DEVICE,
                "num_layers": settings.hidden_layers,
                "ensemble_size": settings.ensemble,
                "hid_size": settings.hidden_size,
                "in_size": "???",
                "out_size": "???",
                "deterministic": False,
                "propagation_method": "fixed_model",
                "learn_logvar_bounds": False,
                "activation_fn_cfg": {"_target_": "torch.nn.SiLU"},
            },
            "algorithm": {
                "learned_rewards": False,
                "target_is_delta": True,
                "normalize": True,
                "normalize_double_precision": True,
            },
            "overrides": {
                "num_steps": max(steps, 1),
                "model_batch_size": settings.batch_size,
                "validation_ratio": settings.validation_ratio,
                "num_epochs_train_model": settings.epochs,
                "patience": settings.epochs,
                "bootstrap_permutes": False,
            },
        }
    )


def agent_config(settings: PetsSettings) -> omegaconf.DictConfig:
    """The CEM trajectory-optimiser agent's configuration (bounds filled in from the env by mbrl-lib).

    :param settings: the settings.
    """
    return omegaconf.OmegaConf.create(
        {
            "_target_": "mbrl.planning.TrajectoryOptimizerAgent",
            # The agent instantiates its optimiser once the bounds are filled in (same reason as above).
            "_recursive_": False,
            "planning_horizon": settings.horizon,
            "replan_freq": 1,
            "verbose": False,
            "action_lb": "???",
            "action_ub": "???",
            "optimizer_cfg": {
                "_target_": "mbrl.planning.CEMOptimizer",
                "num_iterations": settings.iterations,
                "elite_ratio": settings.elite_ratio,
                "population_size": settings.population,
                "alpha": settings.alpha,
                "device": DEVICE,
                "lower_bound": "???",
                "upper_bound": "???",
                "return_mean_elites": True,
                "clipped_normal": False,
            },
        }
    )


def planner(
    env: gym.Env, model: mbrl.models.OneDTransitionRewardModel, settings: PetsSettings, seed: int
) -> tuple[mbrl.planning.TrajectoryOptimizerAgent, torch.Generator]:
    """A CEM agent planning in a ``ModelEnv`` of ``model`` with the known reward; that model env's generator.

    :param env: the real env (its spaces).
    :param model: the dynamics model.
    :param settings: the settings.
    :param seed: the generator's seed.
    """
    generator = torch.Generator(device=DEVICE)
    generator.manual_seed(seed)
    model_env = mbrl.models.ModelEnv(
        env, model, termination_fns.no_termination, pendulum_reward, generator=generator
    )
    agent = mbrl.planning.create_trajectory_optim_agent_for_model(
        model_env, agent_config(settings), num_particles=settings.particles
    )
    return agent, generator


@contextlib.contextmanager
def seeded(seed: int, generator: torch.Generator) -> Iterator[None]:
    """Seed torch's, numpy's and Python's global generators and ``generator``; restore the global ones after.

    :param seed: the seed.
    :param generator: the evaluation model env's generator.
    """
    torch_state, python_state = torch.get_rng_state(), random.getstate()
    numpy_state = np.random.get_state()  # noqa: NPY002
    torch.manual_seed(seed)
    np.random.seed(seed)  # noqa: NPY002 (nothing on this path should draw from it; seeded all the same)
    random.seed(seed)
    generator.manual_seed(seed)
    try:
        yield
    finally:
        torch.set_rng_state(torch_state)
        np.random.set_state(numpy_state)  # noqa: NPY002
        random.setstate(python_state)


class PetsRun:
    """One seed of PETS: the training env and its episode in progress, the data, the model and its planners.

    :param seed: the run's seed.
    :param steps: the budget (env steps).
    :param settings: the settings.
    """

    def __init__(self, seed: int, steps: int, settings: PetsSettings) -> None:
        torch.manual_seed(seed)  # the model's initial weights
        self.settings = settings
        self.env = make_env()
        self.env.action_space.seed(seed)
        self.cfg = model_config(settings, steps)
        obs_shape, act_shape = self.env.observation_space.shape, self.env.action_space.shape
        self.model = mbrl.util.common.create_one_dim_tr_model(self.cfg, obs_shape, act_shape)
        self.buffer = mbrl.util.common.create_replay_buffer(
            self.cfg, obs_shape, act_shape, rng=np.random.default_rng(seed)
        )
        self.trainer = mbrl.models.ModelTrainer(
            self.model, optim_lr=settings.lr, weight_decay=settings.weight_decay
        )
        self.agent, _ = planner(self.env, self.model, settings, seed)
        self.eval_env = make_env()
        self.eval_agent, self.eval_generator = planner(self.eval_env, self.model, settings, EVAL_SEED)
        self.random_agent = mbrl.planning.RandomAgent(self.env)
        self.steps = 0
        self.obs, _ = self.env.reset(seed=seed)

    def fit_model(self) -> None:
        """Refit the model on all data so far (normaliser update, bootstrapped members, elites)."""
        mbrl.util.common.train_model_and_save_model_and_data(
            self.model, self.trainer, self.cfg.overrides, self.buffer, work_dir=None
        )

    def step(self) -> None:
        """One training env step: a random action in the first ``random_steps``, else a planned one; at the
        end of an episode, refit the model and start the next episode."""
        agent = self.random_agent if self.steps < self.settings.random_steps else self.agent
        next_obs, _, terminated, truncated, _ = mbrl.util.common.step_env_and_add_to_buffer(
            self.env, self.obs, agent, {}, self.buffer
        )
        self.steps += 1
        self.obs = next_obs
        if terminated or truncated:
            self.fit_model()
            self.obs, _ = self.env.reset()
            self.agent.reset()

    def train(self, chunk: int) -> None:
        """``chunk`` training env steps.

        :param chunk: env steps.
        """
        for _ in range(chunk):
            self.step()

    def episode_return(self, seed: int) -> float:
        """The return of one evaluation episode, planned with the evaluation agent, seeded by ``seed``.

        :param seed: the episode's seed (its reset and the planner's randomness).
        """
        with seeded(seed, self.eval_generator):
            obs, _ = self.eval_env.reset(seed=seed)
            self.eval_agent.reset()
            done, total = False, 0.0
            while not done:
                action = self.eval_agent.act(obs)
                obs, reward, terminated, truncated, _ = self.eval_env.step(action)
                total += float(reward)
                done = terminated or truncated
        return total

    def evaluate(self, episodes: int) -> tuple[float, float]:
        """Mean and std of the return over the evaluation episodes ``EVAL_SEED``, ``EVAL_SEED + 1``, ...

        :param episodes: evaluation episodes.
        """
        returns = [self.episode_return(EVAL_SEED + i) for i in range(episodes)]
        return float(np.mean(returns)), float(np.std(returns))


def result_path(out: Path, seed: int, steps: int) -> Path:
    """``OUT/suite-pendulum/pets/seed_{seed:03d}_steps{steps}.npz`` (the suite's naming).

    :param out: the output folder.
    :param seed: the seed.
    :param steps: the budget.
    """
    return out / STUDY / METHOD / f"seed_{seed:03d}_steps{steps}.npz"


def load_complete(path: Path, steps: int) -> dict[str, np.ndarray] | None:
    """The records in ``path`` if it holds a complete run (the five fields, 1-D, of equal non-zero length, the
    last ``eval_steps`` ≥ ``steps``), else None.

    :param path: a result file.
    :param steps: the budget.
    """
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {f: np.asarray(data[f], dtype=np.float64) for f in FIELDS}
    except Exception:  # unreadable, truncated, a field missing: not a complete run, so it is recomputed
        return None
    n = arrays["eval_steps"].shape
    if len(n) != 1 or n[0] == 0 or any(a.shape != n for a in arrays.values()):
        return None
    return arrays if arrays["eval_steps"][-1] >= steps else None


def write_atomic(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Write ``arrays`` with ``np.savez`` to a temporary file in ``path``'s folder, then ``os.replace`` it (what
    ``sb3_twinning.common.atomic.atomic_write`` does; this venv cannot import ``sb3_twinning``).

    :param path: destination.
    :param arrays: the records.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            np.savez(handle, **arrays)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def run_seed(
    seed: int, steps: int, every: int, episodes: int, settings: PetsSettings
) -> dict[str, np.ndarray]:
    """Train one seed in chunks of ``every`` steps up to ``steps``, evaluating after each chunk.

    :param seed: the seed.
    :param steps: the budget.
    :param every: env steps between evaluations.
    :param episodes: evaluation episodes.
    :param settings: the settings.
    :return: the five record arrays.
    """
    run = PetsRun(seed, steps, settings)
    records: dict[str, list[float]] = {f: [] for f in FIELDS}
    trained = 0.0
    while run.steps < steps:
        start = time.perf_counter()
        run.train(min(every, steps - run.steps))
        trained += time.perf_counter() - start
        start = time.perf_counter()
        mean, std = run.evaluate(episodes)
        evaluated = time.perf_counter() - start
        for field, value in zip(FIELDS, (run.steps, run.steps, mean, std, trained), strict=True):
            records[field].append(float(value))
        print(
            f"pets seed {seed}: {run.steps:>6} steps  return {mean:8.1f} ± {std:6.1f}  "
            f"train {trained:7.0f} s  eval {evaluated:6.0f} s",
            flush=True,
        )
    return {f: np.array(v, dtype=np.float64) for f, v in records.items()}


def first_step(steps: np.ndarray, returns: np.ndarray, goal: float = GOAL) -> str:
    """The first evaluation step whose return reaches ``goal``, or ``"never"``.

    :param steps: evaluation steps.
    :param returns: returns at those steps.
    :param goal: the return to reach.
    """
    hits = np.flatnonzero(returns >= goal)
    return str(int(steps[hits[0]])) if hits.size else "never"


def summary(runs: dict[int, dict[str, np.ndarray]]) -> str:
    """Per seed the first step reaching ``GOAL`` and the final return; then the seed-mean curve's first step.

    :param runs: seed → records.
    """
    lines = [f"{'seed':>4}  {'first step >= ' + format(GOAL, '.0f'):>18}  {'final return':>12}"]
    for seed, rec in sorted(runs.items()):
        first = first_step(rec["eval_steps"], rec["eval_return"])
        lines.append(f"{seed:>4}  {first:>18}  {rec['eval_return'][-1]:12.1f}")
    n = min(len(rec["eval_steps"]) for rec in runs.values())
    mean = np.mean([rec["eval_return"][:n] for rec in runs.values()], axis=0)
    steps = next(iter(runs.values()))["eval_steps"][:n]
    lines.append(f"seed mean: first step >= {GOAL:.0f}: {first_step(steps, mean)}, final {mean[-1]:.1f}")
    return "\n".join(lines)


def time_actions(count: int, settings: PetsSettings) -> tuple[float, float]:
    """Wall and CPU seconds per planned action at ``settings``, after one random episode and one model fit.

    :param count: planned actions to time.
    :param settings: the settings.
    """
    run = PetsRun(0, settings.random_steps + count, settings)
    run.train(settings.random_steps)  # the random episode, then a fit
    obs, _ = run.eval_env.reset(seed=EVAL_SEED)
    run.eval_agent.reset()
    run.eval_agent.act(obs)  # warm-up
    wall, cpu = time.perf_counter(), time.process_time()
    for _ in range(count):
        action = run.eval_agent.act(obs)
        obs, *_ = run.eval_env.step(action)
    return (time.perf_counter() - wall) / count, (time.process_time() - cpu) / count


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """The command line.

    :param argv: arguments (default: ``sys.argv``).
    """
    defaults = PetsSettings()
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, default=3, help="seeds 0 .. SEEDS-1")
    p.add_argument("--steps", type=int, default=2000, help="env steps per seed (random episode included)")
    p.add_argument("--every", type=int, default=400, help="env steps between evaluations")
    p.add_argument("--episodes", type=int, default=10, help="episodes per evaluation")
    p.add_argument("--out", type=Path, default=Path("out/suite"), help="output folder (the suite's OUT)")
    p.add_argument("--horizon", type=int, default=defaults.horizon, help="CEM planning horizon")
    p.add_argument("--population", type=int, default=defaults.population, help="CEM population")
    p.add_argument("--particles", type=int, default=defaults.particles, help="TS particles per sequence")
    p.add_argument("--time-actions", type=int, default=0, metavar="N", help="only time N planned actions")
    args = p.parse_args(argv)
    positive = ("seeds", "steps", "every", "episodes", "horizon", "population", "particles")
    bad = [name for name in positive if getattr(args, name) < 1]
    if bad:
        p.error(f"must be at least 1: {', '.join('--' + b for b in bad)}")
    if (args.population * args.particles) % defaults.ensemble:
        p.error(f"population × particles must be a multiple of the {defaults.ensemble} ensemble members")
    return args


def main(argv: list[str] | None = None) -> None:
    """Run the seeds not yet complete, write each one's records, print the summary.

    :param argv: arguments (default: ``sys.argv``).
    """
    args = parse_args(argv)
    torch.set_num_threads(1)
    settings = PetsSettings(horizon=args.horizon, population=args.population, particles=args.particles)
    if args.time_actions:
        wall, cpu = time_actions(args.time_actions, settings)
        print(f"per planned action: {wall:.3f} s wall, {cpu:.3f} s CPU ({settings})")
        return
    runs = {}
    for seed in range(args.seeds):
        path = result_path(args.out, seed, args.steps)
        done = load_complete(path, args.steps) if path.exists() else None
        if done is not None:
            print(f"pets seed {seed}: complete in {path}, skipped", flush=True)
        else:
            done = run_seed(seed, args.steps, args.every, args.episodes, settings)
            write_atomic(path, done)
            print(f"pets seed {seed}: written {path}", flush=True)
        runs[seed] = done
    print(summary(runs))


if __name__ == "__main__":
    main()
