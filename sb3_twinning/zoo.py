"""rl-zoo3 entry point with sb3-twinning's algorithms registered: ``python -m sb3_twinning.zoo {train,enjoy} ...``.

Examples::

    python -m sb3_twinning.zoo train --algo rtddpg --env FWMAV-v0 -conf hyperparams/rtddpg.yml
    python -m sb3_twinning.zoo train --algo ddpg --env FWMAV-v0 -conf hyperparams/ddpg.yml
    python -m sb3_twinning.zoo enjoy --algo rtddpg --env FWMAV-v0 -f logs/ --no-render
    python -m sb3_twinning.zoo train --algo rtddpg --env FWMAV-v0 -optimize --n-trials 50 \\
        --storage sqlite:///tune.db --study-name rtddpg-fwmav --no-optim-plots
    python -m sb3_twinning.zoo train --algo ddpg_bootstrap --env FWMAV-v0 -optimize --n-trials 40 \\
        --storage sqlite:///tune.db --study-name ddpg-fwmav --no-optim-plots

All other arguments are rl-zoo3's own (``python -m sb3_twinning.zoo train --help`` lists them).
``--gym-packages sb3_twinning`` is added so the zoo's subprocesses can make ``FWMAV-v0``. The algorithms
added to rl-zoo3 are the registry's entries with ``in_zoo`` (:data:`sb3_twinning.algorithms.ALGORITHMS`:
``rtddpg``, ``rttd3`` and ``ddpg_bootstrap``, the paper's DDPG baseline that starts from the N_e GP
bootstrap episodes, as RT does; rl-zoo3's own ``ddpg`` starts from nothing). ``train --algo <one of them>``
without ``-conf`` uses its shipped hyperparameter file (``sb3_twinning/hyperparams/*.yml``, ``hyperparams/``
in a checkout). Needs the optional extra ``pip install 'sb3-twinning[zoo]'``.

Hyperparameter tuning (``-optimize``, rl-zoo3's Optuna integration; ``docs/tuning.md``): rl-zoo3 samples
each registered algorithm's search space (:attr:`~sb3_twinning.algorithms.Algorithm.search_space`: DDPG's
settings, TD3's additions, RT's own) with :func:`make_sampler` and builds :func:`tunable` classes, which
take two kinds of keys besides the algorithm's arguments (also in a YAML file or ``--hyperparams``):
``twin_lr`` and ``twin_policy_lr``, the twin's ADAM rates of the fit (n_G loop) and of the model-based
policy (n_mb loop), set on whichever twin the model uses (the drone's own twin has no constructor argument
for them); and ``referee_<field>``, one field of :class:`~sb3_twinning.common.referee.RefereeConfig` that
replaces that field of ``referee`` and keeps the others.
"""

from __future__ import annotations

import functools
import math
import sys
from collections.abc import Callable
from typing import Any, ClassVar

from sb3_twinning.algorithms import ALGORITHMS, INT_PARAMS, Algorithm, SearchSpace
from sb3_twinning.common.noise import ACTION_NOISES, make_action_noise
from sb3_twinning.common.referee import RefereeConfig
from sb3_twinning.rt.algorithm import RTAlgorithm

COMMANDS = ("train", "enjoy")
USAGE = f"usage: python -m sb3_twinning.zoo {{{','.join(COMMANDS)}}} [rl-zoo3 arguments]"
MISSING = "rl-zoo3 is an optional extra: pip install 'sb3-twinning[zoo]'"
#: The registry entries this module adds to rl-zoo3.
ZOO_ALGORITHMS: dict[str, Algorithm] = {name: entry for name, entry in ALGORITHMS.items() if entry.in_zoo}

#: Keys of the tunable algorithms that set the twin's ADAM rates (``twin.lr``, ``twin.policy_lr``).
TWIN_RATES = {"twin_lr": "lr", "twin_policy_lr": "policy_lr"}
#: Prefix of the tunable algorithms' keys that replace one field of the referee configuration.
REFEREE_PREFIX = "referee_"


def _suggest(trial: Any, space: dict[str, tuple[float, float, bool]]) -> dict[str, Any]:
    params: dict[str, Any] = {}
    for name, (low, high, log) in space.items():
        if name in INT_PARAMS:
            params[name] = trial.suggest_int(name, int(low), int(high), log=log)
        else:
            params[name] = trial.suggest_float(name, low, high, log=log)
    return params


def convert_params(params: dict[str, Any]) -> dict[str, Any]:
    """Optuna parameters of a trial -> hyperparameters as a YAML file would hold them.

    rl-zoo3's ``HYPERPARAMS_CONVERTER`` entry (``--storage ... --study-name ... --trial-id N`` retrains with
    trial N's values): ``gamma = 1 - one_minus_gamma``, ``batch_size = 2 ** batch_size_pow``, everything
    else unchanged (``noise_type``/``noise_std`` are the YAML keys rl-zoo3 turns into the action noise).

    :param params: ``trial.params`` of a trial of a :func:`make_sampler` sampler.
    """
    hyperparams = dict(params)
    hyperparams["gamma"] = 1.0 - hyperparams.pop("one_minus_gamma")
    hyperparams["batch_size"] = 2 ** int(hyperparams.pop("batch_size_pow"))
    return hyperparams


