"""The paper's three scenarios (§5.2–5.4) as :class:`~sb3_twinning.experiments.case.Case` objects: studies of
methods on FWMAV-v0 recorded per episode, with the drone's end-of-training records (``docs/experiments.md``).

- ``case1`` (offline twin): RT from the offline-calibrated M3 twin vs the plain-DDPG baseline.
- ``case2`` (online twin from scratch): model-free (DDPG), model-based only, RT with the maximum-variance
  and with the minimum-error assimilation buffer, all from the near-zero M3 twin. Its ablation (run unless
  ``reproduce --no-side-studies``): model-based only without the GP bootstrap, and from a twin start 100×
  wider (:data:`WIDE_TWIN_INIT_SCALE`).
- Cases 1 and 2 also have two model-free baselines the paper does not have, SB3's TD3 and SAC
  (:data:`TD3_BASELINE`, :data:`SAC_BASELINE`): the DDPG baseline's bootstrap and update schedule, SB3's
  defaults otherwise; and a side study (run unless ``reproduce --no-side-studies``) of the DDPG baseline
  and the RT methods with the DDPG settings tuned on FWMAV-v0 (:data:`TUNED_SETTINGS`, docs/tuning.md), and
  one of RT (and model-based only) with the generic model-based update (:data:`GENERIC_UPDATE`).
- ``case3`` (biased drone): RT on a drone with mass +33 % or centre of pressure +3 mm, starting from the
  M3 twin calibrated offline on the *unbiased* drone (the same twin as case 1); as a reference for what
  the heavier drone can reach, RT with a twin calibrated offline on the biased drone itself.
"""

from __future__ import annotations

import dataclasses
import inspect
from typing import Any

import gymnasium as gym
import numpy as np

import sb3_twinning  # noqa: F401  (registers FWMAV-v0)
from sb3_twinning.algorithms import RT_SEARCH_SPACE
from sb3_twinning.common.defaults import GENERIC_MODEL_BASED, N_BOOTSTRAP
from sb3_twinning.envs.fwmav.config import DEG, FWMAVConfig
from sb3_twinning.experiments.case import Case, SideStudy
from sb3_twinning.experiments.protocols import EpisodeRecords, FinalRecord
from sb3_twinning.experiments.report import (
    OWN_TUNED_EPISODE_90,
    biased_drone_claims,
    generic_update_check,
    offline_twin_claims,
    online_twin_ablation,
    online_twin_claims,
    own_tuned_check,
    tuned_settings_check,
)
from sb3_twinning.experiments.study import Budget, HyperparamsFile, Method, Study, StudyJobs
from sb3_twinning.hyperparams.reader import DDPG_SETTINGS
from sb3_twinning.twins.polynomial import PolynomialTwin

#: The drone every method of the paper flies.
ENV_ID = "FWMAV-v0"


def physics_notes(case: Case) -> list[str]:
    """Findings about a case that explain its results: the accuracy of the nominal drone's offline twin
    when a method starts from it, and for biased drones whether the actions can trim the bias in pitch at
    all (:func:`~sb3_twinning.envs.fwmav.analysis.pitch_authority`) and with which A_off (eq. 4;
    :func:`~sb3_twinning.envs.fwmav.analysis.pitch_trim_offset`).

    :param case: the case.
    :return: Markdown bullet lines.
    """
    from sb3_twinning.envs.fwmav.analysis import cop_moment_at_hover, pitch_authority, pitch_trim_offset

    lines = []
    if any(m.hyperparams.get("twin_start") == NOMINAL_OFFLINE for m in case.methods.values()):
        acc = offline_twin_accuracy()
        lines.append(
            "- Offline M3 twin of the nominal drone (twin_start='offline_nominal') on 80 fresh GP trajectories "
            f"of the nominal drone: ρ x/z/θ = {acc['rho_x']:.4f} / {acc['rho_z']:.4f} / {acc['rho_theta']:.4f}, "
            f"test error {acc['test_error']:.3f}."
        )
    for method, spec in case.methods.items():
        if spec.env_kwargs.get("cop_shift") or spec.env_kwargs.get("cop_shift_body"):
            cfg = FWMAVConfig().replace(**spec.env_kwargs)
            authority, bias = pitch_authority(cfg), cop_moment_at_hover(cfg)
            shift = ", ".join(
                f"{1000 * value:.0f} mm {axis}"
                for value, axis in (
                    (cfg.cop_shift, "along the chord normal"),
                    (cfg.cop_shift_body, "along x_b"),
                )
                if value
            )
            try:
                offset = pitch_trim_offset(cfg) / DEG
                trim = f"can trim it within the action bounds, at θ = 0 with A_off = {offset:.3f}°"
            except ValueError:
                trim = "cannot trim it within the action bounds (A_off ≤ 0.5° moves the stroke by ≤ 0.4 mm)"
            lines.append(
                f"- {method}: the actions' largest cycle-mean pitch moment is {authority:.2e} N m, the "
                f"centre-of-pressure shift ({shift}) gives {bias:.2e} N m at hover: the policy {trim}."
            )
    return lines


