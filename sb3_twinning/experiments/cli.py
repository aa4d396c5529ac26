"""The ``sb3-twinning`` command: ``train`` one run from a YAML file, ``reproduce`` the paper's studies.

Examples::

    sb3-twinning train --conf hyperparams/rtddpg.yml --episodes 50 --tensorboard-log runs
    sb3-twinning reproduce case1 --seeds 3 --episodes 50 --out out/
    sb3-twinning reproduce all --seeds 25 --episodes 250 --out out/paper   # the paper's scale
"""

from __future__ import annotations

import argparse
import csv
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np

from sb3_twinning.experiments.runner import Job

STUDIES = ("model-selection", "case1", "case2", "case3", "all")


def load_hyperparams(path: Path, env_id: str, action_dim: int) -> dict[str, Any]:
    """Constructor arguments from an rl-zoo3-style YAML file (``n_timesteps`` and ``policy`` included).

    ``policy_kwargs`` may be a ``"dict(...)"`` string as in rl-zoo3; ``noise_type: normal`` with
    ``noise_std`` becomes SB3's ``NormalActionNoise``.

    :param path: YAML file keyed by env id.
    :param env_id: the env id to read.
    :param action_dim: dimension of the env's actions (for the action noise).
    """
    import yaml
    from stable_baselines3.common.noise import NormalActionNoise

    data = yaml.safe_load(Path(path).read_text())
    if env_id not in data:
        raise ValueError(f"{path} has no entry for {env_id!r}; it has {sorted(data)}")
    params = dict(data[env_id])
    if isinstance(params.get("policy_kwargs"), str):
        params["policy_kwargs"] = eval(params["policy_kwargs"], {"__builtins__": {}}, {"dict": dict})  # noqa: S307
    noise_type, noise_std = params.pop("noise_type", None), params.pop("noise_std", None)
    if noise_type not in (None, "normal"):
        raise ValueError(f"noise_type {noise_type!r} is not supported here; use 'normal'")
    if noise_type == "normal":
        params["action_noise"] = NormalActionNoise(
            np.zeros(action_dim), float(noise_std) * np.ones(action_dim)
        )
    if "train_freq" in params and isinstance(params["train_freq"], list):
        params["train_freq"] = tuple(params["train_freq"])
    return params


def train(args: argparse.Namespace) -> None:
    """One RTDDPG (or DDPG) run configured by a YAML file; saves the model and prints the final rewards."""
    import gymnasium as gym
    from stable_baselines3 import DDPG

    from sb3_twinning import RTDDPG
    from sb3_twinning.rtddpg import make_ddpg_baseline

    env = gym.make(args.env)
    params = load_hyperparams(args.conf, args.env, int(env.action_space.shape[0]))
    n_timesteps = int(params.pop("n_timesteps", 7500))
    policy = params.pop("policy", None)
    n_cycles = env.unwrapped.config.n_cycles
    if args.episodes is not None:
        n_timesteps = args.episodes * n_cycles
    common = {"seed": args.seed, "tensorboard_log": args.tensorboard_log, "verbose": args.verbose}
    if args.algo == "ddpg":
        model: DDPG = make_ddpg_baseline(env, **common, **params)
        n_timesteps -= params.get("n_bootstrap_episodes", 5) * n_cycles
    else:
        model = RTDDPG(policy or "RTPolicy", env, **common, **params)
    model.learn(n_timesteps, progress_bar=args.progress_bar, tb_log_name=args.algo)
    rewards = np.array(model.env.envs[0].get_episode_rewards())
    args.save.parent.mkdir(parents=True, exist_ok=True)
    model.save(args.save)
    print(
        f"{args.algo}: {len(rewards)} episodes, first {rewards[0]:.2f}, last-10 mean {rewards[-10:].mean():.2f}"
    )
    print(f"saved {args.save}.zip")


def _model_selection_markdown(folder: Path) -> str | None:
    table = folder / "table.csv"
    if not table.exists():
        return None
    with table.open() as handle:
        rows = list(csv.DictReader(handle))
    lines = ["| model | weights | ρ_x | ρ_z | ρ_θ | test error |", "|---|---|---|---|---|---|"]
    for r in rows:
        rho = [float(r[k]) for k in ("rho_x", "rho_z", "rho_theta")]
        lines.append(
            f"| {r['model']} | {r['n_weights']} | {rho[0]:.4f} | {rho[1]:.4f} | {rho[2]:.4f} | {float(r['test_error']):.3f} |"
        )
    return "\n".join(lines) + "\n"


