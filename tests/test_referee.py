"""Referee mechanisms (paper §3.4) from hand-fed cost sequences."""

import math

import pytest

from sb3_twinning.common.referee import Referee, RefereeConfig, rvet_ratio, scaled, twin_error

MF, MB = "model_free", "model_based"


def feed(referee, live, steps):
    """Feed (real, j_live, j_idle, dw) tuples (no twin predictions), following the referee's live decisions."""
    decisions = []
    for real, j_live, j_idle, dw in steps:
        decision = referee.step(live, real, j_live, j_idle, dw, predicted_cost=None)
        live = decision.live
        decisions.append(decision)
    return decisions


def test_config_defaults_are_table_1():
    cfg = RefereeConfig()
    assert (cfg.c_m, cfg.c_pi, cfg.c_w) == (2, 5, 5)
    assert (cfg.t_j, cfg.t_ji, cfg.t_w, cfg.rvet_low, cfg.rvet_high) == (1.0, 0.8, 0.05, 0.0, 40.0)


@pytest.mark.parametrize(
    "kwargs", [{"c_pi": 0}, {"c_w": 1.5}, {"t_j": -1.0}, {"rvet_low": 5.0, "rvet_high": 1.0}, {"window": 0}]
)
def test_config_rejects_bad_values(kwargs):
    name = next(iter(kwargs))
    with pytest.raises(ValueError, match=name):
        RefereeConfig(**kwargs)


def test_switch_after_c_pi_consecutive_worse_episodes():
    referee = Referee()
    # live (MF) worse than idle 4 times, then one better episode resets the counter
    steps = [(None, 10.0, 5.0, 1.0)] * 4 + [(None, 4.0, 5.0, 1.0)] + [(None, 10.0, 5.0, 1.0)] * 5
    decisions = feed(referee, MF, steps)
    assert [d.switched for d in decisions] == [False] * 9 + [True]
    assert decisions[-1].live == MB
    assert decisions[3].switch_count == 4 and decisions[4].switch_count == 0


def test_no_switch_when_live_equals_idle():
    decisions = feed(Referee(), MF, [(None, 5.0, 5.0, 1.0)] * 10)
    assert not any(d.switched for d in decisions)


def test_clone_when_live_better_by_t_ji():
    referee = Referee()
    # J_live = 7 < 0.8 * 10: clone after C_w = 5 episodes, counter restarts
    decisions = feed(referee, MB, [(None, 7.0, 10.0, 1.0)] * 10)
    assert [d.cloned_into for d in decisions] == [None] * 4 + [MF] + [None] * 4 + [MF]
    assert all(d.live == MB for d in decisions)


def test_clone_when_idle_stagnates():
    decisions = feed(Referee(), MF, [(None, 9.0, 10.0, 0.01)] * 5)  # J ratio 0.9 > 0.8 but dw < T_w
    assert decisions[-1].cloned_into == MB
    decisions = feed(Referee(), MF, [(None, 9.0, 10.0, 0.5)] * 5)  # neither condition
    assert all(d.cloned_into is None for d in decisions)


def test_clone_goes_from_the_lower_twin_cost_to_the_higher():
    # dw_idle < T_w while the idle policy is better (J_idle 10 < J_live 11; T_J = 1.2 prevents a switch):
    # §3.4 copies "from the better-performing policy to the weaker one", i.e. idle -> live
    referee = Referee(RefereeConfig(t_j=1.2))
    decisions = feed(referee, MF, [(None, 11.0, 10.0, 0.01)] * 5)
    assert [d.cloned_into for d in decisions] == [None] * 4 + [MF]
    assert decisions[-1].live == MF and not decisions[-1].switched
    # with the model-based policy live the same situation clones into the model-based one
    decisions = feed(Referee(RefereeConfig(t_j=1.2)), MB, [(None, 11.0, 10.0, 0.01)] * 5)
    assert decisions[-1].cloned_into == MB
    # ties go live -> idle
    referee = Referee()
    decisions = feed(referee, MB, [(None, 10.0, 10.0, 0.01)] * 5)
    assert decisions[-1].cloned_into == MF


