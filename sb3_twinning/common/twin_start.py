"""Which twin an RT algorithm uses and what its closure weights start from: one decision, made here.

:func:`resolve_twin` takes the algorithm's ``twin`` and ``twin_start`` arguments:

- ``twin=None``: the environment provides its default twin (:class:`DefaultTwinProvider`, e.g.
  ``FWMAVEnv.default_twin``), configured by the algorithm's ``twin_kwargs``, and may apply starts of its own
  (the drone: ``"offline"``, ``"offline_nominal"`` and twin files); an env without one gets the fallback
  (the generic polynomial twin), configured the same way;
- a :class:`~sb3_twinning.common.twin.DigitalTwin`, or a zero-argument factory returning one (a picklable
  factory lets ``save`` store only the twin's state).

Starts every twin supports (:func:`apply_start`): ``"as_given"`` (keep the weights), ``"random"``
(w_p ~ N(0, RANDOM_TWIN_STD²) from the RT seed), or the path of a weights file (``.npy``; ``.npz`` with a
``weights`` array; ``.json`` with a ``weights`` entry). A weights file is data (arrays load without pickle):
one that cannot be read, or whose weights are not the twin's number of finite numbers, is one ValueError naming
it (:func:`read_weights`).
"""

from __future__ import annotations

import json
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np
from stable_baselines3.common.vec_env import VecEnv

from sb3_twinning.common.twin import DigitalTwin
from sb3_twinning.common.validation import real_array

#: Standard deviation of the "random" twin start w_p ~ N(0, σ²).
RANDOM_TWIN_STD = 1e-3
#: Named starts (anything else must be a weights file); ``"offline"`` and ``"offline_nominal"`` are the drone's.
NAMED_STARTS = ("as_given", "random", "offline", "offline_nominal")

TwinFactory = Callable[[], DigitalTwin]


@runtime_checkable
class DefaultTwinProvider(Protocol):
    """An environment that knows its own twin (the drone does; the toy env does)."""

    def default_twin(self, start: str | Path, seed: int | None) -> tuple[DigitalTwin, TwinFactory, bool]:
        """The default twin, a picklable factory of it, and whether ``start`` was already applied.

        :param start: the requested ``twin_start``.
        :param seed: the RT model's seed.
        """


def apply_start(twin: DigitalTwin, start: str | Path, rng: np.random.Generator) -> None:
    """Set ``twin``'s initial w_p: as given, random, or from a weights file.

    :param twin: the twin (weights replaced in place).
    :param start: ``"as_given"``, ``"random"`` or a file path.
    :param rng: the generator of the random start.
    """
    if start == "as_given":
        return
    if start == "random":
        twin.set_weights(rng.normal(0.0, RANDOM_TWIN_STD, twin.get_weights().size))
        return
    if start in ("offline", "offline_nominal"):
        raise ValueError(
            f"twin_start={start!r} is built in only for an environment's default twin that supports it "
            "(FWMAV-v0); calibrate your twin first and pass it with twin_start='as_given' (or save its "
            "weights and pass the file)"
        )
    path = Path(start)
    if not path.is_file():
        raise ValueError(
            f"twin_start must be one of {NAMED_STARTS} or an existing weights file, got {start!r}"
        )
    twin.set_weights(read_weights(path, twin.get_weights().size))


def _stored_weights(path: Path) -> Any:
    """The ``weights`` a file holds, unchecked (:func:`read_weights`)."""
    if path.suffix == ".json":
        data = json.loads(path.read_text())
        if not isinstance(data, dict) or "weights" not in data:
            found = sorted(data) if isinstance(data, dict) else f"a {type(data).__name__}"
            raise ValueError(f"a .json weights file is an object with a 'weights' entry; found {found}")
        return data["weights"]
    if path.suffix == ".npz":
        with np.load(path) as data:
            if "weights" not in data:
                raise ValueError(f"a .npz weights file has a 'weights' array; found {list(data.keys())}")
            return data["weights"]
    return np.load(path)