def case_figures(case: str, results: dict, folder: Path) -> list[Path]:
    """The paper's figures of one case.

    :param case: case name.
    :param results: method → stacked records.
    :param folder: output folder.
    """
    from sb3_twinning.experiments import figures as fig

    number = {"case1": "6a", "case2": "8a", "case3": "11a"}[case]
    paths = [fig.plot_rewards(results, folder / "rewards.png", f"{case}: cumulative reward (Fig. {number})")]
    rt_methods = {m: r for m, r in results.items() if np.any(np.isfinite(r["j_live"]))}
    if rt_methods:
        paths.append(
            fig.plot_fractions(rt_methods, folder / "model_free_and_failure.png", f"{case}: referee")
        )
    for method, rec in rt_methods.items():
        if np.any(rec["live_model_free"] < 1):
            paths.append(
                fig.plot_twin_rewards(
                    rec, folder / f"twin_rewards_{method}.png", f"{case} {method} (Fig. 6b)"
                )
            )
    if case == "case2":
        paths.append(fig.plot_assimilation(rt_methods, folder / "assimilation.png"))
        paths.append(fig.plot_q(results, folder / "q_value.png"))
        for method, rec in rt_methods.items():
            if "buffer_real" in rec and method.startswith("rt"):
                paths.append(
                    fig.plot_buffer_scatter(
                        rec, folder / f"buffer_{method}.png", f"{method}: final buffer (Fig. 9)"
                    )
                )
    best = max(results, key=lambda m: float(np.mean(results[m]["reward"][:, -10:])))
    paths.append(
        fig.plot_flight(
            results[best], folder / f"flight_{best}.png", f"{case} {best}: trained flight (Fig. 7)"
        )
    )
    if case == "case3":
        paths.append(fig.plot_paths(results, folder / "paths.png", "case3: trained x–z paths (Fig. 11d)"))
    return paths


def print_summary(case: str, results: dict, groups: dict[str, str] | None = None) -> None:
    """Print the headline table of one case.

    :param case: case name.
    :param results: method → stacked records.
    :param groups: method → comparison group.
    """
    from sb3_twinning.experiments.report import summary_rows

    print(
        f"\n{case}: {'method':<16} {'seeds':>5} {'final (last 10)':>18} {'mean':>8} {'ep→90%':>7} {'s/ep':>6}"
    )
    for r in summary_rows(results, groups):
        final = f"{r['final_mean']:.2f} ± {r['final_std']:.2f}"
        print(
            f"       {r['method']:<16} {r['seeds']:>5} {final:>18} {r['mean_reward']:>8.2f} {r['episode_90']!s:>7} {r['wall_time_per_episode']:>6.3f}"
        )


def case_notes(case: str, twin_file: Path | None = None) -> list[str]:
    """Findings about a case that explain its results: the accuracy of the offline twin it starts from,
    and for biased drones whether the actions can trim the bias in pitch at all
    (:func:`~sb3_twinning.envs.fwmav.analysis.pitch_authority`).

    :param case: case name.
    :param twin_file: the offline twin file, if the case uses it.
    """
    from sb3_twinning.envs.fwmav.analysis import cop_moment_at_hover, pitch_authority
    from sb3_twinning.envs.fwmav.config import FWMAVConfig
    from sb3_twinning.experiments.cases import CASES, offline_twin_accuracy

    lines = []
    if twin_file is not None and any(
        s.twin_start == "unbiased_offline" for s in CASES.get(case, {}).values()
    ):
        acc = offline_twin_accuracy(twin_file)
        lines.append(
            f"- Offline M3 twin ({twin_file.name}) on 80 fresh GP trajectories of the nominal drone: "
            f"ρ x/z/θ = {acc['rho_x']:.4f} / {acc['rho_z']:.4f} / {acc['rho_theta']:.4f}, test error {acc['test_error']:.3f}."
        )
    for method, spec in CASES.get(case, {}).items():
        if spec.env_kwargs.get("cop_shift"):
            cfg = FWMAVConfig().replace(**spec.env_kwargs)
            authority, bias = pitch_authority(cfg), cop_moment_at_hover(cfg)
            verdict = "cannot" if authority < abs(bias) else "can"
            lines.append(
                f"- {method}: the actions' largest cycle-mean pitch moment is {authority:.2e} N m, the "
                f"{1000 * cfg.cop_shift:.0f} mm centre-of-pressure shift gives {bias:.2e} N m at hover: the policy "
                f"{verdict} trim it within the action bounds (A_off ≤ 0.5° moves the stroke by ≤ 0.4 mm)."
            )
    return lines


