"""rl-zoo3 entry point with ``rtddpg`` and ``rttd3`` registered: ``python -m sb3_twinning.zoo {train,enjoy} ...``.

Examples::

    python -m sb3_twinning.zoo train --algo rtddpg --env FWMAV-v0 -conf hyperparams/rtddpg.yml
    python -m sb3_twinning.zoo train --algo ddpg --env FWMAV-v0 -conf hyperparams/ddpg.yml
    python -m sb3_twinning.zoo enjoy --algo rtddpg --env FWMAV-v0 -f logs/ --no-render

All other arguments are rl-zoo3's own (``python -m sb3_twinning.zoo train --help`` lists them).
``--gym-packages sb3_twinning`` is added so the zoo's subprocesses can make ``FWMAV-v0``. The shipped
hyperparameter files are ``sb3_twinning/hyperparams/*.yml`` (``hyperparams/`` in a checkout). Needs the
optional extra ``pip install 'sb3-twinning[zoo]'``.
"""

from __future__ import annotations

import sys

COMMANDS = ("train", "enjoy")
USAGE = f"usage: python -m sb3_twinning.zoo {{{','.join(COMMANDS)}}} [rl-zoo3 arguments]"
MISSING = "rl-zoo3 is an optional extra: pip install 'sb3-twinning[zoo]'"


def register_algorithms() -> None:
    """Add ``rtddpg`` and ``rttd3`` to rl-zoo3's algorithm table (``rl_zoo3.ALGOS``)."""
    try:
        from rl_zoo3.utils import ALGOS
    except ImportError as exc:
        raise ImportError(MISSING) from exc
    from sb3_twinning import RTDDPG, RTTD3

    ALGOS["rtddpg"] = RTDDPG
    ALGOS["rttd3"] = RTTD3


def _zoo_available() -> bool:
    try:
        import rl_zoo3  # noqa: F401
    except ImportError:
        return False
    return True


def main(argv: list[str] | None = None) -> None:
    """Run rl-zoo3's ``train`` or ``enjoy`` with RTDDPG and RTTD3 registered.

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
    register_algorithms()
    if "--gym-packages" not in rest:
        rest += ["--gym-packages", "sb3_twinning"]
    sys.argv = [f"rl_zoo3 {command}", *rest]
    if command == "train":
        from rl_zoo3.train import train

        train()
    else:
        from rl_zoo3.enjoy import enjoy

        enjoy()


if __name__ == "__main__":
    main()