#: The twin start of an RT method on a biased drone that knows only the nominal one (case 1's twin).
NOMINAL_OFFLINE = "offline_nominal"


def rt(**hyperparams: Any) -> Method:
    """An RTDDPG method on FWMAV-v0 from the N_e GP bootstrap episodes (``env_kwargs`` by keyword).

    :param hyperparams: RTDDPG arguments (``twin_start``, ``mode``, ``assimilation_strategy``, ...), and
        ``env_kwargs``, ``bootstrap_episodes``, ``description`` of the method.
    """
    method = {
        k: hyperparams.pop(k) for k in ("env_kwargs", "bootstrap_episodes", "description") if k in hyperparams
    }
    method.setdefault("bootstrap_episodes", N_BOOTSTRAP)
    return Method("rtddpg", ENV_ID, hyperparams=hyperparams, **method)


def baseline(algorithm: str, description: str = "") -> Method:
    """A plain SB3 algorithm on FWMAV-v0 from the same N_e GP bootstrap episodes as RT, with the paper's
    update schedule (:func:`~sb3_twinning.common.baseline.make_baseline`).

    :param algorithm: ``"ddpg"`` (the paper's, with RT's DDPG settings), ``"td3"`` or ``"sac"``.
    :param description: for the report's notes.
    """
    return Method(algorithm, ENV_ID, bootstrap_episodes=N_BOOTSTRAP, description=description)


#: SB3's TD3 as a model-free baseline (not in the paper; cases 1 and 2).
TD3_BASELINE = baseline(
    "td3",
    description=f"SB3's TD3 (not in the paper) from the same {N_BOOTSTRAP} GP bootstrap episodes as DDPG, with "
    "30 gradient steps after every episode and DDPG's exploration noise N(0, 0.1²) on the scaled action; SB3's "
    "defaults otherwise: MLP actor and two critics of 400 × 300 ReLU units, learning rate 1e-3, mini-batch 256, "
    "replay buffer 10⁶, τ = 0.005, γ = 0.99, policy delay 2, target noise 0.2 clipped at 0.5.",
)
#: SB3's SAC as a model-free baseline (not in the paper; cases 1 and 2).
SAC_BASELINE = baseline(
    "sac",
    description=f"SB3's SAC (not in the paper) from the same {N_BOOTSTRAP} GP bootstrap episodes as DDPG, with "
    "30 gradient steps after every episode; SB3's defaults otherwise: squashed-Gaussian MLP actor and two "
    "critics of 256 × 256 ReLU units, learning rate 3e-4, mini-batch 256, replay buffer 10⁶, τ = 0.005, "
    "γ = 0.99, entropy coefficient tuned automatically (target −3), no action noise.",
)

#: σ of the default twin's seeded near-zero start w_p ~ N(0, σ²) (``PolynomialTwin``'s ``init_scale``).
NEAR_ZERO_TWIN_SCALE: float = inspect.signature(PolynomialTwin.__init__).parameters["init_scale"].default
#: σ of case 2's ablation with a worse twin start: 100 × the near-zero σ, i.e. 0.1, a quarter of the RMS
#: (0.40) of the offline-calibrated M3 weights. 10× fits like the default within a few episodes; from
#: 100× every open-loop replay of the GP trajectories diverges at first and J_p stays several times the
#: default's after the bootstrap's assimilation (docs/experiments.md, "Case-2 ablation").
WIDE_TWIN_INIT_SCALE = 100 * NEAR_ZERO_TWIN_SCALE

#: The shipped hyperparameter file of the DDPG settings tuned on FWMAV-v0 (rl-zoo3's Optuna integration,
#: ``python -m sb3_twinning.zoo train --algo ddpg_bootstrap -optimize``; the study and its budget are in
#: the file and in docs/tuning.md).
TUNED_SETTINGS = HyperparamsFile("ddpg_tuned", keys=DDPG_SETTINGS)
TUNED_DESCRIPTION = (
    f"with the DDPG settings tuned on FWMAV-v0 ({TUNED_SETTINGS.name}.yml: learning rate, mini-batch, tau, gamma, "
    "gradient steps per episode, exploration noise) instead of the paper's defaults; everything else as"
)