def sample_params(trial: Any, n_actions: int, n_envs: int, space: SearchSpace) -> dict[str, Any]:
    """One trial's constructor arguments: the noise type and every parameter of ``space``.

    DDPG's settings as rl-zoo3's ``sample_ddpg_params`` samples them, but ``train_freq`` stays one episode
    and ``gradient_steps`` (n_a = n_q per episode) is sampled instead; the network (``policy_kwargs``: the
    eq. 6 actor the twin optimises, the critic(s)) and the parameters not in ``space`` stay as configured.

    :param trial: the Optuna trial.
    :param n_actions: action dimension (for the noise).
    :param n_envs: training environments; RT and the bootstrapped baseline need 1.
    :param space: the algorithm's search space.
    """
    if n_envs != 1:
        raise ValueError(
            f"RT and its baseline train on one environment (whole real episodes): set n_envs: 1, got {n_envs}"
        )
    params = {
        "noise_type": trial.suggest_categorical("noise_type", list(ACTION_NOISES)),
        **_suggest(trial, space),
    }
    hyperparams = convert_params(params)
    trial.set_user_attr("gamma", hyperparams["gamma"])
    trial.set_user_attr("batch_size", hyperparams["batch_size"])
    noise_type, std = hyperparams.pop("noise_type"), hyperparams.pop("noise_std")
    hyperparams["action_noise"] = make_action_noise(noise_type, std, n_actions)
    return hyperparams


Sampler = Callable[[Any, int, int, dict], dict[str, Any]]


@functools.cache
def make_sampler(name: str) -> Sampler:
    """The rl-zoo3 sampler ``(trial, n_actions, n_envs, additional_args) -> kwargs`` of a registered
    algorithm: :func:`sample_params` on its search space (``additional_args``, rl-zoo3's HER settings, are
    unused: RT has no goal-conditioned variant).

    :param name: a key of :data:`ZOO_ALGORITHMS` with a search space.
    """
    space = ZOO_ALGORITHMS[name].search_space
    if space is None:
        raise ValueError(f"{name} has no search space")

    def sampler(trial: Any, n_actions: int, n_envs: int, additional_args: dict) -> dict[str, Any]:
        return sample_params(trial, n_actions, n_envs, space)

    sampler.__name__ = sampler.__qualname__ = f"sample_{name}_params"
    return sampler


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


@functools.cache
def tunable(cls: type) -> type:
    """``cls`` with the tuning keys (module docstring) if it is an RT algorithm, else ``cls`` itself. The
    class is named ``Tunable<cls>`` and its saves are plain ``cls`` saves (``cls.load`` reads them).

    :param cls: a registered algorithm's class.
    """
    if not issubclass(cls, RTAlgorithm):
        return cls
    doc = f":class:`{cls.__module__}.{cls.__name__}` that also takes the tuning keys (module docstring)."
    return type(
        f"Tunable{cls.__name__}", (_Tunable, cls), {"plain": cls, "__module__": __name__, "__doc__": doc}
    )


def __getattr__(name: str) -> type:
    """``sb3_twinning.zoo.Tunable<cls>`` (what pickle looks up for a :func:`tunable` class)."""
    for entry in ZOO_ALGORITHMS.values():
        if name == f"Tunable{entry.cls.__name__}" and issubclass(entry.cls, RTAlgorithm):
            return tunable(entry.cls)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def register_algorithms(tunable_classes: bool = False) -> None:
    """Add :data:`ZOO_ALGORITHMS` to rl-zoo3's algorithm table (``rl_zoo3.ALGOS``).

    :param tunable_classes: register the :func:`tunable` classes and each algorithm's Optuna sampler
        (:func:`make_sampler`) and :func:`convert_params` in rl-zoo3's
        ``HYPERPARAMS_SAMPLER``/``HYPERPARAMS_CONVERTER`` (the dicts ``ExperimentManager`` looks them up
        in), as :func:`main` does; False: the plain classes, no samplers.
    """
    try:
        from rl_zoo3.hyperparams_opt import HYPERPARAMS_CONVERTER, HYPERPARAMS_SAMPLER
        from rl_zoo3.utils import ALGOS
    except ImportError as exc:
        raise ImportError(MISSING) from exc
    for name, entry in ZOO_ALGORITHMS.items():
        ALGOS[name] = tunable(entry.cls) if tunable_classes else entry.cls
        if tunable_classes and entry.search_space is not None:
            HYPERPARAMS_SAMPLER[name] = make_sampler(name)
            HYPERPARAMS_CONVERTER[name] = convert_params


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
    """Run rl-zoo3's ``train`` or ``enjoy`` with :data:`ZOO_ALGORITHMS` registered (the tunable classes).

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
    if command == "train" and algo in ZOO_ALGORITHMS and not has_conf:
        from sb3_twinning.hyperparams import default_path

        rest += ["-conf", str(default_path(ZOO_ALGORITHMS[algo].hyperparams))]
    sys.argv = [f"rl_zoo3 {command}", *rest]
    if command == "train":
        from rl_zoo3.train import train

        train()
    else:
        from rl_zoo3.enjoy import enjoy

        enjoy()


if __name__ == "__main__":
    main()
