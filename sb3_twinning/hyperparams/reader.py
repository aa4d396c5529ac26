"""The reader of rl-zoo3-style hyperparameter YAML files: read, checked, and turned into constructor arguments.

A ``policy_kwargs`` string such as ``"dict(net_arch=dict(pi=[], qf=[256, 256]), n_critics=1)"`` (rl-zoo3's
format) is evaluated by :func:`parse_policy_kwargs`, which accepts literals, ``dict(...)`` with keyword
arguments and the activation classes of :data:`ALLOWED_NAMES` only: the file is data, never code.

Values are checked with the package's one rule for counts and numbers (:mod:`sb3_twinning.common.validation`),
after one conversion only this reader makes: a whole float count (:data:`COUNTS`; rl-zoo3's
``n_timesteps: !!float 1e6``, YAML's only way to write a big int) becomes its int (:func:`yaml_count`).
"""

from __future__ import annotations

import ast
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml
from torch import nn

from sb3_twinning.common.noise import ACTION_NOISES, make_action_noise
from sb3_twinning.common.validation import is_integer, is_real

_ACTIVATIONS: dict[str, type[nn.Module]] = {
    "ReLU": nn.ReLU,
    "Tanh": nn.Tanh,
    "ELU": nn.ELU,
    "LeakyReLU": nn.LeakyReLU,
}

#: The names a ``policy_kwargs`` string may use (``nn.ReLU``, ``th.nn.ReLU``, ``torch.nn.ReLU``, ...).
ALLOWED_NAMES: dict[str, type[nn.Module]] = {
    f"{prefix}{name}": cls for prefix in ("nn.", "th.nn.", "torch.nn.") for name, cls in _ACTIVATIONS.items()
}

_ALLOWED = (
    "only literals (numbers, strings, True/False/None, lists, tuples, dicts, sets, unary minus), "
    f"dict(key=value, ...) calls and the names {', '.join(sorted(ALLOWED_NAMES))}"
)


#: The DDPG settings a tuned settings file replaces (:func:`ddpg_settings`); the network, the replay
#: buffer and the once-per-episode schedule stay the compared method's.
DDPG_SETTINGS = ("learning_rate", "batch_size", "tau", "gamma", "gradient_steps", "action_noise")


#: Hyperparameter → (what it must be, the check), for the values that can be checked without the model.
RULES: dict[str, tuple[str, Callable[[Any], bool]]] = {
    "gamma": ("a number in [0, 1]", lambda v: is_real(v) and 0 <= v <= 1),
    "tau": ("a number in [0, 1]", lambda v: is_real(v) and 0 <= v <= 1),
    "learning_rate": ("a number >= 0", lambda v: is_real(v) and v >= 0),
    "batch_size": ("an integer >= 1", lambda v: is_integer(v) and v >= 1),
    "buffer_size": ("an integer >= 1", lambda v: is_integer(v) and v >= 1),
    "n_timesteps": ("an integer >= 1", lambda v: is_integer(v) and v >= 1),
    "learning_starts": ("an integer >= 0", lambda v: is_integer(v) and v >= 0),
    "gradient_steps": ("an integer >= 0, or -1", lambda v: is_integer(v) and v >= -1),
    "n_bootstrap_episodes": ("an integer >= 0", lambda v: is_integer(v) and v >= 0),
    "assimilation_size": ("an integer >= 1", lambda v: is_integer(v) and v >= 1),
    "n_twin_iterations": ("an integer >= 0", lambda v: is_integer(v) and v >= 0),
    "n_mb_iterations": ("an integer >= 0", lambda v: is_integer(v) and v >= 0),
    "policy_delay": ("an integer >= 1", lambda v: is_integer(v) and v >= 1),
    "noise_std": ("a number >= 0", lambda v: is_real(v) and v >= 0),
}
#: The hyperparameters of :data:`RULES` that are counts: a whole float such as rl-zoo3's ``!!float 1e6``
#: becomes its int (:func:`yaml_count`) before :data:`RULES` checks it (``2.9`` and ``true`` stay refused).
COUNTS = (
    "batch_size",
    "buffer_size",
    "n_timesteps",
    "learning_starts",
    "gradient_steps",
    "n_bootstrap_episodes",
    "assimilation_size",
    "n_twin_iterations",
    "n_mb_iterations",
    "policy_delay",
)