def test_rvet_pairs_real_cost_with_its_prediction():
    referee = Referee(RefereeConfig(window=1))
    assert referee.step(MF, None, 10.0, 10.0, 1.0, predicted_cost=None).rvet is None  # bootstrap
    assert referee.step(MF, 12.0, 8.0, 10.0, 1.0, predicted_cost=10.0).rvet is None  # first pair
    decision = referee.step(MF, 11.0, 7.0, 10.0, 1.0, predicted_cost=8.0)
    # Δreal = 11 - 12 = -1, Δvirtual = 8 - 10 = -2; the twin costs after the updates play no part
    assert decision.rvet == pytest.approx(0.5)
    # an episode the twin could not predict is left out of the averages
    assert referee.step(MF, 50.0, 7.0, 10.0, 1.0, predicted_cost=math.inf).rvet is None
    assert list(referee.real_costs) == [11.0]
    assert referee.step(MF, 10.0, 7.0, 10.0, 1.0, predicted_cost=6.0).rvet == pytest.approx(0.5)


def test_rvet_fail_after_more_than_c_m_violations_and_recovery():
    referee = Referee(RefereeConfig(window=1, rvet_rel_tol=1e-3))
    live = MB
    referee.step(live, None, 10.0, 12.0, 1.0, predicted_cost=None)
    referee.step(live, 10.0, 10.0, 12.0, 1.0, predicted_cost=10.0)
    # twin predicts improvement (10 -> 9 -> 8 ...) while the real cost gets worse: RVET < 0
    decisions = [referee.step(MB, 10.0 + i, 9.0 - i, 12.0, 1.0, predicted_cost=10.0 - i) for i in range(1, 4)]
    assert [d.rvet_fail for d in decisions] == [False, False, True]
    assert all(not 0.0 <= d.rvet <= 40.0 for d in decisions)
    assert decisions[-1].live == MF and decisions[-1].switched
    # while failing, switch and clone are suspended even if the idle policy looks better
    # (pair: real 10 with the forced model-free policy's prediction 12: Δreal = -3, Δvirtual = +5)
    fail = referee.step(MF, 10.0, 20.0, 1.0, 0.0, predicted_cost=12.0)
    assert fail.rvet < 0 and fail.rvet_fail and fail.live == MF and fail.cloned_into is None
    assert fail.switch_count == 0 and fail.clone_count == 0
    # the twin's prediction and reality agree again (Δreal = +2, Δvirtual = +8): the fail clears
    ok = referee.step(MF, 12.0, 19.0, 25.0, 1.0, predicted_cost=20.0)
    assert 0.0 <= ok.rvet <= 40.0 and not ok.rvet_fail


def test_rvet_guard_near_zero_denominator():
    assert rvet_ratio(0.0, 0.0, 10.0, 1e-3) == 0.0
    assert rvet_ratio(1.0, 0.0, 10.0, 1e-3) == pytest.approx(100.0)
    # below the floor δ = 0.01 the sign of the predicted change is noise: only |Δreal| / δ counts
    assert rvet_ratio(1.0, -1e-9, 10.0, 1e-3) == pytest.approx(100.0)
    assert rvet_ratio(-0.1, 1e-9, 10.0, 1e-3) == pytest.approx(10.0)
    # above it, eq. (15) with its sign
    assert rvet_ratio(1.0, 0.5, 10.0, 1e-3) == pytest.approx(2.0)
    assert rvet_ratio(-1.0, 0.5, 10.0, 1e-3) == pytest.approx(-2.0)
    assert math.isfinite(rvet_ratio(1.0, 0.0, 0.0, 1e-3))
    # a twin that predicts no change: unchanged reality passes, a real change is a violation
    referee = Referee(RefereeConfig(window=1, rvet_rel_tol=1e-3))
    decisions = [referee.step(MF, 3.0, 5.0, 5.0, 1.0, predicted_cost=5.0) for _ in range(3)]
    assert decisions[-1].rvet == 0.0 and referee.rvet_violations == 0
    decisions = [referee.step(MF, 3.0 + i, 5.0, 5.0, 1.0, predicted_cost=5.0) for i in range(1, 4)]
    assert all(d.rvet > 40.0 for d in decisions) and decisions[-1].rvet_fail


