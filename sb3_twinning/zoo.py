"""rl-zoo3 entry point with ``rtddpg``, ``rttd3`` and ``ddpg_bootstrap`` registered:
``python -m sb3_twinning.zoo {train,enjoy} ...``.

Examples::

    python -m sb3_twinning.zoo train --algo rtddpg --env FWMAV-v0 -conf hyperparams/rtddpg.yml
    python -m sb3_twinning.zoo train --algo ddpg --env FWMAV-v0 -conf hyperparams/ddpg.yml
    python -m sb3_twinning.zoo enjoy --algo rtddpg --env FWMAV-v0 -f logs/ --no-render
    python -m sb3_twinning.zoo train --algo rtddpg --env FWMAV-v0 -optimize --n-trials 50 \\
        --storage sqlite:///tune.db --study-name rtddpg-fwmav --no-optim-plots
    python -m sb3_twinning.zoo train --algo ddpg_bootstrap --env FWMAV-v0 -optimize --n-trials 40 \\
        --storage sqlite:///tune.db --study-name ddpg-fwmav --no-optim-plots

All other arguments are rl-zoo3's own (``python -m sb3_twinning.zoo train --help`` lists them).
``--gym-packages sb3_twinning`` is added so the zoo's subprocesses can make ``FWMAV-v0``. ``ddpg_bootstrap``
is the paper's DDPG baseline (:class:`~sb3_twinning.common.baseline.BootstrappedDDPG`: plain DDPG that starts
from the N_e GP bootstrap episodes, as RT does; rl-zoo3's own ``ddpg`` starts from nothing). The shipped
hyperparameter files are ``sb3_twinning/hyperparams/*.yml`` (``hyperparams/`` in a checkout); ``train
--algo rtddpg`` (or ``rttd3``, ``ddpg_bootstrap``) without ``-conf`` uses the shipped one. Needs the optional
extra ``pip install 'sb3-twinning[zoo]'``.

Hyperparameter tuning (``-optimize``, rl-zoo3's Optuna integration; ``docs/tuning.md``): rl-zoo3 samples
with :func:`sample_rtddpg_params` / :func:`sample_rttd3_params` (DDPG's or TD3's settings next to RT's own)
and builds :class:`TunableRTDDPG` / :class:`TunableRTTD3`, which take three kinds of keys besides RTDDPG's
and RTTD3's arguments (also in a YAML file or ``--hyperparams``): ``twin_lr`` and ``twin_policy_lr``, the
twin's ADAM rates of the fit (n_G loop) and of the model-based policy (n_mb loop), set on whichever twin
the model uses (the drone's own twin has no constructor argument for them); and ``referee_<field>``, one
field of :class:`~sb3_twinning.common.referee.RefereeConfig` that replaces that field of ``referee`` and
keeps the others. ``ddpg_bootstrap`` is tuned with :func:`sample_ddpg_bootstrap_params` (DDPG's settings of
:data:`DDPG_SEARCH_SPACE` only: the comparison's network stays the paper's).
"""

from __future__ import annotations

import math
import sys
from typing import Any, ClassVar

import numpy as np

from sb3_twinning import RTDDPG, RTTD3
from sb3_twinning.common.baseline import BootstrappedDDPG
from sb3_twinning.common.referee import RefereeConfig

COMMANDS = ("train", "enjoy")
USAGE = f"usage: python -m sb3_twinning.zoo {{{','.join(COMMANDS)}}} [rl-zoo3 arguments]"
MISSING = "rl-zoo3 is an optional extra: pip install 'sb3-twinning[zoo]'"
#: The RT algorithms this module adds to rl-zoo3.
RT_ALGOS = ("rtddpg", "rttd3")
#: The paper's DDPG baseline (GP bootstrap episodes included) as an rl-zoo3 algorithm.
BASELINE_ALGO = "ddpg_bootstrap"
#: Every algorithm this module adds; each has a shipped hyperparameter file, ``train``'s default ``-conf``.
SHIPPED_ALGOS = (*RT_ALGOS, BASELINE_ALGO)

#: Keys of the tunable algorithms that set the twin's ADAM rates (``twin.lr``, ``twin.policy_lr``).
TWIN_RATES = {"twin_lr": "lr", "twin_policy_lr": "policy_lr"}
#: Prefix of the tunable algorithms' keys that replace one field of the referee configuration.
REFEREE_PREFIX = "referee_"