def tuned(method: Method, name: str) -> Method:
    """``method`` with the tuned DDPG settings (:data:`TUNED_SETTINGS`), which replace the DDPG baseline's or
    RT's model-free branch's.

    :param method: a DDPG baseline or an RT method.
    :param name: the method's name, for the description.
    """
    if method.algorithm not in ("ddpg", "rtddpg"):
        raise ValueError(
            f"the tuned settings are DDPG's: algorithm 'ddpg' or 'rtddpg', got {method.algorithm!r}"
        )
    return dataclasses.replace(
        method, hyperparams_file=TUNED_SETTINGS, description=f"{TUNED_DESCRIPTION} {name}."
    )


def tuned_study(pairs: dict[str, str]) -> SideStudy:
    """The side study of cases 1 and 2: the DDPG baseline and the RT methods with tuned DDPG settings.

    :param pairs: tuned method → the case's method it retunes (the baseline first).
    """
    return SideStudy(
        methods=tuple(pairs),
        compared=tuple(pairs.values()),
        question="The paper's DDPG settings (learning rate, mini-batch, τ, noise) were chosen, not tuned, and "
        "the DDPG baseline ends far below RT. With the settings tuned for the DDPG baseline on FWMAV-v0, "
        "for the baseline and RT's model-free branch alike: does each method gain, and does the gap between "
        "RT and the DDPG baseline shrink?",
        check=tuned_settings_check,
        figures=("rewards",),
        title="tuned DDPG settings",
        folder="tuned",
    )


#: The shipped hyperparameter file of RT's own settings tuned on FWMAV-v0 (the study ``rtddpg-fwmav``, its
#: trial picked by re-validation; docs/tuning.md): the DDPG settings of the model-free branch and RT's own
#: (:data:`~sb3_twinning.algorithms.RT_SEARCH_SPACE`: the model-based options, n_G, n_mb, the twin's rates, the
#: referee's thresholds), nothing else of the file (the twin start and the buffer rule stay the case's).
RT_TUNED_SETTINGS = HyperparamsFile("rtddpg_tuned", keys=(*DDPG_SETTINGS, *RT_SEARCH_SPACE))
#: The twin fit's settings among RT's tuned ones: n_G and the fit's ADAM rate (eq. 5's optimiser).
TWIN_FIT_SETTINGS: tuple[str, ...] = ("n_twin_iterations", "twin_lr")
#: :data:`RT_TUNED_SETTINGS` but the twin fit's (n_G = 50 and the rate 0.02 stay the paper's). The study tuned
#: them on case 1, whose twin starts calibrated offline: it never saw a twin fitted online from a near-zero
#: start, as case 2's is (trial 16's rate is 1.3e-3, 15 × below the paper's).
RT_TUNED_SETTINGS_PAPER_TWIN_FIT = HyperparamsFile(
    "rtddpg_tuned", keys=tuple(k for k in RT_TUNED_SETTINGS.keys or () if k not in TWIN_FIT_SETTINGS)
)


def own_tuned(method: Method, name: str, settings: HyperparamsFile = RT_TUNED_SETTINGS) -> Method:
    """``method`` (an RT method) with RT's own tuned settings (:data:`RT_TUNED_SETTINGS`).

    :param method: an RTDDPG method.
    :param name: the method's name, for the description.
    :param settings: the tuned file and which of its settings to take
        (:data:`RT_TUNED_SETTINGS_PAPER_TWIN_FIT`: all but the twin fit's).
    """
    if method.algorithm != "rtddpg":
        raise ValueError(f"RT's tuned settings are RTDDPG's, got algorithm {method.algorithm!r}")
    kept = [key for key in RT_TUNED_SETTINGS.keys or () if key not in (settings.keys or ())]
    return dataclasses.replace(
        method,
        hyperparams_file=settings,
        description=f"with RT's own settings tuned on FWMAV-v0 ({settings.name}.yml: the DDPG settings "
        f"of its model-free branch, the model-based options, n_G, n_mb, the twin's ADAM rates and the referee's "
        f"thresholds) instead of the paper's"
        + (f", but for {', '.join(kept)}, which stay the paper's" if kept else "")
        + f"; everything else as {name}.",
    )