def yaml_count(value: Any) -> Any:
    """A whole float (YAML's ``!!float 1e6``, ``1.0e+6``, ``128.0``) as its int, any other value unchanged
    (for the strict count check, :func:`~sb3_twinning.common.validation.is_integer`, to judge).

    :param value: the value read for a count (:data:`COUNTS`).
    """
    return int(value) if isinstance(value, float) and value.is_integer() else value


def _dotted_name(node: ast.expr) -> str | None:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        base = _dotted_name(node.value)
        return None if base is None else f"{base}.{node.attr}"
    return None


def _literal(node: ast.expr) -> Any:
    if isinstance(node, ast.Constant):
        return node.value
    if isinstance(node, ast.List):
        return [_literal(e) for e in node.elts]
    if isinstance(node, ast.Tuple):
        return tuple(_literal(e) for e in node.elts)
    if isinstance(node, ast.Set):
        return {_literal(e) for e in node.elts}
    if isinstance(node, ast.Dict) and all(k is not None for k in node.keys):  # a None key is ``**mapping``
        return {_literal(k): _literal(v) for k, v in zip(node.keys, node.values, strict=True)}
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        operand = _literal(node.operand)
        if is_real(operand):
            return -operand
    if (
        isinstance(node, ast.Call)
        and isinstance(node.func, ast.Name)
        and node.func.id == "dict"
        and not node.args
        and all(k.arg is not None for k in node.keywords)
    ):
        return {k.arg: _literal(k.value) for k in node.keywords}
    name = _dotted_name(node)
    if name in ALLOWED_NAMES:
        return ALLOWED_NAMES[name]
    raise ValueError(f"policy_kwargs: {ast.unparse(node)!r} is not allowed; {_ALLOWED}")


def parse_policy_kwargs(text: str) -> dict[str, Any]:
    """Evaluate an rl-zoo3 ``policy_kwargs`` string without running code.

    :param text: e.g. ``"dict(net_arch=dict(pi=[], qf=[256, 256]), activation_fn=nn.ReLU)"``.
    :return: the keyword arguments.
    :raises ValueError: if the string is not an expression, uses anything but literals, ``dict(...)`` and
        :data:`ALLOWED_NAMES`, or is not a dict.
    """
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise ValueError(f"policy_kwargs {text!r} is not a Python expression: {exc.msg}") from exc
    try:
        value = _literal(tree.body)
    except TypeError as exc:  # an unhashable set element or dict key
        raise ValueError(f"policy_kwargs {text!r}: {exc}") from exc
    if not isinstance(value, dict):
        raise ValueError(f"policy_kwargs {text!r} must be a dict, got {type(value).__name__}")
    return value


def check_values(params: dict[str, Any], source: str) -> None:
    """Check the hyperparameters of :data:`RULES` that are present (a count as :func:`yaml_count` reads it).

    :param params: hyperparameter → value.
    :param source: where they come from, for the error message.
    :raises ValueError: naming the first key whose value is out of range, the value and the allowed range.
    """
    for key, (allowed, ok) in RULES.items():
        if key in params and not ok(yaml_count(params[key]) if key in COUNTS else params[key]):
            raise ValueError(f"{source}: {key} = {params[key]!r} is not allowed; {key} must be {allowed}")


def _read_yaml(path: Path) -> Any:
    try:
        return yaml.safe_load(Path(path).read_text())
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        raise ValueError(f"{path} is not valid YAML: {exc.problem or exc.context}{where}") from exc
    except yaml.YAMLError as exc:
        raise ValueError(f"{path} is not valid YAML: {' '.join(str(exc).split())}") from exc


def yaml_entries(path: Path) -> list[str]:
    """The env ids an rl-zoo3-style YAML file has entries for.

    :param path: YAML file keyed by env id.
    :raises ValueError: naming the file, if it is not YAML or not a mapping.
    """
    data = _read_yaml(path)
    if not isinstance(data, dict):
        raise ValueError(f"{path} must map env ids to hyperparameters, got {type(data).__name__}")
    return [str(key) for key in data]