# -- the search space ---------------------------------------------------------------------------------
#: Optuna parameter -> (low, high, log) of DDPG's settings, in every sampler (the DDPG baseline's and both
#: RT samplers). They keep rl-zoo3's names (``one_minus_gamma``, ``batch_size_pow``, ...; its
#: ``train_freq`` is not sampled: the paper trains once per episode). Each range contains the shipped value.
DDPG_SEARCH_SPACE: dict[str, tuple[float, float, bool]] = {
    "one_minus_gamma": (1e-3, 0.1, True),  # gamma in [0.9, 0.999]; 0.99 shipped
    "learning_rate": (1e-4, 1e-2, True),  # actor and critic; 1e-3
    "batch_size_pow": (5, 9, False),  # 32 ... 512; 128
    "tau": (1e-3, 0.1, True),  # 0.01
    "gradient_steps": (1, 100, True),  # n_a = n_q per episode; 30
    "noise_std": (0.0, 0.5, False),  # on the scaled action; 0.1 (0: no exploration noise)
}
#: Optuna parameter -> (low, high, log) of both RT samplers: DDPG's and RT's own, keys of
#: :class:`TunableRTDDPG`.
SEARCH_SPACE: dict[str, tuple[float, float, bool]] = {
    **DDPG_SEARCH_SPACE,
    "n_twin_iterations": (5, 100, True),  # n_G; 50
    "n_mb_iterations": (5, 100, True),  # n_mb; 30
    "twin_lr": (1e-3, 0.1, True),  # the twins' default 0.02
    "twin_policy_lr": (1e-3, 0.1, True),  # 0.02
    "referee_t_j": (1.0, 1.5, False),  # T_J, switch when J_live > T_J J_idle; 1.0
    "referee_t_ji": (0.5, 0.95, False),  # T_Ji, clone when J_live < T_Ji J_idle; 0.8 (below T_J: never both)
    "referee_t_w": (5e-3, 0.5, True),  # T_w; 0.05
}
#: TD3's additions (:func:`sample_rttd3_params`); the target noise clip stays at the configured value.
TD3_SEARCH_SPACE: dict[str, tuple[float, float, bool]] = {
    "policy_delay": (1, 4, False),  # 2
    "target_policy_noise": (0.0, 0.5, False),  # 0.2
}
#: Parameters sampled as integers.
INT_PARAMS = frozenset(
    {"batch_size_pow", "gradient_steps", "n_twin_iterations", "n_mb_iterations", "policy_delay"}
)
#: Choices of the exploration noise (a standard deviation of 0 is "no noise").
NOISE_TYPES = ("normal", "ornstein-uhlenbeck")


def _suggest(trial: Any, space: dict[str, tuple[float, float, bool]]) -> dict[str, Any]:
    params: dict[str, Any] = {}
    for name, (low, high, log) in space.items():
        if name in INT_PARAMS:
            params[name] = trial.suggest_int(name, int(low), int(high), log=log)
        else:
            params[name] = trial.suggest_float(name, low, high, log=log)
    return params


def convert_rt_params(params: dict[str, Any]) -> dict[str, Any]:
    """Optuna parameters of an RT or DDPG-baseline trial -> hyperparameters as a YAML file would hold them.

    rl-zoo3's ``HYPERPARAMS_CONVERTER`` entry (``--storage ... --study-name ... --trial-id N`` retrains with
    trial N's values): ``gamma = 1 - one_minus_gamma``, ``batch_size = 2 ** batch_size_pow``, everything
    else unchanged (``noise_type``/``noise_std`` are the YAML keys rl-zoo3 turns into the action noise).

    :param params: ``trial.params`` of a trial of :func:`sample_rtddpg_params`, :func:`sample_rttd3_params` or
        :func:`sample_ddpg_bootstrap_params`.
    """
    hyperparams = dict(params)
    hyperparams["gamma"] = 1.0 - hyperparams.pop("one_minus_gamma")
    hyperparams["batch_size"] = 2 ** int(hyperparams.pop("batch_size_pow"))
    return hyperparams


def _sample(
    trial: Any, n_actions: int, n_envs: int, space: dict[str, tuple[float, float, bool]]
) -> dict[str, Any]:
    from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

    if n_envs != 1:
        raise ValueError(
            f"RT and its baseline train on one environment (whole real episodes): set n_envs: 1, got {n_envs}"
        )
    params = {
        "noise_type": trial.suggest_categorical("noise_type", list(NOISE_TYPES)),
        **_suggest(trial, space),
    }
    hyperparams = convert_rt_params(params)
    trial.set_user_attr("gamma", hyperparams["gamma"])
    trial.set_user_attr("batch_size", hyperparams["batch_size"])
    noise = {"normal": NormalActionNoise, "ornstein-uhlenbeck": OrnsteinUhlenbeckActionNoise}[
        hyperparams.pop("noise_type")
    ]
    std = hyperparams.pop("noise_std")
    hyperparams["action_noise"] = noise(mean=np.zeros(n_actions), sigma=std * np.ones(n_actions))
    return hyperparams


