"""What a reader sees in the figures: bands within the quantity's range and said what they are, the GP
bootstrap episodes marked and kept out of the y-range, one colour per method in every figure, the flight with
one unit per axis and its target."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.colors import to_hex

from sb3_twinning.common.defaults import N_BOOTSTRAP
from sb3_twinning.experiments import figures
from sb3_twinning.experiments.paper import CASES
from sb3_twinning.experiments.records import EPISODE_FIELDS
from sb3_twinning.experiments.report import method_bootstrap
from sb3_twinning.experiments.study import Method

EPISODES = N_BOOTSTRAP + 7


@pytest.fixture()
def drawn(monkeypatch):
    """The figures the plot functions draw, kept open instead of saved."""
    kept: list[plt.Figure] = []

    def keep(fig, path):
        kept.append(fig)
        return path

    monkeypatch.setattr(figures, "_save", keep)
    yield kept
    for fig in kept:
        plt.close(fig)


def method_records(learning: np.ndarray, bootstrap: float = -80.0) -> dict[str, np.ndarray]:
    """Stacked records of one method: the same GP bootstrap episodes for every seed, then ``learning``."""
    seeds = learning.shape[0]
    out = {key: np.zeros((seeds, EPISODES)) for key in EPISODE_FIELDS}
    out["reward"] = np.hstack([np.full((seeds, N_BOOTSTRAP), bootstrap), learning])
    out["live_model_free"] = np.tile((np.arange(EPISODES) < N_BOOTSTRAP).astype(float), (seeds, 1))
    out["live_model_free"][0, N_BOOTSTRAP:] = 1.0  # one seed of three stays model-free
    return out


def band_extent(ax: plt.Axes) -> tuple[float, float]:
    """Lowest and highest y of the filled bands of ``ax``."""
    ys = np.concatenate([p.vertices[:, 1] for c in ax.collections for p in c.get_paths()])
    return float(ys.min()), float(ys.max())


def line(ax: plt.Axes, label: str):
    (found,) = [ln for ln in ax.get_lines() if ln.get_label() == label]
    return found


def test_bands_stay_within_the_quantitys_range(drawn, tmp_path):
    # three seeds, one far below the others: a Student-t interval of the mean would reach above 0
    learning = np.array([[-1.0] * 7, [-2.0] * 7, [-200.0] * 7])
    rt = method_records(learning)
    figures.plot_rewards({"rt": rt}, tmp_path / "r.png", "rewards")
    figures.plot_fractions({"rt": rt}, tmp_path / "f.png", "referee")
    low, high = band_extent(drawn[0].axes[0])
    assert high <= 0.0 and low >= -200.0  # a reward ≤ 0 stays ≤ 0, within the seeds' range
    low, high = band_extent(drawn[1].axes[0])
    assert 0.0 <= low and high <= 100.0  # a share of runs stays in 0–100 %
    legend = drawn[0].axes[0].get_legend()
    assert legend.get_title().get_text() == "line: seed mean; band: 95 % bootstrap CI"


def test_seed_band_is_the_bootstrap_interval_of_the_mean():
    values = np.array([[0.0, 1.0], [1.0, 1.0], [0.0, np.nan]])
    mean, lo, hi = figures.seed_band(values)
    np.testing.assert_allclose(mean, [1 / 3, 1.0])
    assert 0.0 <= lo[0] < mean[0] < hi[0] <= 1.0 and lo[1] == hi[1] == 1.0
    one = figures.seed_band(values[:1])
    np.testing.assert_array_equal(one[1], one[2])  # one seed: no band
    np.testing.assert_array_equal(figures.seed_band(values)[1], lo)  # the same figure every time


def test_the_bootstrap_episodes_are_marked_and_do_not_set_the_y_range(drawn, tmp_path):
    rng = np.random.default_rng(0)
    results = {m: method_records(-5 + rng.normal(0, 1, (3, 7)), bootstrap=-500.0) for m in ("ddpg", "rt")}
    figures.plot_rewards(results, tmp_path / "r.png", "rewards")
    ax = drawn[0].axes[0]
    assert ax.get_ylim()[0] > -20  # the learning episodes' range, not the bootstrap's −500
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    assert texts[:2] == [f"GP bootstrap (ep. 1–{N_BOOTSTRAP})", "the same GP episodes for all"]
    assert line(ax, "rt (3 seeds)").get_xdata()[0] == N_BOOTSTRAP  # on from the last shared episode
    assert line(ax, "the same GP episodes for all").get_xdata()[-1] == N_BOOTSTRAP


def test_a_method_keeps_its_colour_in_every_figure(drawn, tmp_path):
    learning = np.full((3, 7), -5.0)
    rt, ddpg = method_records(learning), method_records(learning - 1)
    figures.plot_rewards({"ddpg": ddpg, "rt": rt}, tmp_path / "a.png", "case")
    figures.plot_rewards({"rt_tuned": rt, "rt": rt, "ddpg": ddpg}, tmp_path / "b.png", "tuned study")
    figures.plot_fractions({"rt": rt}, tmp_path / "c.png", "referee")  # rt alone: once the first colour
    colours = {to_hex(line(fig.axes[0], "rt (3 seeds)").get_color()) for fig in drawn}
    assert colours == {to_hex(figures.method_style("rt")["color"])}
    tuned = line(drawn[1].axes[0], "rt_tuned (3 seeds)")
    assert to_hex(tuned.get_color()) == colours.pop() and tuned.get_linestyle() == "--"
    assert figures.method_style("model_free") == figures.method_style("ddpg")  # the same training


def test_seed_counts_are_pluralised(drawn, tmp_path):
    one, two = method_records(np.full((1, 7), -5.0)), method_records(np.full((2, 7), -6.0))
    figures.plot_rewards({"rt": one, "ddpg": two}, tmp_path / "r.png", "rewards")
    labels = {ln.get_label() for ln in drawn[0].axes[0].get_lines()}
    assert {"rt (1 seed)", "ddpg (2 seeds)"} <= labels


def test_the_flight_has_one_unit_per_axis_and_the_target(drawn, tmp_path):
    t = np.linspace(0, 1.5, 61)
    state = np.zeros((2, 61, 6))
    state[:, :, 4] = 1 - np.exp(-4 * t)
    rec = {
        "flight_time": np.tile(t, (2, 1)),
        "flight_state": state,
        "flight_actions": np.full((2, 30, 3), 0.5),
        "reward": np.zeros((2, EPISODES)),
    }
    figures.plot_flight(rec, tmp_path / "flight.png", "flight")
    axes = {ax.get_ylabel(): ax for ax in drawn[0].axes}
    assert set(axes) == {
        "position / R",
        "pitch θ [deg]",
        "velocity [m/s]",
        "pitch rate θ̇ [rad/s]",
        "action [deg]",
        "A_off [deg]",
    }
    np.testing.assert_allclose(line(axes["position / R"], "target z'").get_ydata(), 1.0 / 0.05)  # z = 1 m
    np.testing.assert_allclose(line(axes["position / R"], "target x'").get_ydata(), 0.0)
    np.testing.assert_allclose(line(axes["pitch θ [deg]"], "target θ").get_ydata(), 0.0)
    assert drawn[0].get_suptitle() == "flight — 2 seeds; line: seed mean; band: 95 % bootstrap CI"


def test_each_method_starts_with_its_own_bootstrap_episodes():
    assert method_bootstrap(Method("ddpg", "Pendulum-v1")) == 0  # a plain algorithm's None: none
    assert method_bootstrap(Method("rtddpg", "Pendulum-v1")) == N_BOOTSTRAP  # RT's own setting
    assert method_bootstrap(Method("rtddpg", "Pendulum-v1", hyperparams={"n_bootstrap_episodes": 2})) == 2
    case = CASES["case2"]
    assert method_bootstrap(case.methods["model_free"]) == N_BOOTSTRAP  # the paper's DDPG prefills N_e
    assert figures.bootstrap_episodes(case, {"model_based_no_bootstrap": {}}) == 0
    assert figures.bootstrap_episodes(case, {"model_based_no_bootstrap": {}, "model_free": {}}) == N_BOOTSTRAP


def test_a_buffer_of_any_state_dimension_is_drawn(drawn, tmp_path):
    rng = np.random.default_rng(0)
    for d in (2, 4, 6):
        rec = {
            "buffer_real": rng.normal(size=(2, 5, 11, d)),
            "buffer_virtual": rng.normal(size=(2, 5, 11, d)),
        }
        figures.plot_buffer_scatter(rec, tmp_path / "b.png", "buffer")
    shown = [[ax.get_xlabel() for ax in fig.axes if ax.get_visible()] for fig in drawn]
    assert shown[0] == ["real s[0]", "real s[1]"] and len(shown[1]) == 4
    assert shown[2] == [
        "real ẋ [m/s]",
        "real ż [m/s]",
        "real θ̇ [rad/s]",
        "real x [m]",
        "real z [m]",
        "real θ [rad]",
    ]


def test_a_diverged_critic_is_left_out_of_its_figure(tmp_path):
    """Q of a critic that diverged (±inf, beyond ±1e12) is not drawn; the figure is written."""
    q = np.array([[1e308, -1e308, np.inf, -np.inf, np.nan, 1.0, 2.0, 3.0]])
    path = figures.plot_q({"rt": {"mean_q": q}}, tmp_path / "q.png", n_bootstrap=0)
    assert path.stat().st_size > 10_000
    mean, lo, hi = figures.seed_band(q)
    assert np.isnan(mean[:5]).all() and np.array_equal(mean[5:], [1.0, 2.0, 3.0])
