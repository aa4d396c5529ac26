"""The paper's model selection (§5.1): fit the closures M1–M5 on GP trajectories, compare on test ones.

    python examples/model_selection.py --iterations 2000 --out out/model_selection

The full study with the paper's settings is ``python -m sb3_twinning.experiments.model_selection``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from sb3_twinning.experiments.model_selection import FitSettings, run


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--iterations", type=int, default=2000, help="ADAM iterations per model")
    parser.add_argument("--trajectories", type=int, default=100, help="database size (20 train, rest test)")
    parser.add_argument("--out", type=Path, default=Path("out/model_selection"))
    args = parser.parse_args()
    rows = run(args.out, n_trajectories=args.trajectories, settings=FitSettings(n_iter=args.iterations))
    print(f"{'model':<6}{'weights':>8}{'rho_x':>8}{'rho_z':>8}{'rho_th':>8}{'test err':>10}")
    for r in rows:
        print(
            f"{r['model']:<6}{r['n_weights']:>8}{r['rho_x']:>8.4f}{r['rho_z']:>8.4f}{r['rho_theta']:>8.4f}{r['test_error']:>10.3f}"
        )
    print(f"figures and table in {args.out}")


if __name__ == "__main__":
    main()