def own_tuned_study(pairs: dict[str, str], baselines: tuple[str, str], question: str = "") -> SideStudy:
    """The side study of cases 1 and 2: RT with its own tuned settings against the DDPG baseline with its
    own (the tuned-DDPG study's), the paper-settings rows beside them.

    :param pairs: RT method with its tuned settings → the case's RT method it retunes.
    :param baselines: the case's DDPG baseline and the same with the tuned DDPG settings.
    :param question: the case's own question after the common one (e.g. about a variant of the settings).
    """
    return SideStudy(
        methods=tuple(pairs),
        compared=(*pairs.values(), *baselines),
        question="Each side tuned by the same engine, protocol and budget (26 finished Optuna trials, the top 3 "
        "re-validated on 5 unseen seeds; docs/tuning.md): does RT with its own tuned settings end at or above "
        f"the DDPG baseline with its own, while keeping its 90 % point by episode {OWN_TUNED_EPISODE_90}?"
        + (f" {question}" if question else ""),
        check=own_tuned_check,
        figures=("rewards",),
        title="RT and DDPG each with its own tuned settings",
        folder="own_tuned",
    )


#: The generic model-based update (the generic defaults' ``model_based``, the winner of ``docs/any-env.md``'s
#: ablation: replay-buffer starts, the critic's terminal value, the guard, held-out referee starts) on the drone.
GENERIC_UPDATE: dict[str, Any] = dict(GENERIC_MODEL_BASED)
#: The same for model-based only, which trains no critic: without the terminal value.
GENERIC_UPDATE_NO_CRITIC: dict[str, Any] = {**GENERIC_MODEL_BASED, "terminal_value": False}


def generic_update_study(pairs: dict[str, str]) -> SideStudy:
    """The side study of cases 1 and 2: RT (and model-based only) with the generic model-based update.

    :param pairs: method with the generic update → the case's method with the paper's.
    """
    return SideStudy(
        methods=tuple(pairs),
        compared=tuple(pairs.values()),
        question="The generic model-based update (replay-buffer start states, the model-free critic's terminal "
        "value, the guard, the referee's costs from held-out states) is what made RT sample-efficient on "
        "Pendulum-v1 (docs/any-env.md). Does it help on the drone, where the paper's update from the twin's "
        "own start already works?",
        check=generic_update_check,
        figures=("rewards",),
        title="generic model-based update",
        folder="generic_update",
    )


def offline_twin_accuracy(n_trajectories: int = 80, seed: int = 1) -> dict[str, float]:
    """Pearson ρ (x, z, θ) and test error of the nominal drone's offline M3 twin on fresh open-loop GP
    trajectories (§5.1 metrics).

    :param n_trajectories: test trajectories.
    :param seed: database seed (the calibration used seed 0).
    """
    from sb3_twinning.envs.fwmav.database import generate_database
    from sb3_twinning.envs.fwmav.default_twin import nominal_offline_twin
    from sb3_twinning.envs.fwmav.twin_io import twin_from_dict
    from sb3_twinning.experiments.model_selection import metrics

    twin = twin_from_dict(nominal_offline_twin())
    data = generate_database(n_trajectories, seed=seed)
    predictions, ok = twin.replay(data)
    return metrics(predictions, ok, data, twin.dt)


def evaluation_flight(model: Any, method: Method) -> dict[str, np.ndarray]:
    """Fly the final live policy once (deterministic) and record the within-cycle trajectory (Fig. 7).

    :param model: a trained model with ``predict``.
    :param method: its method (the drone's biases).
    """
    env = gym.make(ENV_ID, record_trajectory=True, **method.env_kwargs)
    obs, info = env.reset(seed=0)
    times, states, cycle, actions = [np.zeros(1)], [info["state"][None]], [info["state"]], []
    done = False
    while not done:
        action, _ = model.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        times.append(info["trajectory_time"][1:])
        states.append(info["trajectory"][1:])
        cycle.append(info["state"])
        actions.append(info["action"])
        done = terminated or truncated
    return {
        "flight_time": np.concatenate(times),
        "flight_state": np.concatenate(states),
        "flight_cycle_state": np.array(cycle),
        "flight_actions": np.array(actions),
    }