def test_rvet_uses_moving_averages():
    referee = Referee(RefereeConfig(window=2))
    referee.step(MF, 10.0, 8.0, 10.0, 1.0, predicted_cost=10.0)  # pair (10, 10)
    decision = referee.step(MF, 6.0, 8.0, 10.0, 1.0, predicted_cost=8.0)  # averages (8, 9) vs (10, 10)
    assert decision.rvet == pytest.approx((8.0 - 10.0) / (9.0 - 10.0))


def test_model_failure_forces_model_free():
    referee = Referee()
    decision = referee.step(MB, 5.0, math.inf, 3.0, 1.0, predicted_cost=5.0)
    assert decision.model_failure and decision.rvet_fail and decision.live == MF and decision.switched
    decision = referee.step(MF, 5.0, 4.0, 3.0, 1.0, twin_failed=True, predicted_cost=4.0)
    assert decision.model_failure and decision.live == MF and not decision.reset_model_based
    assert decision.rvet is None and not referee.real_costs  # model failures enter no RVET pair


@pytest.mark.parametrize(
    ("live", "j_live", "j_idle", "reset"),
    [
        (MB, math.inf, 3.0, True),  # the live model-based policy diverges in the twin
        (MF, 3.0, math.nan, True),  # the idle model-based policy diverges in the twin
        (MF, math.inf, 3.0, False),  # the model-free one diverges: nothing to reset from
        (MB, math.inf, math.inf, False),  # both diverge: the twin is at fault
    ],
)
def test_model_based_reset_when_only_its_twin_cost_is_non_finite(live, j_live, j_idle, reset):
    referee = Referee()
    decision = referee.step(live, 5.0, j_live, j_idle, 1.0, predicted_cost=5.0)
    assert decision.model_failure and decision.rvet_fail and decision.live == MF
    assert decision.reset_model_based is reset


def test_rvet_fail_after_a_model_based_reset_clears():
    referee = Referee(RefereeConfig(window=1))
    referee.step(MF, 10.0, 9.0, 10.0, 1.0, predicted_cost=10.0)
    reset = referee.step(
        MF, 9.0, 8.0, math.inf, 1.0, predicted_cost=9.0
    )  # the MB policy diverges in the twin
    assert reset.reset_model_based and reset.rvet_fail
    # the reset model-based policy (= model-free weights) is finite again; reality follows the twin
    decisions = [referee.step(MF, 8.0 - i, 7.0 - i, 7.5 - i, 1.0, predicted_cost=8.0 - i) for i in range(2)]
    assert decisions[0].rvet == pytest.approx(1.0) and not decisions[0].rvet_fail
    assert not any(d.reset_model_based for d in decisions)


def test_rejects_bad_inputs():
    with pytest.raises(ValueError, match="live"):
        Referee().step("both", None, 1.0, 1.0, 1.0, predicted_cost=None)
    with pytest.raises(ValueError, match="real episode cost"):
        Referee().step(MF, math.nan, 1.0, 1.0, 1.0, predicted_cost=1.0)