def read_entry(path: Path, env_id: str) -> dict[str, Any]:
    """The raw values of one env's entry of an rl-zoo3-style YAML file, checked (:data:`RULES`).

    :param path: YAML file keyed by env id.
    :param env_id: the env id to read.
    :raises OSError: if the file cannot be read.
    :raises ValueError: naming the file, if it is not YAML, has no mapping for ``env_id`` or a value is
        invalid.
    """
    data = _read_yaml(path)
    if not isinstance(data, dict):
        raise ValueError(f"{path} must map env ids to hyperparameters, got {type(data).__name__}")
    if env_id not in data:
        raise ValueError(f"{path} has no entry for {env_id!r}; it has {sorted(data)}")
    if not isinstance(data[env_id], dict):
        raise ValueError(f"{path}: the entry of {env_id!r} must map names to values, got {data[env_id]!r}")
    params = dict(data[env_id])
    check_values(params, f"{path} [{env_id}]")
    return params


def to_arguments(params: dict[str, Any], source: str, action_dim: int) -> dict[str, Any]:
    """Raw hyperparameters (as a YAML entry holds them) → constructor arguments.

    ``policy_kwargs`` may be a ``"dict(...)"`` string as in rl-zoo3 (:func:`parse_policy_kwargs`);
    ``noise_type`` (:data:`~sb3_twinning.common.noise.ACTION_NOISES`) with ``noise_std`` becomes SB3's
    ``NormalActionNoise`` or ``OrnsteinUhlenbeckActionNoise``, as in rl-zoo3 (one without the other is an
    error); a ``train_freq`` list becomes a tuple; a whole float count (:data:`COUNTS`) becomes an int.

    :param params: the raw values (not modified).
    :param source: where they come from, for the error message (a file and entry).
    :param action_dim: dimension of the env's actions (for the action noise).
    :raises ValueError: naming ``source``, if a value is invalid.
    """
    params = dict(params)
    check_values(params, source)
    params.update({key: yaml_count(params[key]) for key in COUNTS if key in params})
    if isinstance(params.get("policy_kwargs"), str):
        try:
            params["policy_kwargs"] = parse_policy_kwargs(params["policy_kwargs"])
        except ValueError as exc:
            raise ValueError(f"{source}: {exc}") from exc
    noise_type, noise_std = params.pop("noise_type", None), params.pop("noise_std", None)
    if noise_type is not None and (not isinstance(noise_type, str) or noise_type not in ACTION_NOISES):
        raise ValueError(
            f"{source}: noise_type {noise_type!r} is not supported; use one of {', '.join(ACTION_NOISES)}"
        )
    if noise_type is None and noise_std is not None:
        raise ValueError(
            f"{source}: noise_std = {noise_std!r} needs noise_type (one of {', '.join(ACTION_NOISES)})"
        )
    if noise_type is not None:
        if noise_std is None:
            raise ValueError(f"{source}: noise_type {noise_type!r} needs noise_std")
        params["action_noise"] = make_action_noise(noise_type, float(noise_std), action_dim)
    if "train_freq" in params and isinstance(params["train_freq"], list):
        params["train_freq"] = tuple(params["train_freq"])
    return params


def load_hyperparams(path: Path, env_id: str, action_dim: int) -> dict[str, Any]:
    """Constructor arguments from an rl-zoo3-style YAML file (``n_timesteps`` and ``policy`` included):
    :func:`read_entry`, then :func:`to_arguments`.

    :param path: YAML file keyed by env id.
    :param env_id: the env id to read.
    :param action_dim: dimension of the env's actions (for the action noise).
    :raises OSError: if the file cannot be read.
    :raises ValueError: naming the file, if it is not YAML, has no mapping for ``env_id`` or a value is
        invalid.
    """
    return to_arguments(read_entry(path, env_id), f"{path} [{env_id}]", action_dim)


def ddpg_settings(path: Path, env_id: str, action_dim: int) -> dict[str, Any]:
    """The DDPG settings (:data:`DDPG_SETTINGS`) of an rl-zoo3-style file, e.g. the tuned
    ``ddpg_tuned.yml``, as constructor arguments of the DDPG baseline or of RT's model-free branch.

    :param path: YAML file keyed by env id (:func:`load_hyperparams`).
    :param env_id: the env id to read.
    :param action_dim: dimension of the env's actions (for the action noise).
    :raises ValueError: as :func:`load_hyperparams`, or naming the settings the file lacks.
    """
    params = load_hyperparams(path, env_id, action_dim)
    missing = [key for key in DDPG_SETTINGS if key not in params]
    if missing:
        needed = ", ".join(k if k != "action_noise" else "noise_type/noise_std" for k in DDPG_SETTINGS)
        raise ValueError(
            f"{path} [{env_id}] has no {', '.join(missing)}; a DDPG settings file needs {needed}"
        )
    return {key: params[key] for key in DDPG_SETTINGS}