def buffer_arrays(model: Any, method: Method) -> dict[str, np.ndarray]:
    """Real trajectories of the final assimilation buffer and the twin's open-loop replay of them (Fig. 9).

    Replays that diverge in the twin are NaN (never an exception: the seed's records must be kept).

    :param model: a trained RTDDPG.
    :param method: its method (unused).
    """
    if len(model.assimilation_buffer) == 0:
        return {}
    data = model.assimilation_buffer.trajectories()
    virtual, ok = model.twin.replay(data)
    virtual = np.where(ok[:, None, None], virtual, np.nan)
    return {"buffer_real": data.states, "buffer_virtual": virtual}


#: End-of-training records (:data:`~sb3_twinning.experiments.records.FINAL_FIELDS`) of every method: the
#: evaluation flight; of the twinned methods in addition: the assimilation buffer (never empty, it holds
#: the bootstrap episodes).
FLIGHT = FinalRecord(
    ("flight_time", "flight_state", "flight_cycle_state", "flight_actions"), evaluation_flight
)
BUFFER = FinalRecord(("buffer_real", "buffer_virtual"), buffer_arrays, rt_only=True)
#: The paper's protocol: per-episode records of one run, then the flight and the buffer.
PAPER_PROTOCOL = EpisodeRecords(final=(FLIGHT, BUFFER))
#: The paper's budget: N_ep = 250 episodes.
PAPER_BUDGET = Budget(250, "episodes")


def case_study(name: str, methods: dict[str, Method]) -> Study:
    """A case's study: its methods on FWMAV-v0, the paper's protocol and budget.

    :param name: the case's name.
    :param methods: method name → method.
    """
    return Study(name, methods, PAPER_PROTOCOL, PAPER_BUDGET)


