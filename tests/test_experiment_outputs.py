"""Records, statistics, figures and the report, on synthetic per-seed results."""

from __future__ import annotations

import numpy as np
import pytest

from sb3_twinning.common.defaults import N_BOOTSTRAP
from sb3_twinning.experiments import figures
from sb3_twinning.experiments.paper import CASES
from sb3_twinning.experiments.records import (
    EPISODE_FIELDS,
    episode_reaching,
    final_reward,
    load_case,
)
from sb3_twinning.experiments.report import case_rows, overtaking_episode, summary_rows, write_report
from sb3_twinning.experiments.runner import Job, write_npz_atomic

EPISODES, N_CYCLES = 60, 30


def synthetic_run(seed: int, rate: float, final: float) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    ep = np.arange(EPISODES)
    reward = -30 + (30 + final) * (1 - np.exp(-rate * ep)) + rng.normal(0, 0.5, EPISODES)
    arrays = {key: rng.uniform(size=EPISODES) for key in EPISODE_FIELDS}
    arrays["reward"] = reward
    arrays["assimilation_cost"] = 10.0 ** (-3 * ep / 50)
    t = np.linspace(0, 1.5, 121)
    state = np.zeros((121, 6))
    state[:, 4] = 1 - np.exp(-4 * t)
    arrays.update(
        flight_time=t,
        flight_state=state,
        flight_cycle_state=state[::4][: N_CYCLES + 1],
        flight_actions=np.full((N_CYCLES, 3), 0.5),
        buffer_real=rng.normal(size=(5, N_CYCLES + 1, 6)),
        buffer_virtual=rng.normal(size=(5, N_CYCLES + 1, 6)),
    )
    return arrays


@pytest.fixture()
def case2(tmp_path):
    specs = {"model_free": (0.05, -8.0), "model_based": (0.02, -15.0), "rt_max_variance": (0.2, -4.0)}
    for method, (rate, final) in specs.items():
        for seed in range(4):
            write_npz_atomic(
                Job("case2", method, seed, EPISODES).path(tmp_path), synthetic_run(seed, rate, final)
            )
    return tmp_path, load_case(tmp_path, "case2")


def test_load_and_summarise(case2):
    _, results = case2
    assert set(results) == {"model_free", "model_based", "rt_max_variance"}
    assert results["model_free"]["reward"].shape == (4, EPISODES)
    rows = {r["method"]: r for r in summary_rows(results)}
    assert rows["rt_max_variance"]["final_mean"] == pytest.approx(-4.0, abs=0.5)
    assert 5 < rows["rt_max_variance"]["episode_90"] < 20  # 90 % of a rate-0.2 exponential: ~ln(10)/0.2
    assert rows["model_free"]["episode_90"] is None  # never reaches the best final value


def test_claims_follow_the_data(case2):
    _, results = case2
    lines = CASES["case2"].claims(results)
    assert lines and all("HOLDS" in line for line in lines)
    assert not any("DOES NOT HOLD" in line for line in lines)
    swapped = {"model_free": results["model_based"], "model_based": results["model_free"]}
    assert any("DOES NOT HOLD" in line for line in CASES["case2"].claims(swapped))


def test_figures_and_report(case2):
    out, results = case2
    paths = [
        figures.plot_rewards(results, out / "f" / "rewards.png", "case 2"),
        figures.plot_fractions(results, out / "f" / "fractions.png", "case 2"),
        figures.plot_assimilation(results, out / "f" / "jp.png"),
        figures.plot_q(results, out / "f" / "q.png"),
        figures.plot_buffer_scatter(results["rt_max_variance"], out / "f" / "buffer.png", "buffer"),
        figures.plot_flight(results["rt_max_variance"], out / "f" / "flight.png", "flight"),
        figures.plot_paths(results, out / "f" / "paths.png", "paths"),
    ]
    assert all(p.stat().st_size > 10_000 for p in paths)
    report = write_report(out / "report.md", {"case2": results}, {"case2": paths}, CASES)
    text = report.read_text()
    assert "| rt_max_variance |" in text and "HOLDS" in text and "f/rewards.png" in text
    assert "| final reward (last 10) |" in text and "Final reward: the mean" not in text  # 55 ≥ 10 after N_e
    assert "### ablation" not in text  # no ablation method was run


def write_case(out, case: str, runs: dict[str, dict[str, np.ndarray]], seeds: int = 4):
    """Write ``runs`` (method → one seed's records) as ``seeds`` seed files of ``case`` and load them."""
    for method, arrays in runs.items():
        episodes = arrays["reward"].shape[0]
        for seed in range(seeds):
            noisy = dict(
                arrays, reward=arrays["reward"] + np.random.default_rng(seed).normal(0, 0.1, episodes)
            )
            write_npz_atomic(Job(case, method, seed, episodes).path(out), noisy)
    return load_case(out, case)


