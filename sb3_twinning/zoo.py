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
settings, TD3's additions, RT's own) with :func:`make_sampler` and builds
:func:`~sb3_twinning.tuning.tunable` classes, which also take the tuning keys of :mod:`sb3_twinning.tuning`
(also in a YAML file or ``--hyperparams``): ``twin_lr`` and ``twin_policy_lr`` (the twin's ADAM rates),
``referee_<field>`` (one field of the referee's configuration) and ``model_based_<field>`` (one option of
the model-based update).

Files are data (``docs/security.md``): rl-zoo3 runs code from the files it reads (it ``eval``s
``policy_kwargs`` strings, imports the classes a file names, execs a ``.py`` ``-conf``, and ``enjoy`` reads
a run's ``config.yml``/``args.yml`` with yaml's unsafe loader), so this entry point checks them first and
refuses, with one line naming the file and what is not allowed (:class:`RefusedFile`, exit status 2):
``train`` reads ``-conf`` only as YAML data (:func:`check_conf`) and hands rl-zoo3 the hyperparameters
(file, ``--hyperparams`` and Optuna trial merged) with ``policy_kwargs`` parsed safely, never one it would
import or evaluate (:func:`safe_hyperparams`); ``enjoy`` reads nothing of a run folder that holds a Python
tag or such a hyperparameter (:func:`check_saved_run`), and while it runs rl-zoo3 reads YAML with the same
checked loader instead of yaml's unsafe one (:func:`checked_yaml_reads`: what it reads is what was checked,
even if a file is swapped meanwhile). A model ``.zip`` still holds pickles, as every SB3 save does: enjoy
only runs you trust.
"""

from __future__ import annotations

import contextlib
import functools
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import yaml

from sb3_twinning.algorithms import ALGORITHMS, INT_PARAMS, Algorithm, Choice, SearchSpace
from sb3_twinning.common.noise import ACTION_NOISES, make_action_noise
from sb3_twinning.hyperparams.reader import ALLOWED_NAMES, parse_policy_kwargs
from sb3_twinning.tuning import tunable

COMMANDS = ("train", "enjoy")
USAGE = f"usage: python -m sb3_twinning.zoo {{{','.join(COMMANDS)}}} [rl-zoo3 arguments]"
MISSING = "rl-zoo3 is an optional extra: pip install 'sb3-twinning[zoo]'"
#: The registry entries this module adds to rl-zoo3.
ZOO_ALGORITHMS: dict[str, Algorithm] = {name: entry for name, entry in ALGORITHMS.items() if entry.in_zoo}


def _suggest(trial: Any, space: SearchSpace) -> dict[str, Any]:
    params: dict[str, Any] = {}
    for name, spec in space.items():
        if isinstance(spec, Choice):
            params[name] = trial.suggest_categorical(name, list(spec.options))
            continue
        low, high, log = spec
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


# -- files are data: the checks in front of rl-zoo3's reads (docs/security.md) -------------------------
#: Per command, the hyperparameters from which rl-zoo3 runs code: those it imports a named class or
#: function for (and calls), and those it evaluates when they are strings (``policy_kwargs``, which train
#: evaluates too, is parsed safely instead: :func:`safe_hyperparams`).
CODE_KEYS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "train": (
        ("env_wrapper", "vec_env_wrapper", "callback"),
        ("normalize", "replay_buffer_class", "replay_buffer_kwargs", "monitor_kwargs"),
    ),
    "enjoy": (("env_wrapper", "vec_env_wrapper"), ("normalize",)),
}
_PYTHON_TAG = "tag:yaml.org,2002:python/"


class RefusedFile(ValueError):
    """A file, or hyperparameters, that this entry point does not hand to rl-zoo3: it would run code."""


class _ZooLoader(yaml.SafeLoader):
    """yaml's safe loader plus the Python tags rl-zoo3 writes itself, built without importing anything:
    ``!!python/object/apply:collections.OrderedDict`` (every ``config.yml`` and ``args.yml``, read as a
    dict), ``!!python/tuple`` (a tuple among the hyperparameters or env kwargs, e.g.
    ``train_freq: (1, 'episode')``) and ``!!python/name:`` of the activations of
    :data:`~sb3_twinning.hyperparams.reader.ALLOWED_NAMES` (a ``--hyperparams policy_kwargs:...`` of the
    run)."""

    yaml_constructors = {
        **yaml.SafeLoader.yaml_constructors,
        f"{_PYTHON_TAG}object/apply:collections.OrderedDict": (
            lambda loader, node: dict(*loader.construct_sequence(node, deep=True))
        ),
        f"{_PYTHON_TAG}tuple": lambda loader, node: tuple(loader.construct_sequence(node)),
        **{
            f"{_PYTHON_TAG}name:{cls.__module__}.{cls.__qualname__}": (lambda loader, node, cls=cls: cls)
            for cls in set(ALLOWED_NAMES.values())
        },
    }


def _python_tag(root: yaml.Node, allowed: dict) -> yaml.Node | None:
    """The first node of the tree ``root`` with a Python tag not in ``allowed``, or None."""
    stack, seen = [root], set()
    while stack:
        node = stack.pop()
        if id(node) in seen:  # an alias shares its anchor's node
            continue
        seen.add(id(node))
        if node.tag.startswith(_PYTHON_TAG) and node.tag not in allowed:
            return node
        if isinstance(node, yaml.SequenceNode):
            stack += reversed(node.value)
        elif isinstance(node, yaml.MappingNode):
            stack += [child for pair in reversed(node.value) for child in reversed(pair)]
    return None


def read_yaml(path: Path, loader: type[yaml.SafeLoader] = _ZooLoader) -> Any:
    """The data of a YAML file rl-zoo3 reads, read without running code: a Python tag (``!!python/...``,
    which yaml's unsafe loader builds by importing and calling code) other than the loader's is refused.

    :param path: the file.
    :param loader: :class:`_ZooLoader` (a run's ``config.yml``/``args.yml``) or ``yaml.SafeLoader``
        (``-conf``, which rl-zoo3 reads with it).
    :raises RefusedFile: naming the file and the tag, or why it is not YAML.
    """
    return load_yaml(Path(path).read_text(), path, loader)


def load_yaml(text: str, path: Path | str, loader: type[yaml.SafeLoader] = _ZooLoader) -> Any:
    """The data of YAML text, read as :func:`read_yaml` reads a file.

    :param text: the YAML text.
    :param path: where it comes from, for the message.
    :param loader: as in :func:`read_yaml`.
    :raises RefusedFile: naming ``path`` and the tag, or why it is not YAML.
    """
    reader = loader(text)
    try:
        node = reader.get_single_node()
        tagged = None if node is None else _python_tag(node, loader.yaml_constructors)
        data = None if node is None or tagged is not None else reader.construct_document(node)
    except (yaml.YAMLError, TypeError, ValueError) as exc:  # TypeError, ValueError: a bad OrderedDict
        mark = getattr(exc, "problem_mark", None)
        where = "" if mark is None else f", line {mark.line + 1}"
        problem = getattr(exc, "problem", None) or " ".join(str(exc).split())
        raise RefusedFile(f"{path}{where}: not valid YAML data: {problem}") from exc
    finally:
        reader.dispose()
    if tagged is not None:
        raise RefusedFile(
            f"{path}, line {tagged.start_mark.line + 1}: the YAML tag "
            f"{tagged.tag.replace('tag:yaml.org,2002:', '!!')} is not allowed (loading it runs code); "
            "sb3_twinning.zoo reads YAML data only"
        )
    return data


def refuse_code(params: dict[str, Any], source: str, command: str) -> None:
    """Refuse hyperparameters from which rl-zoo3's ``command`` would run code (:data:`CODE_KEYS`).

    :param params: the hyperparameters.
    :param source: where they come from, for the message.
    :param command: ``"train"`` or ``"enjoy"``.
    :raises RefusedFile: naming the source, the key and what is allowed.
    """
    imported, evaluated = CODE_KEYS[command]
    for key in imported:
        if params.get(key) is not None:
            raise RefusedFile(
                f"{source}: {key} = {params[key]!r} names code rl-zoo3 would import and call; "
                "sb3_twinning.zoo runs no code a file names (rl-zoo3's own entry point does: "
                "for files you trust)"
            )
    for key in evaluated:
        if isinstance(params.get(key), str):
            raise RefusedFile(
                f"{source}: {key} = {params[key]!r} is a string rl-zoo3 would evaluate as Python; "
                "sb3_twinning.zoo takes YAML data there (a mapping, a number, true/false)"
            )


def safe_hyperparams(params: dict[str, Any], source: str) -> dict[str, Any]:
    """The hyperparameters ``train`` hands rl-zoo3: :func:`refuse_code`, a ``policy`` that is a registered
    name (rl-zoo3 imports a dotted one), and a ``policy_kwargs`` string parsed by
    :func:`~sb3_twinning.hyperparams.reader.parse_policy_kwargs` (literals, ``dict(...)``, the activations)
    instead of evaluated.

    :param params: the hyperparameters rl-zoo3 read (file, ``--hyperparams``, Optuna trial).
    :param source: the file and env, for the message.
    :raises RefusedFile: naming the source and the key.
    """
    refuse_code(params, source, "train")
    policy = params.get("policy")
    if isinstance(policy, str) and "." in policy:
        raise RefusedFile(
            f"{source}: policy = {policy!r} names a module rl-zoo3 would import; use a registered policy "
            "name (e.g. 'RTPolicy', 'MlpPolicy')"
        )
    if not isinstance(params.get("policy_kwargs"), str):
        return params
    try:
        return {**params, "policy_kwargs": parse_policy_kwargs(params["policy_kwargs"])}
    except ValueError as exc:
        raise RefusedFile(f"{source}: {exc}") from exc


def check_conf(config: str) -> None:
    """Refuse a ``-conf`` rl-zoo3 would run (it execs a ``.py`` file and imports anything else as a module)
    or that is not YAML data (:func:`read_yaml` with yaml's safe loader, rl-zoo3's own for YAML).

    :param config: the ``-conf`` value.
    :raises RefusedFile: naming the file.
    """
    if not config.endswith((".yml", ".yaml")):
        raise RefusedFile(
            f"-conf {config}: sb3_twinning.zoo reads hyperparameters from YAML files (.yml, .yaml) only; "
            "rl-zoo3 would execute a .py file or import a module"
        )
    read_yaml(Path(config), yaml.SafeLoader)


def check_saved_run(folder: Path) -> None:
    """Refuse a run folder (``<log>/<algo>/<env>_<id>/<env>``) from which rl-zoo3's ``enjoy`` would run
    code: its ``config.yml`` and ``args.yml`` (read by rl-zoo3 with yaml's unsafe loader) must be YAML data
    (:func:`read_yaml`), and ``config.yml`` must have no hyperparameter enjoy imports or evaluates
    (:func:`refuse_code`). The model ``.zip`` (and a ``vecnormalize.pkl``) hold pickles: not checked.

    :param folder: the folder rl-zoo3 reads the run's hyperparameters from.
    :raises RefusedFile: naming the file and the tag or key.
    """
    for name in ("config.yml", "args.yml"):
        path = folder / name
        if path.is_file():
            check_saved_data(path, read_yaml(path))


def check_saved_data(path: Path, data: Any) -> None:
    """Refuse the hyperparameters of a run's ``config.yml`` that enjoy imports code for or evaluates
    (:func:`refuse_code`); other files (``args.yml``) and non-mappings pass.

    :param path: the file the data was read from.
    :param data: its data (:func:`read_yaml`).
    :raises RefusedFile: naming the file and the key.
    """
    if Path(path).name == "config.yml" and isinstance(data, dict):
        refuse_code(data, str(path), "enjoy")


class _CheckedYaml:
    """The ``yaml`` module as rl-zoo3's modules see it inside :func:`checked_yaml_reads`: ``load`` (with
    any loader but a safe one), ``unsafe_load`` and ``full_load`` read with :func:`load_yaml` and
    :class:`_ZooLoader` and then run ``check`` on the data; ``UnsafeLoader``, ``FullLoader`` and ``Loader``
    are :class:`_ZooLoader`; the ``*load_all`` readers refuse; everything else is yaml's own."""

    UnsafeLoader = FullLoader = Loader = _ZooLoader

    def __init__(self, check: Callable[[Path, Any], None]) -> None:
        """The proxy.

        :param check: called with the file's path and data after each read (e.g. :func:`check_saved_data`).
        """
        self._check = check

    def __getattr__(self, name: str) -> Any:
        return getattr(yaml, name)

    def load(self, stream: Any, Loader: type | None = None) -> Any:  # noqa: N803 (yaml's own name)
        """What yaml's ``load`` would return for data, without running code (:func:`load_yaml`).

        :param stream: a file, or YAML text.
        :param Loader: yaml's safe loader (or a subclass) is kept; any other reads as :class:`_ZooLoader`.
        :raises RefusedFile: naming the file and the tag or key.
        """
        safe = isinstance(Loader, type) and issubclass(Loader, yaml.SafeLoader)
        path = Path(getattr(stream, "name", "<YAML text>"))
        data = load_yaml(
            stream.read() if hasattr(stream, "read") else stream, path, Loader if safe else _ZooLoader
        )
        self._check(path, data)
        return data

    def unsafe_load(self, stream: Any) -> Any:
        """:meth:`load` with :class:`_ZooLoader`.

        :param stream: a file, or YAML text.
        """
        return self.load(stream)

    full_load = unsafe_load

    def _load_all(self, *args: Any, **kwargs: Any) -> Any:
        raise RefusedFile("rl-zoo3 read YAML documents sb3_twinning.zoo does not check (yaml.load_all)")

    load_all = unsafe_load_all = full_load_all = _load_all


@contextlib.contextmanager
def checked_yaml_reads(check: Callable[[Path, Any], None] = lambda path, data: None) -> Iterator[None]:
    """Make rl-zoo3's YAML reads go through our checks while the block runs: every loaded ``rl_zoo3``
    module that imported ``yaml`` sees :class:`_CheckedYaml` instead (restored afterwards), so rl-zoo3 reads
    a run's files with the loader they were checked with, not yaml's unsafe one (a file swapped after
    :func:`check_saved_run` is checked again, not run). yaml itself, as other modules see it, is unchanged.

    :param check: run on each file's data (:func:`check_saved_data` for enjoy).
    """
    proxy = _CheckedYaml(check)
    modules = [
        module
        for name, module in list(sys.modules.items())
        if (name == "rl_zoo3" or name.startswith("rl_zoo3.")) and getattr(module, "yaml", None) is yaml
    ]
    for module in modules:
        module.yaml = proxy
    try:
        yield
    finally:
        for module in modules:
            module.yaml = yaml


def refuse_stray_pickle(path: Path) -> None:
    """Refuse a ``train`` without ``-i`` next to ``<env>/vecnormalize.pkl``: rl-zoo3 then unpickles that
    file of the current folder (``_maybe_normalize`` looks next to the empty ``-i``).

    :param path: ``<env>/vecnormalize.pkl``.
    :raises RefusedFile: if it exists.
    """
    if path.exists():
        raise RefusedFile(
            f"{path}: rl-zoo3 would unpickle this file of the current folder (loading it runs code) although "
            "no -i names it; sb3_twinning.zoo loads no pickle you did not name: move it, or train elsewhere"
        )


def _checked_manager() -> type:
    """rl-zoo3's ``ExperimentManager``, with :func:`check_conf` and :func:`refuse_stray_pickle` before it
    reads the hyperparameters and :func:`safe_hyperparams` on what it read."""
    from rl_zoo3.exp_manager import ExperimentManager

    class CheckedExperimentManager(ExperimentManager):
        def read_hyperparameters(self) -> tuple[dict[str, Any], dict[str, Any]]:
            check_conf(self.config)
            if not self.trained_agent:
                refuse_stray_pickle(Path(self.env_name, "vecnormalize.pkl"))
            hyperparams, saved = super().read_hyperparameters()
            return safe_hyperparams(hyperparams, f"{self.config} [{self.env_name.gym_id}]"), saved

    return CheckedExperimentManager


def _checked_saved_hyperparams(read: Callable[..., Any]) -> Callable[..., Any]:
    """rl-zoo3's ``get_saved_hyperparams`` (enjoy's first read of a run), after :func:`check_saved_run`."""

    @functools.wraps(read)
    def checked(stats_path: str, *args: Any, **kwargs: Any) -> Any:
        check_saved_run(Path(stats_path))
        return read(stats_path, *args, **kwargs)

    return checked


def _run(command: str) -> None:
    """rl-zoo3's ``train`` or ``enjoy`` (on ``sys.argv``) with the checks in front of its reads, and its YAML
    reads through them (:func:`checked_yaml_reads`).

    :param command: ``"train"`` or ``"enjoy"``.
    """
    if command == "train":
        import rl_zoo3.train

        rl_zoo3.train.ExperimentManager = _checked_manager()
        with checked_yaml_reads():  # train reads -conf with yaml's safe loader: nothing to check twice
            rl_zoo3.train.train()
    else:
        import rl_zoo3.enjoy

        rl_zoo3.enjoy.get_saved_hyperparams = _checked_saved_hyperparams(rl_zoo3.enjoy.get_saved_hyperparams)
        with checked_yaml_reads(check_saved_data):
            rl_zoo3.enjoy.enjoy()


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
    """Run rl-zoo3's ``train`` or ``enjoy`` with :data:`ZOO_ALGORITHMS` registered (the tunable classes) and
    the files it reads checked (module docstring); a refused file prints one line and exits 2.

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
    try:
        _run(command)
    except RefusedFile as exc:
        print(f"sb3_twinning.zoo: refused: {exc}", file=sys.stderr)
        raise SystemExit(2) from None


if __name__ == "__main__":
    main()