#: The paper's scenarios by name, in report order.
CASES: dict[str, Case] = {
    case.name: case
    for case in (
        Case(
            case_study(
                "case1",
                {
                    "rt": rt(twin_start=NOMINAL_OFFLINE),
                    "ddpg": baseline("ddpg"),
                    "td3": TD3_BASELINE,
                    "sac": SAC_BASELINE,
                    "ddpg_tuned": tuned(baseline("ddpg"), "ddpg"),
                    "rt_tuned": tuned(rt(twin_start=NOMINAL_OFFLINE), "rt"),
                    "rt_generic_update": rt(twin_start=NOMINAL_OFFLINE, model_based=GENERIC_UPDATE),
                    "rt_own_tuned": own_tuned(rt(twin_start=NOMINAL_OFFLINE), "rt"),
                },
            ),
            paper="RT converges within a few tens of episodes with negligible variance; switch to model-based "
            "after C_π episodes, first MB→MF clone near episode 9; DDPG converges slower, lower and wider.",
            claim_check=offline_twin_claims,
            note_writer=physics_notes,
            reward_figure="6a",
            figures=("rewards", "referee", "twin_rewards", "flight"),
            baseline="ddpg",
            rt_methods=("rt",),
            reference_method="rt",
            extra_baselines=("td3", "sac"),
            studies=(
                tuned_study({"ddpg_tuned": "ddpg", "rt_tuned": "rt"}),
                generic_update_study({"rt_generic_update": "rt"}),
                own_tuned_study({"rt_own_tuned": "rt"}, ("ddpg", "ddpg_tuned")),
            ),
        ),
        Case(
            case_study(
                "case2",
                {
                    "model_free": baseline("ddpg"),
                    "model_based": rt(mode="model_based"),
                    "rt_max_variance": rt(assimilation_strategy="max_variance"),
                    "rt_min_error": rt(assimilation_strategy="min_error"),
                    "td3": TD3_BASELINE,
                    "sac": SAC_BASELINE,
                    "model_based_no_bootstrap": rt(
                        mode="model_based",
                        bootstrap_episodes=0,
                        description="RTDDPG mode='model_based' with n_bootstrap_episodes=0: no GP bootstrap; it "
                        "flies its own (noised) model-based policy from episode 1, and its assimilation buffer "
                        "holds its own episodes.",
                    ),
                    "model_based_wide_twin": rt(
                        mode="model_based",
                        twin_kwargs={"init_scale": WIDE_TWIN_INIT_SCALE},
                        description=f"RTDDPG mode='model_based' from the M3 twin start w_p ~ N(0, {WIDE_TWIN_INIT_SCALE:g}²), "
                        f"100 × the near-zero σ = {NEAR_ZERO_TWIN_SCALE:g} (the same seeded draw, scaled), with the "
                        f"{N_BOOTSTRAP} GP bootstrap episodes.",
                    ),
                    "model_free_tuned": tuned(baseline("ddpg"), "model_free"),
                    "rt_max_variance_tuned": tuned(
                        rt(assimilation_strategy="max_variance"), "rt_max_variance"
                    ),
                    "rt_min_error_tuned": tuned(rt(assimilation_strategy="min_error"), "rt_min_error"),
                    "model_based_generic_update": rt(
                        mode="model_based", model_based=GENERIC_UPDATE_NO_CRITIC
                    ),
                    "rt_max_variance_generic_update": rt(
                        assimilation_strategy="max_variance", model_based=GENERIC_UPDATE
                    ),
                    "rt_max_variance_own_tuned": own_tuned(
                        rt(assimilation_strategy="max_variance"), "rt_max_variance"
                    ),
                    "rt_max_variance_own_tuned_paper_twin_fit": own_tuned(
                        rt(assimilation_strategy="max_variance"),
                        "rt_max_variance",
                        RT_TUNED_SETTINGS_PAPER_TWIN_FIT,
                    ),
                },
            ),
            paper="Model-based alone is worst; model-free beats it; both RT variants beat both and overtake "
            "model-free near episode 30; J_p falls by ~3 orders of magnitude in the first 50 episodes.",
            claim_check=online_twin_claims,
            note_writer=physics_notes,
            reward_figure="8a",
            figures=("rewards", "referee", "twin_rewards", "assimilation", "q_value", "buffer", "flight"),
            baseline="model_free",
            model_based="model_based",
            rt_methods=("rt_max_variance", "rt_min_error"),
            extra_baselines=("td3", "sac"),
            studies=(
                SideStudy(
                    title="ablation",
                    folder="ablation",
                    methods=("model_based_no_bootstrap", "model_based_wide_twin"),
                    compared=("model_free", "model_based"),
                    question="Model-based only ends above model-free here, against the paper. Hypothesis: the "
                    f"{N_BOOTSTRAP} GP bootstrap episodes (n_G = 50 assimilation iterations after each) already make "
                    "the near-zero M3 twin accurate, so the model-based branch never faces the paper's poor "
                    "initial model. If so, model-based only without the bootstrap (model_based_no_bootstrap) "
                    "or from a much worse twin (model_based_wide_twin) falls behind model-free (the paper's order) "
                    "on the final reward, and on the mean reward where both fly the same bootstrap episodes.",
                    check=online_twin_ablation,
                    figures=("rewards", "assimilation"),
                ),
                tuned_study(
                    {
                        "model_free_tuned": "model_free",
                        "rt_max_variance_tuned": "rt_max_variance",
                        "rt_min_error_tuned": "rt_min_error",
                    }
                ),
                generic_update_study(
                    {
                        "model_based_generic_update": "model_based",
                        "rt_max_variance_generic_update": "rt_max_variance",
                    }
                ),
                own_tuned_study(
                    {
                        "rt_max_variance_own_tuned": "rt_max_variance",
                        "rt_max_variance_own_tuned_paper_twin_fit": "rt_max_variance",
                    },
                    ("model_free", "model_free_tuned"),
                    question="The settings were tuned on case 1, whose twin starts calibrated offline; here the twin "
                    "is fitted online from a near-zero start. rt_max_variance_own_tuned_paper_twin_fit keeps the "
                    "twin fit's n_G and ADAM rate at the paper's (50, 0.02; the tuned ones 29 and 1.3e-3): is "
                    "it the tuned twin fit that holds tuned RT back in case 2?",
                ),
            ),
        ),
        Case(
            case_study(
                "case3",
                {
                    "rt_mass_bias": rt(twin_start=NOMINAL_OFFLINE, env_kwargs={"mass_scale": 1.33}),
                    "rt_cop_bias": rt(twin_start=NOMINAL_OFFLINE, env_kwargs={"cop_shift": 0.003}),
                    "rt_mass_bias_matched_twin": rt(twin_start="offline", env_kwargs={"mass_scale": 1.33}),
                },
            ),
            paper="RT recovers from the biased twin and converges with low variance; the drone climbs to "
            "z ≈ 1 m with θ ≈ 0.",
            claim_check=biased_drone_claims,
            note_writer=physics_notes,
            reward_figure="11a",
            figures=("rewards", "referee", "twin_rewards", "flight", "paths"),
            rt_methods=("rt_mass_bias", "rt_cop_bias"),
            matched_twins={"rt_mass_bias": "rt_mass_bias_matched_twin"},
        ),
    )
}

#: The runner's job function and result check of the paper's cases.
PAPER_JOBS = StudyJobs({name: case.study for name, case in CASES.items()})