def table_column(text: str, column: str) -> dict[str, str]:
    """Method → the cell of ``column`` in the first Markdown table of ``text``."""
    lines = [line for line in text.splitlines() if line.startswith("|")]
    head = [cell.strip() for cell in lines[0].strip("|").split("|")]
    index = next(i for i, name in enumerate(head) if name.startswith(column))
    cells = [[cell.strip() for cell in line.strip("|").split("|")] for line in lines[2:]]
    rows = {}
    for row in cells:
        if row[0] in rows:  # a second table starts
            break
        rows[row[0]] = row[index]
    return rows


def test_the_table_and_the_claim_use_one_episode_to_90(tmp_path):
    # RT converges fast to −7, DDPG slowly to −12: DDPG never gets 90 % of the way to the best final (−7),
    # but it does get 90 % of the way from RT's start to its own final, which the old claim measured.
    results = write_case(
        tmp_path, "case1", {"rt": synthetic_run(0, 0.3, -7.0), "ddpg": synthetic_run(1, 0.05, -12.0)}
    )
    rows = {r["method"]: r for r in case_rows(CASES["case1"], results)}
    assert rows["ddpg"]["episode_90"] is None and rows["rt"]["episode_90"] is not None
    old_claim = episode_reaching(
        np.mean(results["ddpg"]["reward"], axis=0),
        float(np.mean(results["rt"]["reward"][:, 0])),
        rows["ddpg"]["final_mean"],
    )
    assert old_claim is not None  # the old claim line printed this number, the table None
    text = write_report(tmp_path / "report.md", {"case1": results}, {}, CASES).read_text()
    table = table_column(text, "episode to 90 %")
    assert table == {"rt": str(rows["rt"]["episode_90"]), "ddpg": "—"}  # never the word None
    assert "— (episode to 90 %): the seed-mean reward never closed 90 % of the gap within the run." in text
    (claim,) = [line for line in text.splitlines() if "90 %" in line and line.startswith("- **")]
    assert (
        f"episode to 90 %: RT {table['rt']}, DDPG {table['ddpg']})" in claim and "HOLDS" in claim
    )  # as in the table
    assert "None" not in text


def test_final_reward_never_counts_the_bootstrap_episodes(tmp_path, capsys):
    episodes = N_BOOTSTRAP + 7  # the last 10 would include 3 bootstrap episodes
    runs = {}
    for method, final in (("model_free", -5.0), ("model_based", -4.0)):
        arrays = synthetic_run(0, 0.1, final)
        arrays = {k: (v[:episodes] if k in EPISODE_FIELDS else v) for k, v in arrays.items()}
        arrays["reward"] = np.concatenate([np.full(N_BOOTSTRAP, -100.0), np.full(7, final)])
        runs[method] = arrays
    results = write_case(tmp_path, "case2", runs)
    rows = {r["method"]: r for r in summary_rows(results)}
    assert rows["model_free"]["final_mean"] == pytest.approx(-5.0, abs=0.1)  # the old last 10: −33.5
    assert rows["model_free"]["final_episodes"] == 7
    np.testing.assert_allclose(final_reward(results["model_based"]["reward"]), -4.0, atol=0.1)
    text = write_report(tmp_path / "report.md", {"case2": results}, {}, CASES).read_text()
    assert "| final reward (last 7 post-bootstrap) |" in text
    assert f"Final reward: the mean of the last 7 episodes, all there are after the {N_BOOTSTRAP} GP" in text
    from sb3_twinning.experiments.report import print_summary

    print_summary(CASES["case2"], results)
    assert "final (last 7 post-bootstrap)" in capsys.readouterr().out
    with pytest.raises(ValueError, match="no episode after the 5 bootstrap episodes"):
        final_reward(np.zeros((2, N_BOOTSTRAP)))


def test_the_extra_baselines_do_not_move_the_goal(tmp_path):
    runs = {"rt": synthetic_run(0, 0.3, -7.0), "ddpg": synthetic_run(1, 0.05, -12.0)}
    paper = {r["method"]: r for r in case_rows(CASES["case1"], write_case(tmp_path / "a", "case1", runs))}
    runs["sac"] = synthetic_run(2, 0.2, -3.0)  # ends far better than RT
    rows = {r["method"]: r for r in case_rows(CASES["case1"], write_case(tmp_path / "b", "case1", runs))}
    for method in ("rt", "ddpg"):
        assert rows[method]["episode_90"] == paper[method]["episode_90"]
    assert rows["sac"]["episode_90"] is not None  # measured against RT's final, which it passes