def test_config_of_what_an_algorithm_is_given():
    assert RefereeConfig.of(None) == RefereeConfig()
    assert RefereeConfig.of({"t_j": 1.2}) == RefereeConfig(t_j=1.2)
    assert RefereeConfig.of(RefereeConfig(c_pi=3), t_j=1.1) == RefereeConfig(c_pi=3, t_j=1.1)
    with pytest.raises(ValueError, match="t_j"):
        RefereeConfig.of({"t_j": 1.2}, t_j=-1.0)
    trusting = {"trust_tol": 0.5}
    assert RefereeConfig.of(None, trusting) == RefereeConfig(trust_tol=0.5)
    assert RefereeConfig.of({"t_j": 1.2}, trusting) == RefereeConfig(t_j=1.2, trust_tol=0.5)
    assert RefereeConfig.of({"trust_tol": None}, trusting) == RefereeConfig()
    assert RefereeConfig.of(RefereeConfig(c_pi=3), trusting) == RefereeConfig(c_pi=3)  # a config is whole


@pytest.mark.parametrize("threshold", [0.8, 1.0, 1.3])
@pytest.mark.parametrize("cost", [0.0, 7.5, -7.5, 1e6, -1e6])
def test_scaled_keeps_the_relative_margin_whatever_the_sign(threshold, cost):
    assert scaled(threshold, cost) == pytest.approx(cost + (threshold - 1.0) * abs(cost))
    if cost >= 0:
        assert scaled(threshold, cost) == threshold * cost  # the paper's product, bit for bit


def test_clone_on_negative_costs_needs_the_live_policy_better():
    # live -190, idle -200: the live policy is worse; the plain product (-190 < 0.8 * -200 = -160) would clone
    assert all(d.cloned_into is None for d in feed(Referee(), MB, [(None, -190.0, -200.0, 1.0)] * 10))
    # live -300, idle -200: live better by more than 20 % of |J_idle|, the clone of the T_Ji branch
    decisions = feed(Referee(), MB, [(None, -300.0, -200.0, 1.0)] * 5)
    assert decisions[-1].cloned_into == MF


def test_switch_on_negative_costs_with_t_j_above_one():
    # T_J = 1.2: switch when the live policy is worse than idle by more than 20 % of |J_idle|
    slightly = feed(Referee(RefereeConfig(t_j=1.2)), MF, [(None, -190.0, -200.0, 1.0)] * 10)
    assert not any(d.switched for d in slightly)  # the plain product (-190 > 1.2 * -200) would switch
    clearly = feed(Referee(RefereeConfig(t_j=1.2)), MF, [(None, -150.0, -200.0, 1.0)] * 5)
    assert clearly[-1].switched and clearly[-1].live == MB


def feed_predicted(referee, live, steps):
    """Feed (real, predicted, j_live, j_idle, dw) tuples, following the referee's live decisions."""
    decisions = []
    for real, predicted, j_live, j_idle, dw in steps:
        decision = referee.step(live, real, j_live, j_idle, dw, predicted_cost=predicted)
        live = decision.live
        decisions.append(decision)
    return decisions


def test_twin_error_is_the_relative_error_of_the_paired_costs():
    assert twin_error([100.0, -50.0], [110.0, -40.0]) == pytest.approx(20.0 / 150.0)
    assert twin_error([0.0, 0.0], [0.0, 0.0]) == 0.0
    assert twin_error([-93.0], [-4e4]) == pytest.approx((4e4 - 93.0) / 93.0)


def test_untrusted_twin_blocks_switch_and_clone_and_forces_model_free():
    # MountainCar-like: the real episodes cost -93, the twin predicts -4e4, and both actors' twin costs make
    # the model-based one look far better (switch and, once live, clone condition)
    steps = [(-93.0, -4e4, -4e4, -8e4, 1.0)] * 12
    referee = Referee(RefereeConfig(trust_tol=0.5))
    decisions = feed_predicted(referee, MF, steps)
    assert all(d.untrusted and d.live == MF and not d.switched and d.cloned_into is None for d in decisions)
    assert decisions[-1].twin_error == pytest.approx((4e4 - 93.0) / 93.0)
    assert (referee.switch_count, referee.clone_count) == (0, 0)
    # the model-based actor live when the twin turns out wrong: back to the model-free one
    back = Referee(RefereeConfig(trust_tol=0.5)).step(MB, -93.0, -4e4, -8e4, 1.0, predicted_cost=-4e4)
    assert back.untrusted and back.switched and back.live == MF
    # without the test (the paper) the same costs switch to the model-based actor after C_pi episodes
    assert feed_predicted(Referee(), MF, steps)[4].switched


