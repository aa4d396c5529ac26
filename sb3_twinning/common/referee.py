"""The policy referee of paper §3.4 (Fig. 3), Algorithm 1 step 7, as a pure state machine.

Once per real episode the referee receives the real cost J̌_a of the episode the live policy just flew, the
twin costs J_a,live and J_a,idle (eq. 13) of both policies after their updates, and the idle policy's
normalised weight update dw_a. Lower is better. The paper's costs are ≥ 0 (the drone's rewards are ≤ 0); an
env's rewards can be positive (MountainCarContinuous-v0's goal bonus, InvertedPendulum-v5's +1 per step), so
its costs can be < 0, and every ratio test "J > T · J'" below reads "J > T ⊙ J'" with T ⊙ J' = T · J' for
J' ≥ 0 and (2 − T) · J' for J' < 0 (:func:`scaled`): J' moved by (T − 1) · |J'|, the same relative margin
whatever the sign (the plain product would turn "live 20 % better than idle" into "live at most 20 % worse"
for negative costs). Mechanisms, in this order:

0. **Model failure.** A non-finite twin cost or a diverged twin fit counts as an RVET fail (below). If only
   the model-based policy's J_a is non-finite (the model-free one is finite), the model-based actor is
   **reset** by cloning model-free → model-based: nothing else could change its weights while the fail
   pauses its training, so without the reset the fail would never clear. The prediction for the next
   (model-free) episode is then J_mf, so RVET can be computed again and clear the fail.
1. **RVET** (eq. 15) on moving averages (window ``window``) of the live policy's real costs J̌ and of the
   twin's predictions J of the same episodes: the very weights that flew, from the episode's start state,
   for its length, by the twin before it learned from the episode
   (:meth:`~sb3_twinning.common.twin.DigitalTwin.predict_episode_cost`; for the paper's fixed start this
   is the twin cost J_a of the policy that flew):
   RVET_i = (J̌̄_i − J̌̄_{i−1}) / (J̄_i − J̄_{i−1}). The denominator is guarded: if the twin predicts no
   significant change, |ΔJ̄| < δ = ``rvet_rel_tol`` · max(|J̄_i|, |J̄_{i−1}|, 1e-12), the sign of the predicted
   improvement is noise and cannot be checked, so RVET = |ΔJ̌̄| / δ — finite, ≈ 0 (a pass) when reality does
   not change either, large (a violation) for a real change the twin did not predict. Without the guard a
   converged pair of policies would flip the sign of RVET at random and raise spurious RVET fails.
   RVET outside [RVET_l, RVET_u] for more than
   C_M consecutive episodes raises **RVET fail**: the model-free policy is forced live, switch and clone are
   suspended and the model-based training is paused; the first RVET inside the bounds clears it.
   RVET needs a real cost of the live policy, so it is skipped during the GP bootstrap episodes.
1b. **Trust** (not in the paper; off unless ``trust_tol`` is set): switch and clone judge the policies on twin
   costs, which mean nothing where the twin mispredicts reality. RVET compares changes, not levels: a twin
   whose fitted reward misses a goal bonus predicts −4 · 10⁴ for episodes that really cost −93, steadily,
   and passes it. The trust test compares levels on the same pairs (real cost J̌_k, prediction J_k of the
   live policy's episodes in RVET's window): the twin's relative error
   ε = Σ_k |J_k − J̌_k| / max(Σ_k |J̌_k|, 1e-12). While ε > ``trust_tol`` the twin is **untrusted**: the
   model-free policy is live (forced back if it was not), switch and clone are suspended and their counters
   reset; the model-based training goes on (unlike an RVET fail), so the model-based actor is ready when
   the twin has learned reality. A real episode the twin cannot predict at all (a non-finite prediction of
   the weights that flew, e.g. a model-based actor whose twin rollout overflows) is the same evidence at its
   extreme: ε = ∞ for that episode (not pushed into the window, whose averages it would poison), so a failed
   probe of the model-based actor costs one episode (RVET skips such an unpaired episode and cannot see it).
   Before the first pair (the GP bootstrap) there is no evidence against the twin and the referee judges as
   the paper's does: a model-based actor switched in then flies one episode, whose pair is the evidence.
2. **Switch**: J_live > T_J ⊙ J_idle for C_π consecutive episodes → the idle policy becomes live.
3. **Clone**: dw_idle < T_w or J_live < T_Ji ⊙ J_idle for C_w consecutive episodes → the weights of the
   policy with the lower twin cost (ties: the live one) are copied into the other one ("from the
   better-performing policy to the weaker one", §3.4). On the T_Ji branch that is always live → idle; on
   the T_w branch it can be idle → live.

A switch resets both counters; a clone resets its own. "Consecutive" means the counter is reset whenever
its condition is false in an episode.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from sb3_twinning.common.policy_types import MODEL_BASED, MODEL_FREE, POLICY_TYPES, counterpart


@dataclass(frozen=True)
class RefereeConfig:
    """Referee hyperparameters; defaults are Table 1 except ``window`` and ``rvet_rel_tol`` (not given).

    :param c_m: C_M, tolerated consecutive RVET violations (fail on the (C_M + 1)-th).
    :param c_pi: C_π, consecutive episodes of "live worse than idle" before a switch.
    :param c_w: C_w, consecutive episodes of the clone condition before a clone.
    :param t_j: T_J (T_J1), switch when J_live > T_J · J_idle.
    :param t_ji: T_Ji (T_J2), clone when J_live < T_Ji · J_idle.
    :param t_w: T_w, clone when the idle policy's normalised update dw_a < T_w.
    :param rvet_low: RVET_l, lower RVET bound.
    :param rvet_high: RVET_u, upper RVET bound.
    :param window: episodes in the moving averages of eq. (15) (chosen: 5 = N_e).
    :param rvet_rel_tol: relative size of the smallest |ΔJ̄| whose sign RVET checks (chosen: 1e-2).
    :param trust_tol: the largest relative error ε of the twin's predictions of the live policy's real
        episodes with which switch and clone may judge on twin costs (mechanism 1b); None: no trust test
        (the paper).
    """

    c_m: int = 2
    c_pi: int = 5
    c_w: int = 5
    t_j: float = 1.0
    t_ji: float = 0.8
    t_w: float = 0.05
    rvet_low: float = 0.0
    rvet_high: float = 40.0
    window: int = 5
    rvet_rel_tol: float = 1e-2
    trust_tol: float | None = None

    @classmethod
    def of(
        cls, value: RefereeConfig | dict | None, defaults: Mapping[str, Any] | None = None, **fields: Any
    ) -> RefereeConfig:
        """The configuration an RT algorithm's ``referee`` argument means, with ``fields`` replaced.

        :param value: a configuration (taken whole), a dict of its fields (as a YAML file gives them; they
            replace those of ``defaults``), or None (``defaults`` on Table 1).
        :param defaults: the fields the env's settings give the referee (``GENERIC_SETTINGS["referee"]``), in
            place of Table 1's.
        :param fields: fields to replace (e.g. tuned thresholds).
        """
        if isinstance(value, RefereeConfig):
            base = value
        else:
            base = cls(**{**(defaults or {}), **(value or {})})
        return replace(base, **fields) if fields else base

    def __post_init__(self) -> None:
        for name in ("c_m", "c_pi", "c_w", "window"):
            value = getattr(self, name)
            minimum = 0 if name == "c_m" else 1
            if int(value) != value or value < minimum:
                raise ValueError(f"RefereeConfig.{name} must be an integer >= {minimum}, got {value!r}")
        for name in ("t_j", "t_ji", "t_w", "rvet_rel_tol"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"RefereeConfig.{name} must be a finite number > 0, got {value!r}")
        if not (
            math.isfinite(self.rvet_low) and math.isfinite(self.rvet_high) and self.rvet_low < self.rvet_high
        ):
            raise ValueError(
                f"RefereeConfig needs finite rvet_low < rvet_high, got {self.rvet_low!r} / {self.rvet_high!r}"
            )
        if self.trust_tol is not None and not (
            isinstance(self.trust_tol, (int, float))
            and not isinstance(self.trust_tol, bool)
            and math.isfinite(self.trust_tol)
            and self.trust_tol > 0
        ):
            raise ValueError(
                f"RefereeConfig.trust_tol must be None or a finite number > 0, got {self.trust_tol!r}"
            )


@dataclass(frozen=True)
class RefereeDecision:
    """What the referee decided for one episode (all of it is logged).

    :param live: policy type live for the next episode.
    :param switched: the live policy changed (mechanism 2 or an RVET-forced return to model-free).
    :param cloned_into: the policy type overwritten by a clone, or None.
    :param rvet: RVET of this episode, or None when it could not be computed (bootstrap, first episode).
    :param rvet_fail: RVET fail is active (model-free forced, model-based training paused).
    :param model_failure: the twin diverged or gave a non-finite cost this episode.
    :param reset_model_based: the model-based actor must be reset to the model-free weights (mechanism 0:
        its twin cost alone was non-finite).
    :param switch_count: consecutive episodes with the switch condition.
    :param clone_count: consecutive episodes with the clone condition.
    :param twin_error: ε of mechanism 1b over RVET's window, or None before the first pair.
    :param untrusted: the trust test (``trust_tol``) suspended switch and clone this episode.
    """

    live: str
    switched: bool
    cloned_into: str | None
    rvet: float | None
    rvet_fail: bool
    model_failure: bool
    reset_model_based: bool
    switch_count: int
    clone_count: int
    twin_error: float | None = None
    untrusted: bool = False


def scaled(threshold: float, cost: float) -> float:
    """T ⊙ J of the referee's ratio tests: T · J for J ≥ 0 (the paper's costs, bit for bit), (2 − T) · J for
    J < 0, i.e. J + (T − 1) · |J| whatever the sign (module docstring).

    :param threshold: T_J or T_Ji.
    :param cost: the idle policy's twin cost J_idle.
    """
    return threshold * cost if cost >= 0 else (2.0 - threshold) * cost


def twin_error(real_costs: Sequence[float], predicted_costs: Sequence[float]) -> float:
    """ε = Σ_k |J_k − J̌_k| / max(Σ_k |J̌_k|, 1e-12), the twin's relative error on paired episodes (mechanism 1b).

    :param real_costs: real costs J̌_k.
    :param predicted_costs: the twin's predictions J_k of the same episodes.
    """
    real, predicted = np.asarray(real_costs, dtype=float), np.asarray(predicted_costs, dtype=float)
    return float(np.abs(predicted - real).sum() / max(float(np.abs(real).sum()), 1e-12))


def rvet_ratio(delta_real: float, delta_virtual: float, scale: float, rel_tol: float) -> float:
    """RVET of eq. (15) with a guarded denominator (see the module docstring).

    :param delta_real: ΔJ̌̄, change of the moving average of the real cost.
    :param delta_virtual: ΔJ̄, change of the moving average of the twin cost.
    :param scale: magnitude of the twin cost averages, max(|J̄_i|, |J̄_{i−1}|).
    :param rel_tol: ``rvet_rel_tol``.
    """
    floor = rel_tol * max(scale, 1e-12)
    if abs(delta_virtual) >= floor:
        return float(delta_real / delta_virtual)
    return float(abs(delta_real) / floor)


class Referee:
    """State of the referee: counters and the RVET moving averages.

    :param config: the hyperparameters.
    """

    def __init__(self, config: RefereeConfig | None = None) -> None:
        self.config = config if config is not None else RefereeConfig()
        self.switch_count = 0
        self.clone_count = 0
        self.rvet_violations = 0
        self.rvet_fail = False
        self.real_costs: deque[float] = deque(maxlen=self.config.window)
        self.virtual_costs: deque[float] = deque(maxlen=self.config.window)
        self.previous_averages: tuple[float, float] | None = None

    def state_dict(self) -> dict:
        """Everything that defines the referee (for tests and inspection)."""
        return {
            "config": asdict(self.config),
            "switch_count": self.switch_count,
            "clone_count": self.clone_count,
            "rvet_violations": self.rvet_violations,
            "rvet_fail": self.rvet_fail,
            "real_costs": list(self.real_costs),
            "virtual_costs": list(self.virtual_costs),
            "previous_averages": self.previous_averages,
        }

    def step(
        self,
        live: str,
        real_cost: float | None,
        j_live: float,
        j_idle: float,
        dw_idle: float,
        twin_failed: bool = False,
        *,
        predicted_cost: float | None,
    ) -> RefereeDecision:
        """Run mechanisms 0–3 for one episode (Algorithm 1 step 7).

        :param live: policy type that was live during the episode.
        :param real_cost: J̌_a of the live policy's real episode; None for a bootstrap (GP-action) episode.
        :param j_live: twin cost of the live policy after this episode's updates.
        :param j_idle: twin cost of the idle policy after this episode's updates.
        :param dw_idle: normalised weight update ‖Δw_idle‖ / ‖w_idle‖ of the idle policy in this episode.
        :param twin_failed: the twin fit diverged this episode.
        :param predicted_cost: the twin's prediction J of the real episode (RVET's pair of ``real_cost``);
            None when there is none (a bootstrap episode), non-finite when the twin could not predict it (RVET
            is then skipped this episode; the trust test, if on, counts it as ε = ∞).
        """
        if live not in POLICY_TYPES:
            raise ValueError(f"live must be one of {POLICY_TYPES}, got {live!r}")
        if real_cost is not None and not math.isfinite(real_cost):
            raise ValueError(f"the real episode cost must be finite, got {real_cost!r}")
        cfg = self.config
        costs = {live: j_live, counterpart(live): j_idle}
        model_failure = twin_failed or not (math.isfinite(j_live) and math.isfinite(j_idle))
        reset_mb = math.isfinite(costs[MODEL_FREE]) and not math.isfinite(costs[MODEL_BASED])
        rvet = None if model_failure else self._update_rvet(real_cost, predicted_cost)
        if model_failure:
            self.rvet_fail = True
        elif rvet is not None:
            inside = cfg.rvet_low <= rvet <= cfg.rvet_high
            self.rvet_violations = 0 if inside else self.rvet_violations + 1
            if inside:
                self.rvet_fail = False
            elif self.rvet_violations > cfg.c_m:
                self.rvet_fail = True

        if self.rvet_fail:
            self.switch_count = self.clone_count = 0
            return self._decision(MODEL_FREE, live != MODEL_FREE, None, rvet, model_failure, reset_mb)

        error: float | None = None  # ε of mechanism 1b: ∞ for a real episode the twin could not predict
        if real_cost is not None and predicted_cost is not None and not math.isfinite(predicted_cost):
            error = math.inf
        elif self.real_costs:
            error = twin_error(self.real_costs, self.virtual_costs)
        if cfg.trust_tol is not None and error is not None and error > cfg.trust_tol:
            self.switch_count = self.clone_count = 0
            return self._decision(
                MODEL_FREE, live != MODEL_FREE, None, rvet, False, twin_error=error, untrusted=True
            )

        self.switch_count = self.switch_count + 1 if j_live > scaled(cfg.t_j, j_idle) else 0
        if self.switch_count >= cfg.c_pi:
            self.switch_count = self.clone_count = 0
            return self._decision(counterpart(live), True, None, rvet, False, twin_error=error)

        if not math.isfinite(dw_idle):
            raise ValueError(f"dw_idle must be finite, got {dw_idle!r}")
        self.clone_count = (
            self.clone_count + 1 if (dw_idle < cfg.t_w or j_live < scaled(cfg.t_ji, j_idle)) else 0
        )
        cloned_into = None
        if self.clone_count >= cfg.c_w:
            self.clone_count = 0
            cloned_into = live if j_idle < j_live else counterpart(live)  # from the lower twin cost
        return self._decision(live, False, cloned_into, rvet, False, twin_error=error)

    def _update_rvet(self, real_cost: float | None, predicted_cost: float | None) -> float | None:
        """Push the paired (real, predicted) costs and return eq. (15), or None if not computable yet."""
        if real_cost is None or predicted_cost is None or not math.isfinite(predicted_cost):
            return None
        self.real_costs.append(float(real_cost))
        self.virtual_costs.append(float(predicted_cost))
        averages = (float(np.mean(self.real_costs)), float(np.mean(self.virtual_costs)))
        previous, self.previous_averages = self.previous_averages, averages
        if previous is None:
            return None
        scale = max(abs(averages[1]), abs(previous[1]))
        return rvet_ratio(
            averages[0] - previous[0], averages[1] - previous[1], scale, self.config.rvet_rel_tol
        )

    def _decision(
        self,
        live: str,
        switched: bool,
        cloned_into: str | None,
        rvet: float | None,
        model_failure: bool,
        reset_model_based: bool = False,
        *,
        twin_error: float | None = None,
        untrusted: bool = False,
    ) -> RefereeDecision:
        """The decision of this episode with the current counters (arguments as in RefereeDecision)."""
        return RefereeDecision(
            live=live,
            switched=switched,
            cloned_into=cloned_into,
            rvet=rvet,
            rvet_fail=self.rvet_fail,
            model_failure=model_failure,
            reset_model_based=reset_model_based,
            switch_count=self.switch_count,
            clone_count=self.clone_count,
            twin_error=twin_error,
            untrusted=untrusted,
        )