def test_statistics():
    assert episode_reaching(np.array([-10, -5, -2, -1.0]), -10, -1) == 4  # threshold −1.9
    assert episode_reaching(np.array([-10, -9.0]), -10, -1) is None
    lead = np.tile(np.linspace(-10, 0, 40), (2, 1))
    assert overtaking_episode(lead, np.full((2, 40), -5.0)) == 23  # trailing 5-mean of episodes 19–23 > −5


def test_missing_results_raise(tmp_path):
    with pytest.raises(FileNotFoundError, match="case9"):
        load_case(tmp_path, "case9")


@pytest.mark.parametrize(
    ("seeds", "verdict"),
    [
        (1, "- **CANNOT BE JUDGED** with 1 seed (at least 3 needed): "),
        (2, "- **CANNOT BE JUDGED** with 2 seeds (at least 3 needed): "),
        (3, "- **"),
    ],
)
def test_claims_need_three_seeds_and_one_seed_has_no_spread(tmp_path, seeds, verdict):
    runs = {"rt": synthetic_run(0, 0.3, -7.0), "ddpg": synthetic_run(1, 0.05, -12.0)}
    results = write_case(tmp_path, "case1", runs, seeds)
    text = write_report(tmp_path / "report.md", {"case1": results}, {}, CASES).read_text()
    claims = [line for line in text.splitlines() if line.startswith("- **")]
    assert len(claims) == 2 and all(line.startswith(verdict) for line in claims)
    judged = all(line.startswith(("- **HOLDS**", "- **DOES NOT HOLD**")) for line in claims)
    assert judged == (seeds >= 3)
    final = table_column(text, "final reward")
    assert final["rt"].endswith(" ± —") == (seeds == 1)  # no spread of one seed, never "± 0.00"
    assert "mean ± sample standard deviation over seeds" in text  # what ± is
    assert "95 % percentile-bootstrap confidence intervals of the mean" in text  # what the figures' bands are


def test_s_per_episode_leaves_out_the_one_off_costs(tmp_path):
    """RT's first episode compiled its kernels (11 s) and its bootstrap episodes have no updates (0.01 s);
    DDPG played its bootstrap episodes untimed. Both learn at their own pace afterwards."""
    episodes = N_BOOTSTRAP + 3
    runs = {}
    for method, seconds, first in (("rt", 0.3, 11.0), ("ddpg", 0.25, np.nan)):
        arrays = {
            k: (v[:episodes] if k in EPISODE_FIELDS else v) for k, v in synthetic_run(0, 0.2, -7.0).items()
        }
        arrays["wall_time"] = np.concatenate(
            [[first], np.full(N_BOOTSTRAP - 1, 0.01 if method == "rt" else np.nan), np.full(3, seconds)]
        )
        runs[method] = arrays
    results = write_case(tmp_path, "case1", runs, seeds=3)
    text = write_report(tmp_path / "report.md", {"case1": results}, {}, CASES).read_text()
    assert table_column(text, "s / episode") == {"ddpg": "0.250", "rt": "0.300"}  # the old median: rt 0.155
    assert "here 32.1 s over all runs, at most 10.7 s (case1 rt), counted in the training time" in text


def test_s_per_episode_starts_after_each_methods_own_bootstrap(tmp_path):
    """The ablation without the GP bootstrap learns from its first episode (0.1 s each, then 0.3 s): all its
    episodes count; model-free played its N_e bootstrap episodes untimed."""
    episodes = N_BOOTSTRAP + 3
    runs = {}
    for method, times in (
        ("model_free", [np.nan] * N_BOOTSTRAP + [0.25] * 3),
        ("model_based_no_bootstrap", [0.1] * N_BOOTSTRAP + [0.3] * 3),
    ):
        arrays = {
            k: (v[:episodes] if k in EPISODE_FIELDS else v) for k, v in synthetic_run(0, 0.2, -7.0).items()
        }
        arrays["wall_time"] = np.array(times)
        runs[method] = arrays
    results = write_case(tmp_path, "case2", runs, seeds=3)
    rows = {r["method"]: r for r in case_rows(CASES["case2"], results)}
    assert rows["model_based_no_bootstrap"]["wall_time_per_episode"] == pytest.approx(0.1)  # not 0.3
    assert rows["model_free"]["wall_time_per_episode"] == pytest.approx(0.25)