def sample_rtddpg_params(trial: Any, n_actions: int, n_envs: int, additional_args: dict) -> dict[str, Any]:
    """rl-zoo3 sampler of RTDDPG: DDPG's hyperparameters and RT's (:data:`SEARCH_SPACE`).

    DDPG: gamma, learning rate, mini-batch, tau, exploration noise (type and σ) as rl-zoo3's
    ``sample_ddpg_params`` does, but ``train_freq`` stays one episode and ``gradient_steps`` (n_a = n_q per
    episode) is sampled instead, and the network (``policy_kwargs``: the eq. 6 actor the twin optimises, the
    critic(s)) stays as configured. RT: n_G, n_mb, the twin's two ADAM rates and the referee thresholds
    T_J, T_Ji, T_w (other referee fields, the bootstrap and the twin start stay as configured).

    :param trial: the Optuna trial.
    :param n_actions: action dimension (for the noise).
    :param n_envs: training environments; RT needs 1.
    :param additional_args: rl-zoo3's (HER settings); unused, RT has no goal-conditioned variant.
    :return: keyword arguments of :class:`TunableRTDDPG` (they override the configured ones).
    """
    return _sample(trial, n_actions, n_envs, SEARCH_SPACE)


def sample_ddpg_bootstrap_params(
    trial: Any, n_actions: int, n_envs: int, additional_args: dict
) -> dict[str, Any]:
    """rl-zoo3 sampler of the DDPG baseline (``ddpg_bootstrap``): DDPG's settings of
    :data:`DDPG_SEARCH_SPACE` (gamma, learning rate, mini-batch, tau, gradient steps per episode,
    exploration noise type and σ), as :func:`sample_rtddpg_params` samples them; the network stays the
    configured one (the paper's eq. 6 actor, which RT's model-free branch shares).

    :param trial: the Optuna trial.
    :param n_actions: action dimension (for the noise).
    :param n_envs: training environments; must be 1.
    :param additional_args: rl-zoo3's (HER settings); unused.
    :return: keyword arguments of :class:`~sb3_twinning.common.baseline.BootstrappedDDPG`.
    """
    return _sample(trial, n_actions, n_envs, DDPG_SEARCH_SPACE)


def sample_rttd3_params(trial: Any, n_actions: int, n_envs: int, additional_args: dict) -> dict[str, Any]:
    """rl-zoo3 sampler of RTTD3: :func:`sample_rtddpg_params` plus TD3's policy delay and target noise σ.

    :param trial: the Optuna trial.
    :param n_actions: action dimension (for the noise).
    :param n_envs: training environments; RT needs 1.
    :param additional_args: rl-zoo3's (HER settings); unused.
    :return: keyword arguments of :class:`TunableRTTD3`.
    """
    return _sample(trial, n_actions, n_envs, {**SEARCH_SPACE, **TD3_SEARCH_SPACE})


# -- the algorithms the samplers' keys reach -------------------------------------------------------------
def set_twin_rates(twin: Any, twin_lr: float | None = None, twin_policy_lr: float | None = None) -> None:
    """Set the twin's ADAM rates: ``lr`` of the fit (n_G loop), ``policy_lr`` of the model-based policy.

    :param twin: the model's twin (e.g. ``FWMAVTwin``, ``PolynomialTwin``).
    :param twin_lr: new ``twin.lr``, or None to keep it.
    :param twin_policy_lr: new ``twin.policy_lr``, or None to keep it.
    :raises ValueError: a rate is not finite and > 0, or the twin has no such attribute.
    """
    for key, value in (("twin_lr", twin_lr), ("twin_policy_lr", twin_policy_lr)):
        if value is None:
            continue
        attribute = TWIN_RATES[key]
        if not hasattr(twin, attribute):
            raise ValueError(f"{key} sets twin.{attribute}, which {type(twin).__name__} does not have")
        if isinstance(value, bool) or not (math.isfinite(float(value)) and float(value) > 0):
            raise ValueError(f"{key} must be a finite number > 0, got {value!r}")
        setattr(twin, attribute, float(value))


class _Tunable:
    """An RT algorithm that also takes ``twin_lr``, ``twin_policy_lr`` and ``referee_<field>`` keys."""

    twin: Any
    #: The algorithm this one extends (its name is the TensorBoard run's).
    plain: ClassVar[type]

    def __init__(
        self, *args: Any, twin_lr: float | None = None, twin_policy_lr: float | None = None, **kwargs: Any
    ) -> None:
        fields = {
            k[len(REFEREE_PREFIX) :]: kwargs.pop(k) for k in list(kwargs) if k.startswith(REFEREE_PREFIX)
        }
        if fields:
            kwargs["referee"] = RefereeConfig.of(kwargs.get("referee"), **fields)
        super().__init__(*args, **kwargs)
        if self.twin is not None:  # None while load() rebuilds a saved model
            set_twin_rates(self.twin, twin_lr, twin_policy_lr)

    @classmethod
    def run_name(cls) -> str:
        """The TensorBoard run keeps the plain algorithm's name (``RTDDPG_1``)."""
        return cls.plain.__name__