def reproduce(args: argparse.Namespace) -> None:
    """Run a study, write per-seed records, figures and ``report.md``, print the summary."""
    from sb3_twinning.experiments import model_selection
    from sb3_twinning.experiments.cases import (
        CASES,
        canonical_jobs,
        comparable_groups,
        job_function,
        write_offline_twin,
    )
    from sb3_twinning.experiments.records import load_case
    from sb3_twinning.experiments.report import write_report
    from sb3_twinning.experiments.runner import run_jobs

    start = time.perf_counter()
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    if args.study in ("model-selection", "all"):
        ms_out = out / "model-selection"
        if not (ms_out / "table.csv").exists():
            model_selection.main(["--out", str(ms_out)])
        print(_model_selection_markdown(ms_out))
    cases = [c for c in CASES if args.study in (c, "all")]
    if cases:
        twin_file = write_offline_twin(out)
        jobs = [Job(c, m, s, args.episodes) for c in cases for m in CASES[c] for s in range(args.seeds)]
        unique, alias = canonical_jobs(jobs)
        fn = job_function(twin_file)
        run_jobs(unique, fn, out, workers=args.workers, backend=args.backend, address=args.address)
        for job, source in alias.items():  # identical training: share the result file
            if not job.path(out).exists():
                job.path(out).parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(source.path(out), job.path(out))
    results, figures = {}, {}
    for case in cases:
        loaded = load_case(out, case, episodes=args.episodes, seeds=range(args.seeds))
        results[case] = {m: r for m, r in loaded.items() if m in CASES[case]}  # not stale extra methods
        figures[case] = case_figures(case, results[case], out / case / "figures")
        print_summary(case, results[case], comparable_groups(case))
    elapsed = time.perf_counter() - start
    notes = {case: case_notes(case, twin_file if cases else None) for case in cases}
    model_sel = _model_selection_markdown(out / "model-selection")
    groups = {case: comparable_groups(case) for case in cases}
    report = write_report(out / "report.md", results, figures, model_sel, elapsed, notes, groups)
    print(f"\nwrote {report} and figures under {out}/<case>/figures in {elapsed / 60:.1f} min")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``sb3-twinning``."""
    parser = argparse.ArgumentParser(
        prog="sb3-twinning", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = parser.add_subparsers(dest="command", required=True)
    tr = sub.add_parser("train", help="one run from an rl-zoo3-style YAML file")
    tr.add_argument("--conf", type=Path, default=Path("hyperparams/rtddpg.yml"), help="hyperparameter YAML")
    tr.add_argument("--algo", choices=("rtddpg", "ddpg"), default="rtddpg")
    tr.add_argument("--env", default="FWMAV-v0")
    tr.add_argument(
        "--episodes", type=int, default=None, help="override n_timesteps (episodes of N_c cycles)"
    )
    tr.add_argument("--seed", type=int, default=0)
    tr.add_argument("--tensorboard-log", default=None)
    tr.add_argument("--save", type=Path, default=Path("out/model"))
    tr.add_argument("--progress-bar", action="store_true")
    tr.add_argument("--verbose", type=int, default=0)
    tr.set_defaults(func=train)
    rp = sub.add_parser("reproduce", help="the paper's studies: per-seed records, figures, report.md")
    rp.add_argument("study", choices=STUDIES)
    rp.add_argument("--seeds", type=int, default=3, help="seeds per method (paper: 25)")
    rp.add_argument("--episodes", type=int, default=50, help="episodes per run (paper: 250)")
    rp.add_argument("--out", type=Path, default=Path("out/reproduce"))
    rp.add_argument("--workers", type=int, default=None, help="parallel seeds (default: all cores)")
    rp.add_argument("--backend", choices=("auto", "ray", "process", "serial"), default="auto")
    rp.add_argument("--address", default=None, help="address of an existing Ray cluster")
    rp.set_defaults(func=reproduce)
    return parser


def main(argv: list[str] | None = None) -> None:
    """Entry point of ``sb3-twinning``.

    :param argv: arguments (default ``sys.argv[1:]``).
    """
    args = build_parser().parse_args(argv)
    if getattr(args, "seeds", 1) < 1 or (getattr(args, "episodes", None) or 6) < 6:
        raise SystemExit("--seeds must be >= 1 and --episodes > 5 (the bootstrap episodes)")
    args.func(args)


if __name__ == "__main__":
    main()
