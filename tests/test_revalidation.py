"""``sb3-twinning revalidate``: the top trials of an Optuna study re-run as the case method they tune, on
seeds the study never saw, and ranked on the final reward (:mod:`sb3_twinning.experiments.revalidation`)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import runner_jobs

from sb3_twinning.experiments import cli
from sb3_twinning.experiments.cli import main
from sb3_twinning.experiments.paper import CASES
from sb3_twinning.experiments.revalidation import Trial, pick, revalidation_study, top_trials
from sb3_twinning.experiments.runner import Job
from sb3_twinning.experiments.study import build_model

optuna = pytest.importorskip("optuna")

DDPG_VALUES = {
    "one_minus_gamma": 0.05,
    "learning_rate": 5e-4,
    "batch_size_pow": 6,
    "tau": 0.04,
    "gradient_steps": 7,
    "noise_type": "ornstein-uhlenbeck",
    "noise_std": 0.2,
}
DISTRIBUTIONS = {
    "one_minus_gamma": optuna.distributions.FloatDistribution(1e-3, 0.1, log=True),
    "learning_rate": optuna.distributions.FloatDistribution(1e-4, 1e-2, log=True),
    "batch_size_pow": optuna.distributions.IntDistribution(5, 9),
    "tau": optuna.distributions.FloatDistribution(1e-3, 0.1, log=True),
    "gradient_steps": optuna.distributions.IntDistribution(1, 100, log=True),
    "noise_type": optuna.distributions.CategoricalDistribution(["normal", "ornstein-uhlenbeck"]),
    "noise_std": optuna.distributions.FloatDistribution(0.0, 0.5),
}


def make_study(path, values, name="ddpg-fwmav"):
    """A sqlite study of complete trials with ``values`` (None: a failed trial), DDPG_VALUES each but their
    gradient steps (the trial's index + 1)."""
    storage = f"sqlite:///{path / 'tune.db'}"
    study = optuna.create_study(study_name=name, storage=storage, direction="maximize")
    for i, value in enumerate(values):
        state = optuna.trial.TrialState.FAIL if value is None else optuna.trial.TrialState.COMPLETE
        params = {**DDPG_VALUES, "gradient_steps": i + 1}
        study.add_trial(
            optuna.trial.create_trial(params=params, distributions=DISTRIBUTIONS, value=value, state=state)
        )
    return storage


def test_the_top_trials_are_the_complete_ones_best_first(tmp_path):
    storage = make_study(tmp_path, [-9.0, None, -6.5, -7.0, -6.5])
    trials = top_trials(storage, "ddpg-fwmav", 3)
    assert [(t.number, t.value) for t in trials] == [(2, -6.5), (4, -6.5), (3, -7.0)]
    assert trials[0].params["gradient_steps"] == 3 and trials[0].method_name == "trial_2"
    assert len(top_trials(storage, "ddpg-fwmav", 10)) == 4
    with pytest.raises(ValueError, match="no study 'nope' in sqlite"):
        top_trials(storage, "nope", 3)
    empty = make_study(tmp_path, [None], name="failed")
    with pytest.raises(ValueError, match="'failed' in sqlite.* has no complete trial with a finite value"):
        top_trials(empty, "failed", 3)


def test_a_trial_is_rerun_as_the_case_method_it_tunes_with_its_values():
    trial = Trial(18, -6.51, DDPG_VALUES)
    study = revalidation_study("ddpg_bootstrap", "ddpg-fwmav", [trial], 250)
    method = study.methods["trial_18"]
    base = CASES["case1"].methods["ddpg"]
    assert study.name == "revalidate-ddpg-fwmav" and method.bootstrap_episodes == base.bootstrap_episodes
    model = build_model(method, 1000)
    assert model.gamma == pytest.approx(0.95) and model.batch_size == 64 and model.tau == 0.04
    assert model.gradient_steps == 7 and model.learning_rate == 5e-4
    assert type(model.action_noise).__name__ == "OrnsteinUhlenbeckActionNoise"
    rt = revalidation_study("rtddpg", "rt", [Trial(3, -7.0, {**DDPG_VALUES, "twin_lr": 0.05})], 250)
    rt_model = build_model(rt.methods["trial_3"], 1000)
    assert rt_model.twin.lr == 0.05 and rt.methods["trial_3"].hyperparams["twin_start"] == "offline_nominal"
    with pytest.raises(
        ValueError, match=r"re-validation knows the studies of \['ddpg_bootstrap', 'rtddpg'\]"
    ):
        revalidation_study("sac", "s", [trial], 250)


def by_trial(job: Job, sink=None) -> dict[str, np.ndarray]:
    """Synthetic records whose final reward falls with the trial's number (trial 0 best)."""
    arrays = runner_jobs.records(job, sink)
    arrays["reward"] = arrays["reward"] - 10.0 * int(job.method.split("_")[1])
    return arrays


def test_revalidate_runs_the_seeds_it_names_and_picks_the_best_final_reward(tmp_path, monkeypatch, capsys):
    """The study ranks trial 2 first; on the new seeds trial 0 is best and is picked; a rerun reuses."""
    storage = make_study(tmp_path, [-8.0, -9.0, -6.0])
    monkeypatch.setattr(cli, "JOB_FUNCTION", by_trial)
    command = (
        f"revalidate --storage {storage} --study-name ddpg-fwmav --algo ddpg_bootstrap --top 2 --seeds 3 "
        f"--first-seed 1000 --episodes 8 --out {tmp_path} --backend serial"
    ).split()
    main(command)
    folder = tmp_path / "revalidate-ddpg-fwmav"
    assert sorted(p.name for p in (folder / "trial_0").iterdir()) == [
        f"seed_{s}_ep8.npz" for s in (1000, 1001, 1002)
    ]
    assert not (folder / "trial_1").exists()  # not in the top 2
    data = json.loads((folder / "revalidation.json").read_text())
    assert data["picked"] == 0 and [t["trial"] for t in data["trials"]] == [2, 0]
    assert data["trials"][0]["seeds"] == [1000, 1001, 1002]
    assert data["trials"][1]["final_mean"] - data["trials"][0]["final_mean"] == pytest.approx(20.0)
    text = (folder / "revalidation.md").read_text()
    assert "| 0 (picked) | -8.00 |" in text and "Picked: trial 0" in text and "seeds 1000 … 1002" in text
    assert pick(data["trials"])["trial"] == 0
    capsys.readouterr()
    main(command)
    assert "reusing 6 of 6 runs" in capsys.readouterr().out


def test_revalidate_refuses_bad_arguments_in_one_line(tmp_path, capsys):
    storage = make_study(tmp_path, [-8.0])
    for args, message in (
        (f"--storage {storage} --study-name nope --algo rtddpg", "no study 'nope' in sqlite"),
        (f"--storage {storage} --study-name ddpg-fwmav --algo rtddpg --top 0", "--top 0 must be >= 1"),
        (f"--storage {storage} --study-name ddpg-fwmav --algo rtddpg --episodes 5", "--episodes 5: must"),
    ):
        with pytest.raises(SystemExit) as caught:
            main(f"revalidate {args} --out {tmp_path}".split())
        err = capsys.readouterr().err
        assert caught.value.code == 2 and message in err and "Traceback" not in err, err
