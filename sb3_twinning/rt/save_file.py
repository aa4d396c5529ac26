"""What an RT save file holds beyond SB3's, and the check that a file is one.

SB3's ``save`` writes a zip with ``data`` (the pickled attributes: assimilation buffer, referee, episode
recorder, bootstrap sequences, the twin when it has no factory, ...), one ``<name>.pth`` per state dict of
``_get_torch_save_params`` (``policy.pth``: both actors, critic(s), targets, the live flag; the optimisers)
and ``pytorch_variables.pth``. RT adds one more state dict, ``rt_state.pth`` (:class:`RTState`): the
twin's state (weights, optimiser moments, fitted reward, ...; the twin itself is rebuilt from its factory
when it has one) and the global numpy, torch and Python RNG states, which ``load`` restores so that
training continued after a load equals not stopping. SB3 reads ``.pth`` files with
``torch.load(weights_only=True)``, so the state is encoded as tensors, numbers, strings and containers
(:func:`encode`); a twin's ``get_state`` must return only numpy arrays, numbers, strings, None and nested
lists, tuples and dicts of them.
"""

from __future__ import annotations

import json
import random
import zipfile
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import torch as th

#: Entries of SB3's ``data`` that every RT save has (the check that a file is an RT save).
RT_DATA_KEYS = ("policy_class", "observation_space", "action_space", "referee", "assimilation_buffer", "mode")
_ARRAY, _TUPLE = "__ndarray__", "__tuple__"


def encode(value: Any, where: str = "state") -> Any:
    """``value`` with every numpy array a tensor (its dtype kept) and every tuple marked: loadable by
    ``torch.load(weights_only=True)``; :func:`decode` inverts it exactly.

    :param value: numpy arrays and scalars, Python numbers, strings, None, bools, lists, tuples, dicts.
    :param where: the value's path, for the error message.
    :raises TypeError: naming the path of a value of another type.
    """
    if isinstance(value, np.ndarray):
        array = np.ascontiguousarray(value)
        data = array.astype(np.int64) if array.dtype == np.uint32 else array
        return {_ARRAY: th.from_numpy(data.copy()), "dtype": array.dtype.str}
    if isinstance(value, np.generic):
        return value.item()
    if value is None or isinstance(value, bool | int | float | str):
        return value
    if isinstance(value, tuple):
        return {_TUPLE: [encode(v, f"{where}[{i}]") for i, v in enumerate(value)]}
    if isinstance(value, list):
        return [encode(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, dict) and all(isinstance(k, str) for k in value):
        return {k: encode(v, f"{where}[{k!r}]") for k, v in value.items()}
    raise TypeError(
        f"{where} is a {type(value).__name__}: an RT save holds numpy arrays, numbers, strings, None and "
        "lists, tuples and dicts (str keys) of them"
    )


def decode(value: Any) -> Any:
    """Invert :func:`encode`.

    :param value: an encoded value.
    """
    if isinstance(value, dict) and _ARRAY in value:
        return value[_ARRAY].numpy().astype(np.dtype(value["dtype"]))
    if isinstance(value, dict) and _TUPLE in value:
        return tuple(decode(v) for v in value[_TUPLE])
    if isinstance(value, dict):
        return {k: decode(v) for k, v in value.items()}
    if isinstance(value, list):
        return [decode(v) for v in value]
    return value


def capture_rng() -> dict[str, Any]:
    """The global numpy, torch and Python RNG states (SB3 seeds and draws from all three)."""
    return {
        "numpy": np.random.get_state(),  # noqa: NPY002 (SB3 seeds the legacy global RNG)
        "torch": th.get_rng_state().numpy(),
        "python": random.getstate(),
    }


def restore_rng(state: dict[str, Any]) -> None:
    """Restore what :func:`capture_rng` returned.

    :param state: the captured states.
    """
    np.random.set_state(state["numpy"])  # noqa: NPY002
    th.set_rng_state(th.from_numpy(np.asarray(state["torch"], dtype=np.uint8)))
    random.setstate(state["python"])


class _TwinHolder(Protocol):
    twin: Any


class RTState:
    """The RT state SB3's ``save``/``load`` carry as one state dict (``_get_torch_save_params``): the
    twin's state and the global RNG states (module docstring).

    :param model: the RT algorithm (its ``twin`` is read at save and written at load).
    """

    def __init__(self, model: _TwinHolder) -> None:
        self.model = model

    def state_dict(self) -> dict[str, Any]:
        """The twin's ``get_state()`` and the RNG states, encoded (:func:`encode`)."""
        if self.model.twin is None:
            raise ValueError("the model has no twin to save")
        state = {"twin": self.model.twin.get_state(), "rng": capture_rng()}
        return encode(state, f"{type(self.model.twin).__name__}.get_state()")

    def load_state_dict(self, state: dict[str, Any], strict: bool = True) -> None:
        """Give the twin its saved state and restore the RNG states.

        :param state: what :meth:`state_dict` returned.
        :param strict: unused (SB3 passes it to every state dict); the state is always applied whole.
        """
        decoded = decode(state)
        self.model.twin.set_state(decoded["twin"])
        restore_rng(decoded["rng"])


def _data_member(raw: bytes, file: Path) -> Any:
    """The decoded JSON of SB3's ``data`` member; a ValueError naming ``file`` if it is not UTF-8 JSON."""
    try:
        return json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ValueError(
            f"{file}: its 'data' member is not UTF-8 text ({exc.reason} at byte {exc.start})"
        ) from exc
    except json.JSONDecodeError as exc:
        raise ValueError(f"{file}: its 'data' member is not JSON ({exc.msg} at position {exc.pos})") from exc
    except RecursionError as exc:
        raise ValueError(f"{file}: its 'data' member is not JSON SB3 can read (nested too deeply)") from exc


def check_save_file(path: str | Path, algorithm: str) -> None:
    """ValueError naming ``path`` unless it is a readable zip of an RT save: SB3's ``data`` (JSON with the
    entries of :data:`RT_DATA_KEYS`), ``policy.pth`` and ``rt_state.pth``.

    :param path: a save file (``.zip`` added if missing, like SB3).
    :param algorithm: the algorithm's name, for the message (``"RTDDPG"``).
    """
    file = Path(path)
    if not file.exists() and file.suffix != ".zip":
        file = file.with_suffix(file.suffix + ".zip") if file.suffix else file.with_suffix(".zip")
    if not file.is_file():
        raise ValueError(f"no {algorithm} save file at {path!s} (nor {file})")
    if not zipfile.is_zipfile(file):
        raise ValueError(f"{file} is not a zip file: not an {algorithm} save (truncated or another format)")
    try:
        with zipfile.ZipFile(file) as archive:
            names, broken = set(archive.namelist()), archive.testzip()
            raw = archive.read("data") if "data" in names and broken is None else b""
    except (zipfile.BadZipFile, OSError, EOFError) as exc:
        raise ValueError(f"{file} is a damaged zip file: {exc}") from exc
    missing = sorted({"data", "policy.pth", "rt_state.pth"} - names)
    if broken is not None or missing:
        what = f"a corrupt member {broken!r}" if broken is not None else f"no {missing}"
        raise ValueError(f"{file} is not a complete {algorithm} save: it has {what}")
    data = _data_member(raw, file)
    if not isinstance(data, dict) or any(key not in data for key in RT_DATA_KEYS):
        lacking = [k for k in RT_DATA_KEYS if not isinstance(data, dict) or k not in data]
        raise ValueError(f"{file} is not an {algorithm} save: its 'data' has no {lacking}")
