"""One experiment framework for any env and any registered algorithm: a study is a list of methods, each an
(env id or factory, algorithm, hyperparameters) triple, trained for seeds × a budget and recorded by one
evaluation protocol.

- :class:`Method`: the env (an id with keyword arguments, or a picklable factory), an algorithm of the
  registry (:data:`sb3_twinning.algorithms.ALGORITHMS`), its hyperparameters (given here, and/or read from
  a shipped or rl-zoo3 YAML file: :class:`HyperparamsFile`) and the GP bootstrap episodes it starts with;
- :class:`Budget`: episodes or env steps per run;
- :class:`EvaluationProtocol` (:mod:`sb3_twinning.experiments.protocols`): how a model is trained for the
  budget and what is recorded (per-episode records and end-of-training records, or a periodic
  deterministic evaluation);
- :class:`Study`: a name, its methods, the budget and the protocol.

The runner (:mod:`sb3_twinning.experiments.runner`) trains a study's :meth:`Study.jobs` in parallel and
resumably with :func:`job_function`; the paper's three cases (:mod:`sb3_twinning.experiments.paper`) and
the comparison with rl-zoo3's peers on Pendulum-v1 (:mod:`sb3_twinning.experiments.comparison`) are
configurations of it. Two jobs whose methods are equal train identically (:func:`canonical_jobs`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.monitor import Monitor

from sb3_twinning.algorithms import Algorithm, get_algorithm
from sb3_twinning.common.baseline import make_baseline
from sb3_twinning.experiments.runner import Job, JobFunction, ProgressSink
from sb3_twinning.tuning import model_class

#: A picklable zero-argument callable returning a fresh env.
EnvFactory = Callable[[], gym.Env]
#: Budget units and the result-file tag of each (``seed_000_ep250.npz``, ``seed_000_steps20000.npz``).
BUDGET_UNITS = {"episodes": "ep", "steps": "steps"}


@dataclass(frozen=True)
class Budget:
    """What one run trains for.

    :param amount: the number of episodes (bootstrap episodes included) or env steps.
    :param unit: ``"episodes"`` or ``"steps"``.
    """

    amount: int
    unit: str = "episodes"

    def __post_init__(self) -> None:
        if self.unit not in BUDGET_UNITS:
            raise ValueError(f"a budget counts {' or '.join(BUDGET_UNITS)}, got unit {self.unit!r}")
        if isinstance(self.amount, bool) or int(self.amount) != self.amount or self.amount < 1:
            raise ValueError(f"a budget must be an integer >= 1, got {self.amount!r}")


@dataclass(frozen=True)
class HyperparamsFile:
    """Hyperparameters read from an rl-zoo3-style YAML file when a method's model is built.

    :param name: the file's stem (``"rtddpg"``, ``"ddpg_tuned"``, rl-zoo3's ``"sac"``).
    :param source: ``"shipped"`` (:func:`sb3_twinning.hyperparams.default_path`) or ``"zoo"`` (rl-zoo3's
        installed ``rl_zoo3/hyperparams/<name>.yml``, the tuned peers; needs the ``[zoo]`` extra).
    :param env_id: the entry to read (None: the method's env id).
    :param keys: only these constructor arguments of the entry (e.g. a tuned file's DDPG settings; the
        noise is ``"action_noise"``); None: all of them.
    """

    name: str
    source: str = "shipped"
    env_id: str | None = None
    keys: tuple[str, ...] | None = None

    def path(self) -> Path:
        """The file.

        :raises ImportError: naming the ``[zoo]`` extra if rl-zoo3 is needed and missing.
        """
        if self.source == "shipped":
            from sb3_twinning.hyperparams import default_path

            return default_path(self.name)
        if self.source != "zoo":
            raise ValueError(f"HyperparamsFile.source must be 'shipped' or 'zoo', got {self.source!r}")
        try:
            import rl_zoo3
        except ImportError as exc:
            raise ImportError(
                "the tuned peers read rl-zoo3's files: pip install 'sb3-twinning[zoo]'"
            ) from exc
        return Path(rl_zoo3.__file__).parent / "hyperparams" / f"{self.name}.yml"

    def arguments(self, env_id: str, action_dim: int) -> dict[str, Any]:
        """The entry's constructor arguments (``n_timesteps`` and ``policy`` included unless ``keys``).

        :param env_id: the method's env id (used unless :attr:`env_id` is set).
        :param action_dim: the env's action dimension (for the noise).
        :raises ValueError: naming the file, if it cannot be read or lacks one of :attr:`keys`.
        """
        from sb3_twinning.hyperparams.reader import load_hyperparams

        entry = self.env_id or env_id
        params = load_hyperparams(self.path(), entry, action_dim)
        if self.keys is None:
            return params
        missing = [key for key in self.keys if key not in params]
        if missing:
            raise ValueError(
                f"{self.path()} [{entry}] has no {', '.join(missing)}; this method needs {self.keys}"
            )
        return {key: params[key] for key in self.keys}


@dataclass(frozen=True)
class Method:
    """One method of a study: how a seed's model is built (two equal methods train identically).

    :param algorithm: a name of the registry (:data:`~sb3_twinning.algorithms.ALGORITHMS`).
    :param env: an env id (made with ``env_kwargs``) or a picklable factory.
    :param env_kwargs: keyword arguments of ``gym.make`` (e.g. the biases of the paper's case 3).
    :param hyperparams: constructor arguments in YAML form (``noise_type``/``noise_std``, a ``policy_kwargs``
        string, ... as :mod:`sb3_twinning.hyperparams.reader` converts them); they override the file's.
    :param hyperparams_file: a YAML file whose entry gives further arguments, or None.
    :param bootstrap_episodes: the GP bootstrap episodes the run starts with: an RT algorithm's
        ``n_bootstrap_episodes``; a plain algorithm plays them into its replay buffer first
        (:func:`~sb3_twinning.common.baseline.make_baseline`, which also gives it the paper's update
        schedule); None: the algorithm's own setting (RT: its ``n_bootstrap_episodes``; plain: none), as
        the report and figures count them (:func:`~sb3_twinning.experiments.report.method_bootstrap`). The
        paper's DDPG, TD3 and SAC baselines set N_e: they play the same bootstrap episodes as RT.
    :param description: what the method is, for the report's notes (not part of the training: two methods
        that differ only here train identically).
    """

    algorithm: str
    env: str | EnvFactory
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    hyperparams: Mapping[str, Any] = field(default_factory=dict)
    hyperparams_file: HyperparamsFile | None = None
    bootstrap_episodes: int | None = None
    description: str = field(default="", compare=False)

    @property
    def entry(self) -> Algorithm:
        """The algorithm's registry entry."""
        return get_algorithm(self.algorithm)

    @property
    def env_id(self) -> str:
        """The env id (a factory's ``spec.id`` when it has one, else its name)."""
        if isinstance(self.env, str):
            return self.env
        return getattr(self.env, "__name__", type(self.env).__name__)

    def make_env(self) -> gym.Env:
        """A fresh env of this method."""
        if isinstance(self.env, str):
            return gym.make(self.env, **self.env_kwargs)
        if self.env_kwargs:
            raise ValueError(
                "env_kwargs are the arguments of gym.make; give an env factory its own arguments"
            )
        return self.env()

    def arguments(self, action_dim: int) -> dict[str, Any]:
        """The constructor arguments: the file's entry, then :attr:`hyperparams` (``n_timesteps`` and
        ``policy`` still in).

        :param action_dim: the env's action dimension (for the noise).
        """
        from sb3_twinning.hyperparams.reader import to_arguments

        base = (
            {} if self.hyperparams_file is None else self.hyperparams_file.arguments(self.env_id, action_dim)
        )
        own = to_arguments(dict(self.hyperparams), f"method {self.algorithm} on {self.env_id}", action_dim)
        return {**base, **own}


def build_model(method: Method, seed: int, **kwargs: Any) -> BaseAlgorithm:
    """The model of one seed of ``method`` on a Monitor-wrapped env, on the CPU; an RT method whose settings
    hold a tuning key (e.g. a tuned settings file's ``twin_lr``) is built as the class that takes them
    (:func:`~sb3_twinning.tuning.model_class`).

    :param method: the method.
    :param seed: the run's seed.
    :param kwargs: further constructor arguments (override the method's).
    """
    entry = method.entry
    env = Monitor(method.make_env())
    params = {**method.arguments(int(env.action_space.shape[0])), **kwargs}
    params.pop("n_timesteps", None)
    policy = params.pop("policy", None)
    if entry.is_rt:
        if method.bootstrap_episodes is not None:
            params["n_bootstrap_episodes"] = method.bootstrap_episodes
        return model_class(entry.cls, params)(policy or "RTPolicy", env, seed=seed, device="cpu", **params)
    if method.bootstrap_episodes:
        if policy not in (None, "MlpPolicy"):
            raise ValueError(f"a bootstrapped baseline uses SB3's MlpPolicy, got policy {policy!r}")
        return make_baseline(
            entry.cls, env, seed=seed, n_bootstrap_episodes=method.bootstrap_episodes, device="cpu", **params
        )
    return entry.cls(policy or "MlpPolicy", env, seed=seed, device="cpu", **params)


class EvaluationProtocol(ABC):
    """How a study's models are trained for a budget and what is recorded of each run."""

    #: The budget unit this protocol trains for.
    unit: str = "episodes"

    @abstractmethod
    def train(
        self, model: BaseAlgorithm, method: Method, budget: Budget, sink: ProgressSink | None
    ) -> dict[str, np.ndarray]:
        """Train ``model`` for ``budget`` and return the run's records.

        :param model: the freshly built model (:func:`build_model`).
        :param method: its method.
        :param budget: the run's budget.
        :param sink: progress sink (``put(n)`` of the progress unit), or None.
        """

    @abstractmethod
    def check(self, arrays: Mapping[str, np.ndarray], method: Method, budget: Budget) -> None:
        """ValueError saying what is wrong unless ``arrays`` are the complete records of one run.

        :param arrays: the records (from :meth:`train` or read back from a file).
        :param method: the run's method.
        :param budget: the run's budget.
        """

    def progress_total(self, budget: Budget) -> int:
        """How many progress units a run reports (its episodes or steps).

        :param budget: the run's budget.
        """
        return budget.amount


@dataclass(frozen=True)
class Study:
    """Methods trained for seeds × one budget and recorded by one protocol (module docstring).

    :param name: the study's name (its results sub-folder).
    :param methods: method name → method, in the order their jobs are listed.
    :param protocol: how runs are trained and recorded.
    :param budget: the default budget (a command line may give another amount of the same unit).
    """

    name: str
    methods: Mapping[str, Method]
    protocol: EvaluationProtocol
    budget: Budget

    def __post_init__(self) -> None:
        if self.budget.unit != self.protocol.unit:
            raise ValueError(
                f"study {self.name!r}: its protocol trains for {self.protocol.unit}, the budget counts {self.budget.unit}"
            )
        for name, method in self.methods.items():
            try:
                method.entry  # noqa: B018 (the lookup checks the name)
            except ValueError as exc:
                raise ValueError(f"study {self.name!r}, method {name!r}: {exc}") from exc

    def budget_of(self, amount: int | None) -> Budget:
        """The study's budget, or ``amount`` of its unit.

        :param amount: episodes or steps, None for the default.
        """
        return self.budget if amount is None else Budget(int(amount), self.budget.unit)

    def jobs(
        self, seeds: int, amount: int | None = None, methods: list[str] | None = None, first_seed: int = 0
    ) -> list[Job]:
        """One job per method × seed (methods in order, then seeds).

        :param seeds: how many seeds: ``first_seed`` … ``first_seed + seeds − 1``.
        :param amount: the budget's amount (None: the study's).
        :param methods: only these methods (default: all).
        :param first_seed: the first seed.
        """
        budget = self.budget_of(amount)
        names = list(self.methods) if methods is None else methods
        unit = BUDGET_UNITS[budget.unit]
        seeds_run = range(first_seed, first_seed + seeds)
        return [Job(self.name, m, s, budget.amount, unit) for m in names for s in seeds_run]

    def method_of(self, job: Job) -> Method:
        """The method of one of this study's jobs.

        :param job: the job.
        :raises ValueError: naming the unknown method and the known ones.
        """
        if job.study != self.name or job.method not in self.methods:
            raise ValueError(f"unknown job {job.study}/{job.method}; {self.name} has {list(self.methods)}")
        return self.methods[job.method]

    def check_job(self, job: Job, arrays: Mapping[str, np.ndarray]) -> None:
        """The runner's result check (:data:`~sb3_twinning.experiments.runner.ResultCheck`) of this study.

        :param job: the job.
        :param arrays: its records.
        :raises ValueError: saying what is wrong.
        """
        self.protocol.check(arrays, self.method_of(job), Budget(job.budget, self.budget.unit))


def run_job(job: Job, sink: ProgressSink | None, studies: Mapping[str, Study]) -> dict[str, np.ndarray]:
    """Build and train one seed of one method and return its records (the runner writes them).

    :param job: study, method, seed and budget.
    :param sink: progress sink, or None.
    :param studies: study name → study (the job's study among them).
    """
    if job.study not in studies:
        raise ValueError(f"unknown study {job.study!r}; known: {sorted(studies)}")
    study = studies[job.study]
    method = study.method_of(job)
    model = build_model(method, job.seed)
    return study.protocol.train(model, method, Budget(job.budget, study.budget.unit), sink)


@dataclass(frozen=True)
class StudyJobs:
    """The picklable ``fn(job, sink)`` and ``check(job, arrays)`` of the runner for a set of studies.

    :param studies: study name → study.
    :param train: what trains a job (default :func:`run_job`; e.g. synthetic records in a test).
    """

    studies: Mapping[str, Study]
    train: JobFunction | None = None

    def __call__(self, job: Job, sink: ProgressSink | None) -> dict[str, np.ndarray]:
        """Train ``job`` (:func:`run_job`, or :attr:`train`).

        :param job: the job.
        :param sink: progress sink, or None.
        """
        if self.train is not None:
            return self.train(job, sink)
        return run_job(job, sink, self.studies)

    def check(self, job: Job, arrays: Mapping[str, np.ndarray]) -> None:
        """Check ``job``'s records (:meth:`Study.check_job`).

        :param job: the job.
        :param arrays: its records.
        """
        if job.study not in self.studies:
            raise ValueError(f"unknown study {job.study!r}; known: {sorted(self.studies)}")
        self.studies[job.study].check_job(job, arrays)


def canonical_jobs(jobs: list[Job], studies: Mapping[str, Study]) -> tuple[list[Job], dict[Job, Job]]:
    """Drop jobs that repeat another job's training exactly (equal methods, seed and budget; e.g. case 2's
    model-free baseline is case 1's DDPG).

    :param jobs: all jobs.
    :param studies: study name → study (the jobs' studies among them).
    :return: the jobs to run, and duplicate → the job whose result it shares.
    """
    unique: list[Job] = []
    alias: dict[Job, Job] = {}
    for job in jobs:
        method = studies[job.study].method_of(job)
        identical = next(
            (
                u
                for u in unique
                if (u.seed, u.budget, u.unit) == (job.seed, job.budget, job.unit)
                and studies[u.study].method_of(u) == method
            ),
            None,
        )
        if identical is None:
            unique.append(job)
        else:
            alias[job] = identical
    return unique, alias