def test_trusted_twin_lets_the_referee_judge():
    # predictions within 10 % of the real costs: the switch of Table 1 after C_pi episodes
    decisions = feed_predicted(
        Referee(RefereeConfig(trust_tol=0.5)), MF, [(100.0, 110.0, 10.0, 5.0, 1.0)] * 5
    )
    assert not any(d.untrusted for d in decisions)
    assert decisions[-1].twin_error == pytest.approx(0.1)
    assert [d.switched for d in decisions] == [False] * 4 + [True]


def test_before_the_first_paired_episode_the_referee_judges_as_the_papers():
    # GP bootstrap episodes give no real cost of a policy: no evidence against the twin yet
    decisions = feed(Referee(RefereeConfig(trust_tol=0.5)), MF, [(None, 10.0, 5.0, 1.0)] * 5)
    assert all(not d.untrusted and d.twin_error is None for d in decisions)
    assert [d.switched for d in decisions] == [False] * 4 + [True]
    # the model-based actor switched in flies one episode; its pair refutes the twin and sends it back
    back = Referee(RefereeConfig(trust_tol=0.5)).step(MB, 83.0, -4e4, -3e4, 1.0, predicted_cost=-4.1e4)
    assert back.untrusted and back.switched and back.live == MF


def test_trust_recovers_when_the_window_forgets_the_bad_predictions():
    referee = Referee(RefereeConfig(trust_tol=0.5, window=2))
    bad = feed_predicted(referee, MF, [(100.0, 1000.0, 10.0, 5.0, 1.0)] * 3)
    good = feed_predicted(referee, MF, [(100.0, 100.0, 10.0, 5.0, 1.0)] * 7)
    assert all(d.untrusted for d in bad)
    assert [d.untrusted for d in good] == [True, False, False, False, False, False, False]
    assert (
        good[-2].switched and good[-2].switch_count == 0
    )  # C_pi = 5 trusted episodes after the window cleared


@pytest.mark.parametrize("prediction", [math.inf, -math.inf, math.nan])
def test_an_unpredictable_real_episode_is_untrusted_at_once(prediction):
    # a trusted window, then the model-based actor flies and the twin's rollout of it overflows: RVET cannot
    # pair the episode, the trust test sends the model-free actor back after this one episode
    referee = Referee(RefereeConfig(trust_tol=0.5))
    feed_predicted(referee, MF, [(100.0, 100.0, 10.0, 5.0, 1.0)] * 3)
    window = list(referee.real_costs)
    probe = referee.step(MB, 100.0, 10.0, 5.0, 1.0, predicted_cost=prediction)
    assert probe.untrusted and probe.switched and probe.live == MF and probe.twin_error == math.inf
    assert probe.rvet is None and list(referee.real_costs) == window  # nothing non-finite in the window
    # the next (paired, accurate) episode is trusted again: one failed probe costs one episode
    assert not referee.step(MF, 100.0, 10.0, 5.0, 1.0, predicted_cost=100.0).untrusted
    # without the trust test (the paper) the unpaired episode changes nothing: the model-based actor stays
    paper = Referee()
    feed_predicted(paper, MF, [(100.0, 100.0, 10.0, 5.0, 1.0)] * 3)
    assert paper.step(MB, 100.0, 10.0, 5.0, 1.0, predicted_cost=prediction).live == MB


@pytest.mark.parametrize("value", [0.0, -0.5, math.nan, math.inf, "0.5"])
def test_trust_tol_rejects_bad_values(value):
    with pytest.raises(ValueError, match="trust_tol"):
        RefereeConfig(trust_tol=value)
