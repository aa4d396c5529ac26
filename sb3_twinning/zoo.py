"""rl-zoo3 entry point with ``rtddpg`` registered: ``python -m sb3_twinning.zoo {train,enjoy} ...``.

Examples::

    python -m sb3_twinning.zoo train --algo rtddpg --env FWMAV-v0 -conf hyperparams/rtddpg.yml
    python -m sb3_twinning.zoo train --algo ddpg --env FWMAV-v0 -conf hyperparams/ddpg.yml
    python -m sb3_twinning.zoo enjoy --algo rtddpg --env FWMAV-v0 -f logs/ --no-render

All other arguments are rl-zoo3's own. ``--gym-packages sb3_twinning`` is added so the zoo's
subprocesses can make ``FWMAV-v0``. Needs the optional extra ``pip install 'sb3-twinning[zoo]'``.
"""

from __future__ import annotations

import sys

COMMANDS = ("train", "enjoy")


def register_algorithms() -> None:
    """Add ``rtddpg`` to rl-zoo3's algorithm table (``rl_zoo3.ALGOS``)."""
    try:
        from rl_zoo3.utils import ALGOS
    except ImportError as exc:
        raise ImportError("rl-zoo3 is an optional extra: pip install 'sb3-twinning[zoo]'") from exc
    from sb3_twinning import RTDDPG

    ALGOS["rtddpg"] = RTDDPG


def main(argv: list[str] | None = None) -> None:
    """Run rl-zoo3's ``train`` or ``enjoy`` with RTDDPG registered.

    :param argv: ``[command, *zoo_arguments]``; defaults to ``sys.argv[1:]``.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] not in COMMANDS:
        raise SystemExit(
            f"usage: python -m sb3_twinning.zoo {{{','.join(COMMANDS)}}} [rl-zoo3 arguments]; got {argv}"
        )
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
