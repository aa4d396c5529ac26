"""The one experiment framework: a study of (env id or factory, registered algorithm, hyperparameters) methods,
seeds × a budget and an evaluation protocol, trained by the runner; its inputs are checked."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.wrappers import TimeLimit
from stable_baselines3 import TD3

from sb3_twinning import RTDDPG
from sb3_twinning.common.envs.toy import N_STEPS, ToyLinearEnv
from sb3_twinning.experiments.protocols import EpisodeRecords, PeriodicEvaluation
from sb3_twinning.experiments.records import EPISODE_FIELDS
from sb3_twinning.experiments.runner import Job, read_result, run_jobs
from sb3_twinning.experiments.study import Budget, HyperparamsFile, Method, Study, StudyJobs, build_model

TOY = {
    "n_bootstrap_episodes": 2,
    "n_twin_iterations": 2,
    "n_mb_iterations": 2,
    "gradient_steps": 2,
    "batch_size": 8,
    "policy_kwargs": "dict(net_arch=dict(pi=[], qf=[16]))",
}


def limited_toy() -> TimeLimit:
    """The toy env behind a TimeLimit instance (no spec: the wrapper says how long an episode is)."""
    return TimeLimit(ToyLinearEnv(), N_STEPS)


def toy_study(protocol, budget: Budget) -> Study:
    """RTDDPG and plain TD3 on the toy env (factories: no registration needed)."""
    td3 = {"gradient_steps": 2, "batch_size": 8, "learning_starts": 0}
    methods = {
        "rt": Method("rtddpg", ToyLinearEnv, hyperparams=TOY),
        "td3": Method("td3", limited_toy, hyperparams=td3),
    }
    return Study("toy", methods, protocol, budget)


def test_a_study_on_an_env_factory_runs_any_registered_algorithm(tmp_path):
    study = toy_study(EpisodeRecords(), Budget(4))
    jobs = study.jobs(seeds=2)
    assert [j.path(tmp_path).name for j in jobs[:2]] == ["seed_000_ep4.npz", "seed_001_ep4.npz"]
    fn = StudyJobs({"toy": study})
    run_jobs(jobs, fn, tmp_path, workers=1, progress=False, check=fn.check)
    for job in jobs:
        arrays = read_result(job.path(tmp_path))
        assert set(EPISODE_FIELDS) <= set(arrays) and arrays["reward"].shape == (4,)
    rt = read_result(jobs[0].path(tmp_path))
    assert np.all(np.isfinite(rt["j_live"][2:]))  # the referee's rows reached the records
    td3 = read_result(jobs[2].path(tmp_path))
    assert np.all(np.isnan(td3["j_live"])) and np.all(td3["live_model_free"] == 1)


def test_a_periodic_study_evaluates_on_fixed_seeds():
    study = toy_study(PeriodicEvaluation(every=N_STEPS, episodes=2, seed=5), Budget(3 * N_STEPS, "steps"))
    fn = StudyJobs({"toy": study})
    first = fn(Job("toy", "td3", 0, 3 * N_STEPS, "steps"), None)
    again = fn(Job("toy", "td3", 0, 3 * N_STEPS, "steps"), None)
    np.testing.assert_array_equal(first["eval_steps"], [N_STEPS, 2 * N_STEPS, 3 * N_STEPS])
    np.testing.assert_array_equal(first["eval_return"], again["eval_return"])  # seeded, deterministic
    fn.check(Job("toy", "td3", 0, 3 * N_STEPS, "steps"), first)


def test_the_builder_reads_the_registry_and_the_files():
    rt = build_model(Method("rtddpg", ToyLinearEnv, hyperparams=TOY, bootstrap_episodes=1), 3)
    assert type(rt) is RTDDPG and rt.n_bootstrap_episodes == 1 and rt.seed == 3
    assert rt.policy.net_arch == {"pi": [], "qf": [16]}  # the policy_kwargs string, parsed
    td3 = build_model(Method("td3", ToyLinearEnv, hyperparams={"noise_type": "normal", "noise_std": 0.3}), 0)
    assert type(td3) is TD3 and np.allclose(td3.action_noise._sigma, 0.3)
    baseline = build_model(Method("td3", limited_toy, bootstrap_episodes=2), 0)
    assert baseline.replay_buffer.size() == 2 * N_STEPS  # a bootstrapped baseline played its episodes
    shipped = Method("rtddpg", "Pendulum-v1", hyperparams_file=HyperparamsFile("rtddpg"))
    assert shipped.arguments(1)["n_mb_iterations"] == 100  # the shipped Pendulum-v1 entry


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (
            lambda: Study("s", {"m": Method("nope", "Pendulum-v1")}, EpisodeRecords(), Budget(5)),
            "unknown algorithm 'nope'",
        ),
        (
            lambda: Study("s", {}, EpisodeRecords(), Budget(5, "steps")),
            "trains for episodes, the budget counts steps",
        ),
        (lambda: Budget(0), "integer >= 1, got 0"),
        (lambda: Budget(5, "hours"), "episodes or steps, got unit 'hours'"),
        (lambda: HyperparamsFile("rtddpg", "elsewhere").path(), "'shipped' or 'zoo', got 'elsewhere'"),
        (lambda: Method("td3", ToyLinearEnv, env_kwargs={"a": 1}).make_env(), "give an env factory its own"),
    ],
)
def test_bad_study_inputs_are_named(make, message):
    with pytest.raises(ValueError, match=message):
        make()
