"""The algorithms sb3-twinning trains and compares: one registry that every consumer reads.

The rl-zoo3 entry point (:mod:`sb3_twinning.zoo`: which names it adds to rl-zoo3, their Optuna samplers and
default ``-conf`` files), the CLI (``sb3-twinning train --algo``), the studies
(:class:`~sb3_twinning.experiments.study.Method` names an algorithm here) and the shipped hyperparameter
files (:attr:`Algorithm.hyperparams`) all look algorithms up in :data:`ALGORITHMS`. Adding an algorithm is
its package folder (e.g. ``sb3_twinning/rtsac/``) and one entry below.

Search spaces (``-optimize``) are Optuna parameter → (low, high, log), or a :class:`Choice` of options; they
keep rl-zoo3's names (``one_minus_gamma``, ``batch_size_pow``, ...; its ``train_freq`` is not sampled: RT
trains once per episode) and each range contains the shipped value (in the comment). The sampled values become
constructor arguments through :func:`sb3_twinning.zoo.convert_params`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from stable_baselines3 import DDPG, SAC, TD3
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

from sb3_twinning.common.baseline import BootstrappedDDPG
from sb3_twinning.rt.algorithm import RTAlgorithm
from sb3_twinning.rtddpg import RTDDPG
from sb3_twinning.rtsac import RTSAC
from sb3_twinning.rttd3 import RTTD3


@dataclass(frozen=True)
class Choice:
    """A categorical parameter of a search space (Optuna's ``suggest_categorical``).

    :param options: the values it takes (bools, strings or numbers), the shipped one first.
    """

    options: tuple[bool | str | int | float, ...]

    def __post_init__(self) -> None:
        if len(self.options) < 2:
            raise ValueError(f"a Choice needs at least two options, got {self.options!r}")


#: Optuna parameter → (low, high, log) or a :class:`Choice`, of a search space.
SearchSpace = Mapping[str, "tuple[float, float, bool] | Choice"]

#: DDPG's settings, in every sampler here (the DDPG baseline's and the RT samplers).
DDPG_SEARCH_SPACE: SearchSpace = MappingProxyType(
    {
        "one_minus_gamma": (1e-3, 0.1, True),  # gamma in [0.9, 0.999]; 0.99 shipped
        "learning_rate": (1e-4, 1e-2, True),  # actor and critic; 1e-3
        "batch_size_pow": (5, 9, False),  # 32 ... 512; 128
        "tau": (1e-3, 0.1, True),  # 0.01
        "gradient_steps": (1, 100, True),  # n_a = n_q per episode; 30
        "noise_std": (0.0, 0.5, False),  # on the scaled action; 0.1 (0: no exploration noise)
    }
)
#: The model-based update's options (``model_based_<field>`` keys of the tunable RT classes,
#: :class:`~sb3_twinning.common.model_based.ModelBasedConfig`), the paper's value first: the critic's terminal
#: value, replay-buffer start states (``n_starts`` stays as configured) for the update and the referee, the
#: guard.
MODEL_BASED_SEARCH_SPACE: SearchSpace = MappingProxyType(
    {
        "model_based_terminal_value": Choice((False, True)),
        "model_based_starts": Choice(("twin", "replay")),
        "model_based_referee_starts": Choice(("twin", "replay")),
        "model_based_guard": Choice((False, True)),
    }
)
#: RT's own settings (keys of the tunable RT classes, :mod:`sb3_twinning.tuning`: the model-based update's
#: options, the twin's two ADAM rates, the referee's thresholds), sampled next to the model-free algorithm's.
RT_SEARCH_SPACE: SearchSpace = MappingProxyType(
    {
        **MODEL_BASED_SEARCH_SPACE,
        "n_twin_iterations": (5, 100, True),  # n_G; 50
        "n_mb_iterations": (5, 100, True),  # n_mb; 30
        "twin_lr": (1e-3, 0.1, True),  # the twins' default 0.02
        "twin_policy_lr": (1e-3, 0.1, True),  # 0.02
        "referee_t_j": (1.0, 1.5, False),  # T_J, switch when J_live > T_J J_idle; 1.0
        "referee_t_ji": (
            0.5,
            0.95,
            False,
        ),  # T_Ji, clone when J_live < T_Ji J_idle; 0.8 (below T_J: never both)
        "referee_t_w": (5e-3, 0.5, True),  # T_w; 0.05
    }
)
#: TD3's additions to DDPG's; the target noise clip stays at the configured value.
TD3_SEARCH_SPACE: SearchSpace = MappingProxyType(
    {
        "policy_delay": (1, 4, False),  # 2
        "target_policy_noise": (0.0, 0.5, False),  # 0.2
    }
)
#: Parameters sampled as integers.
INT_PARAMS = frozenset(
    {"batch_size_pow", "gradient_steps", "n_twin_iterations", "n_mb_iterations", "policy_delay"}
)


@dataclass(frozen=True)
class Algorithm:
    """One algorithm of the registry.

    :param name: its name everywhere (``--algo``, a study's method, rl-zoo3's ``ALGOS`` key).
    :param cls: the SB3-style class.
    :param model_free: the name of the model-free algorithm it is or extends (an RT algorithm's model-free
        branch; the wall-time ratio of the studies compares with it).
    :param hyperparams: the stem of its shipped YAML file (:func:`sb3_twinning.hyperparams.default_path`),
        None if none is shipped (rl-zoo3's own then, for the peers).
    :param search_space: what ``python -m sb3_twinning.zoo train -optimize`` samples (None: rl-zoo3's own
        sampler, or not tunable here).
    :param in_zoo: :mod:`sb3_twinning.zoo` adds it to rl-zoo3 (False: rl-zoo3 has it).
    :param prefills_bootstrap: its constructor plays the N_e GP bootstrap episodes into the replay buffer,
        so ``learn`` flies N_e episodes fewer than the run's total.
    """

    name: str
    cls: type[OffPolicyAlgorithm]
    model_free: str
    hyperparams: str | None = None
    search_space: SearchSpace | None = field(default=None, compare=False)
    in_zoo: bool = False
    prefills_bootstrap: bool = False

    @property
    def is_rt(self) -> bool:
        """A reinforcement-twinning algorithm (twin, model-based actor, referee)."""
        return issubclass(self.cls, RTAlgorithm)


def _entries(*algorithms: Algorithm) -> dict[str, Algorithm]:
    return {algorithm.name: algorithm for algorithm in algorithms}


#: Every algorithm, by name.
ALGORITHMS: Mapping[str, Algorithm] = MappingProxyType(
    _entries(
        Algorithm("rtddpg", RTDDPG, "ddpg", "rtddpg", {**DDPG_SEARCH_SPACE, **RT_SEARCH_SPACE}, in_zoo=True),
        Algorithm(
            "rttd3",
            RTTD3,
            "td3",
            "rttd3",
            {**DDPG_SEARCH_SPACE, **RT_SEARCH_SPACE, **TD3_SEARCH_SPACE},
            in_zoo=True,
        ),
        Algorithm("rtsac", RTSAC, "sac", "rtsac", {**DDPG_SEARCH_SPACE, **RT_SEARCH_SPACE}, in_zoo=True),
        Algorithm(
            "ddpg_bootstrap",
            BootstrappedDDPG,
            "ddpg",
            "ddpg_bootstrap",
            DDPG_SEARCH_SPACE,
            in_zoo=True,
            prefills_bootstrap=True,
        ),
        Algorithm("ddpg", DDPG, "ddpg", "ddpg"),
        Algorithm("td3", TD3, "td3"),
        Algorithm("sac", SAC, "sac"),
    )
)


def get_algorithm(name: str) -> Algorithm:
    """The registry entry of ``name``.

    :param name: a key of :data:`ALGORITHMS`.
    :raises ValueError: naming the unknown name and the known ones.
    """
    if name not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {name!r}; known: {', '.join(ALGORITHMS)}")
    return ALGORITHMS[name]