def read_weights(path: Path, size: int) -> np.ndarray:
    """The flat float64 weights of a weights file: ``.npy``, ``.npz`` with ``weights``, ``.json`` with a
    ``weights`` entry.

    :param path: the file.
    :param size: the twin's number of weights.
    :raises ValueError: naming the file, if it cannot be read or decoded (numpy arrays load without pickle),
        or its weights are not ``size`` finite numbers.
    """
    try:
        weights = _stored_weights(path)
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, EOFError, zipfile.BadZipFile) as exc:
        raise ValueError(f"cannot read the weights file {path}: {exc}") from exc
    except RecursionError as exc:
        raise ValueError(f"cannot read the weights file {path}: its JSON is nested too deeply") from exc
    except ValueError as exc:  # a pickled or foreign .npy, or no weights entry
        raise ValueError(f"{path}: {exc}") from exc
    try:
        flat = real_array(weights, "its weights").reshape(-1)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from exc
    if flat.size != size:
        raise ValueError(f"{path} holds {flat.size} weights; the twin has {size}")
    bad = np.flatnonzero(~np.isfinite(flat))
    if bad.size:
        raise ValueError(f"{path}: the weights must be finite; entries {bad[:10].tolist()} are not")
    return flat


def _with_options(make: Callable[[], Any], twin_kwargs: dict[str, Any]) -> Any:
    """``make()``; a twin option its constructor does not take is a ValueError naming the options."""
    try:
        return make()
    except TypeError as exc:
        if twin_kwargs and "unexpected keyword argument" in str(exc):
            raise ValueError(f"twin_kwargs {sorted(twin_kwargs)}: {exc}") from exc
        raise


def resolve_twin(
    env: VecEnv,
    twin: DigitalTwin | TwinFactory | None,
    start: str | Path,
    seed: int | None,
    rng: np.random.Generator,
    fallback: Callable[..., TwinFactory] | None = None,
    twin_kwargs: dict[str, Any] | None = None,
) -> tuple[DigitalTwin, TwinFactory | None]:
    """The twin RT uses, with its start applied, and its factory (None for a twin passed as an instance).

    :param env: the training VecEnv (asked for its default twin when ``twin`` is None).
    :param twin: a twin, a factory, or None for the environment's default.
    :param start: ``twin_start``.
    :param seed: the RT model's seed (the default twin's near-zero weights).
    :param rng: the generator of the ``"random"`` start.
    :param fallback: ``(env, seed, **twin_kwargs) -> factory`` of the twin of an env that has no default twin
        of its own (RT passes the generic polynomial twin, ``sb3_twinning.twins.box``); None: such an env is
        an error.
    :param twin_kwargs: options of the env's default twin (or of the fallback); refused with ``twin``.
    """
    twin_kwargs = dict(twin_kwargs or {})
    if twin_kwargs and twin is not None:
        raise ValueError(
            "twin_kwargs configure the env's default twin (or the generic polynomial twin of an env without "
            f"one); they cannot change a twin passed with twin= (got twin_kwargs={twin_kwargs})"
        )
    if twin is None:
        unwrapped = env.get_attr("unwrapped")[0]
        if not isinstance(unwrapped, DefaultTwinProvider):
            if fallback is None:
                raise ValueError(
                    f"{type(unwrapped).__name__} has no default twin: pass twin=<DigitalTwin or factory> "
                    "(docs/rtddpg.md, 'Your own twin'), or give the env a default_twin(start, seed) method"
                )
            factory = fallback(unwrapped, seed, **twin_kwargs)
            made = _with_options(factory, twin_kwargs)
            apply_start(made, start, rng)
            return made, factory
        made, factory, applied = _with_options(
            lambda: unwrapped.default_twin(start, seed, **twin_kwargs), twin_kwargs
        )
        if not applied:
            apply_start(made, start, rng)
        return made, factory
    if isinstance(twin, DigitalTwin):
        apply_start(twin, start, rng)
        return twin, None
    if callable(twin):
        made = twin()
        if not isinstance(made, DigitalTwin):
            raise ValueError(f"the twin factory must return a DigitalTwin, got {type(made).__name__}")
        apply_start(made, start, rng)
        return made, twin
    raise ValueError(
        f"twin must be a DigitalTwin, a factory returning one, or None; got {type(twin).__name__}"
    )
