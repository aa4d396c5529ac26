"""The tuning keys: RT settings a search samples that are not plain constructor arguments of an RT algorithm.

An Optuna search (``python -m sb3_twinning.zoo train -optimize``, ``docs/tuning.md``) samples flat keys, and
three kinds of RT settings are not flat arguments of ``RTDDPG``:

- ``twin_lr`` and ``twin_policy_lr``: the twin's ADAM rates of the fit (n_G loop) and of the model-based
  policy (n_mb loop), set on whichever twin the model uses (the drone's own twin has no constructor argument
  for them: :func:`set_twin_rates`);
- ``referee_<field>``: one field of :class:`~sb3_twinning.common.referee.RefereeConfig`, which replaces that
  field of ``referee`` and keeps the others;
- ``model_based_<field>``: one field of :class:`~sb3_twinning.common.model_based.ModelBasedConfig` (the
  model-based update's options), which replaces that field of the model's update, the given ``model_based``
  or the env's default one, and keeps the others (:meth:`~sb3_twinning.rt.algorithm.RTAlgorithm.replace_model_based`).

:func:`tunable` makes the RT class that takes them (``TunableRTDDPG``); rl-zoo3 trains it
(:mod:`sb3_twinning.zoo`), and so do the studies when a method's settings hold a tuning key
(:func:`~sb3_twinning.experiments.study.build_model`: a tuned settings file). Its saves are the plain
class's saves.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import asdict
from typing import Any, ClassVar

from sb3_twinning.algorithms import ALGORITHMS
from sb3_twinning.common.referee import RefereeConfig
from sb3_twinning.rt.algorithm import RTAlgorithm

#: Keys of the tunable algorithms that set the twin's ADAM rates (``twin.lr``, ``twin.policy_lr``).
TWIN_RATES = {"twin_lr": "lr", "twin_policy_lr": "policy_lr"}
#: Prefix of the tunable algorithms' keys that replace one field of the referee configuration.
REFEREE_PREFIX = "referee_"
#: Prefix of the tunable algorithms' keys that replace one field of the model-based update's configuration.
MODEL_BASED_PREFIX = "model_based_"


def is_tuning_key(key: str) -> bool:
    """Whether ``key`` is a tuning key (module docstring), which only a :func:`tunable` class takes.

    :param key: a hyperparameter's name.
    """
    return key in TWIN_RATES or key.startswith((REFEREE_PREFIX, MODEL_BASED_PREFIX))


def model_class(cls: type, params: Mapping[str, Any]) -> type:
    """The class that takes ``params``: ``cls``'s :func:`tunable` class if one of them is a tuning key, else
    ``cls`` (the same model either way when none is: the paper's runs build the plain class).

    :param cls: a registered algorithm's class.
    :param params: its constructor arguments.
    """
    return tunable(cls) if any(is_tuning_key(key) for key in params) else cls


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


def _pop_prefixed(kwargs: dict[str, Any], prefix: str) -> dict[str, Any]:
    return {k[len(prefix) :]: kwargs.pop(k) for k in list(kwargs) if k.startswith(prefix)}


class _Tunable:
    """An RT algorithm that also takes the tuning keys (module docstring)."""

    twin: Any
    #: The algorithm this one extends (its name is the TensorBoard run's).
    plain: ClassVar[type]

    def __init__(
        self, *args: Any, twin_lr: float | None = None, twin_policy_lr: float | None = None, **kwargs: Any
    ) -> None:
        referee = _pop_prefixed(kwargs, REFEREE_PREFIX)
        model_based = _pop_prefixed(kwargs, MODEL_BASED_PREFIX)
        if referee:
            known = RefereeConfig.__dataclass_fields__
            unknown = sorted(set(referee) - set(known))
            if unknown:
                raise ValueError(
                    f"{', '.join(REFEREE_PREFIX + k for k in unknown)}: the referee has no such field; "
                    f"known: {sorted(known)}"
                )
            given = kwargs.get("referee")  # a dict keeps the env's referee settings under the tuned fields
            kwargs["referee"] = {
                **(asdict(given) if isinstance(given, RefereeConfig) else given or {}),
                **referee,
            }
        super().__init__(*args, **kwargs)
        if self.twin is not None:  # None while load() rebuilds a saved model
            set_twin_rates(self.twin, twin_lr, twin_policy_lr)
            if model_based:  # on the configured update, or the env's default one (RTAlgorithm.model_based)
                self.replace_model_based(**model_based)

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
    """``sb3_twinning.tuning.Tunable<cls>`` (what pickle looks up for a :func:`tunable` class)."""
    for entry in ALGORITHMS.values():
        if name == f"Tunable{entry.cls.__name__}" and issubclass(entry.cls, RTAlgorithm):
            return tunable(entry.cls)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