class TunableRTDDPG(_Tunable, RTDDPG):
    """:class:`~sb3_twinning.RTDDPG` that also takes the tuning keys (module docstring); its saves are
    RTDDPG saves (``RTDDPG.load`` reads them)."""

    plain = RTDDPG


class TunableRTTD3(_Tunable, RTTD3):
    """:class:`~sb3_twinning.RTTD3` that also takes the tuning keys (module docstring)."""

    plain = RTTD3


#: What rl-zoo3 builds for each RT algorithm when :func:`register_algorithms` registers the tuning.
TUNABLE: dict[str, type] = {"rtddpg": TunableRTDDPG, "rttd3": TunableRTTD3}


def register_algorithms(tunable_classes: bool = False) -> None:
    """Add ``rtddpg``, ``rttd3`` and ``ddpg_bootstrap`` to rl-zoo3's algorithm table (``rl_zoo3.ALGOS``).

    :param tunable_classes: register :data:`TUNABLE` classes (RTDDPG/RTTD3 + the tuning keys) and the Optuna
        samplers (:func:`sample_rtddpg_params`, :func:`sample_rttd3_params`,
        :func:`sample_ddpg_bootstrap_params`) and :func:`convert_rt_params` in rl-zoo3's
        ``HYPERPARAMS_SAMPLER``/``HYPERPARAMS_CONVERTER`` (the dicts ``ExperimentManager`` looks them up
        in), as :func:`main` does; False: the plain :class:`~sb3_twinning.RTDDPG` and
        :class:`~sb3_twinning.RTTD3`, no samplers. ``ddpg_bootstrap`` is
        :class:`~sb3_twinning.common.baseline.BootstrappedDDPG` either way.
    """
    try:
        from rl_zoo3.hyperparams_opt import HYPERPARAMS_CONVERTER, HYPERPARAMS_SAMPLER
        from rl_zoo3.utils import ALGOS
    except ImportError as exc:
        raise ImportError(MISSING) from exc
    ALGOS[BASELINE_ALGO] = BootstrappedDDPG
    if not tunable_classes:
        ALGOS["rtddpg"] = RTDDPG
        ALGOS["rttd3"] = RTTD3
        return
    ALGOS.update(TUNABLE)
    HYPERPARAMS_SAMPLER["rtddpg"], HYPERPARAMS_SAMPLER["rttd3"] = sample_rtddpg_params, sample_rttd3_params
    HYPERPARAMS_SAMPLER[BASELINE_ALGO] = sample_ddpg_bootstrap_params
    for algo in SHIPPED_ALGOS:
        HYPERPARAMS_CONVERTER[algo] = convert_rt_params


def _zoo_available() -> bool:
    try:
        import rl_zoo3  # noqa: F401
    except ImportError:
        return False
    return True


def _option(args: list[str], name: str) -> str | None:
    """The value of ``name`` in ``args`` (``name value`` or ``name=value``), or None."""
    for i, arg in enumerate(args):
        if arg == name and i + 1 < len(args):
            return args[i + 1]
        if arg.startswith(f"{name}="):
            return arg.split("=", 1)[1]
    return None


def main(argv: list[str] | None = None) -> None:
    """Run rl-zoo3's ``train`` or ``enjoy`` with RTDDPG, RTTD3 (the tunable classes) and the DDPG baseline
    registered.

    :param argv: ``[command, *zoo_arguments]``; defaults to ``sys.argv[1:]``. ``-h``/``--help`` alone prints
        this module's help and exits 0.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] in (["-h"], ["--help"]):
        status = "" if _zoo_available() else f"\n{MISSING} (not installed here).\n"
        print(f"{USAGE}\n\n{__doc__}{status}")
        raise SystemExit(0)
    if not argv or argv[0] not in COMMANDS:
        print(f"{USAGE}; got {argv}", file=sys.stderr)
        raise SystemExit(2)
    if not _zoo_available():
        print(MISSING, file=sys.stderr)
        raise SystemExit(2)
    command, rest = argv[0], argv[1:]
    register_algorithms(tunable_classes=True)
    if "--gym-packages" not in rest:
        rest += ["--gym-packages", "sb3_twinning"]
    algo = _option(rest, "--algo")
    has_conf = any(a == "-conf" or a.startswith("--conf") for a in rest)
    if command == "train" and algo in SHIPPED_ALGOS and not has_conf:
        from sb3_twinning.hyperparams import default_path

        rest += ["-conf", str(default_path(algo))]
    sys.argv = [f"rl_zoo3 {command}", *rest]
    if command == "train":
        from rl_zoo3.train import train

        train()
    else:
        from rl_zoo3.enjoy import enjoy

        enjoy()


if __name__ == "__main__":
    main()
