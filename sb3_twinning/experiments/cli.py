"""The ``sb3-twinning`` command: ``train`` one run from a YAML file, ``reproduce`` the paper's studies.

Examples::

    sb3-twinning train --episodes 50 --tensorboard-log runs        # the packaged rtddpg.yml
    sb3-twinning train --algo ddpg --conf my_ddpg.yml --episodes 50
    sb3-twinning reproduce case1 --seeds 3 --episodes 50 --out out/
    sb3-twinning reproduce case2 --no-side-studies --out out/   # without the ablation and tuned-DDPG runs
    sb3-twinning reproduce all --seeds 25 --episodes 250 --out out/paper   # the paper's scale
    sb3-twinning reproduce pendulum --seeds 10 --out out/               # RT on Pendulum-v1 vs tuned peers
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

import numpy as np

from sb3_twinning.common.atomic import atomic_write
from sb3_twinning.experiments.runner import Job

if TYPE_CHECKING:
    from stable_baselines3 import DDPG

    from sb3_twinning.experiments.case import Case


def fail(message: str) -> NoReturn:
    """Report a bad argument as one line on stderr and exit with status 2 (as argparse does).

    :param message: what is wrong, naming the bad value.
    """
    print(f"sb3-twinning: error: {' '.join(message.split())}", file=sys.stderr)
    raise SystemExit(2)


def train(args: argparse.Namespace) -> None:
    """One RTDDPG (or DDPG) run configured by a YAML file; saves the model and prints the final rewards."""
    import gymnasium as gym

    from sb3_twinning import RTDDPG
    from sb3_twinning.common.baseline import baseline_timesteps, make_ddpg_baseline
    from sb3_twinning.common.defaults import N_BOOTSTRAP
    from sb3_twinning.hyperparams.reader import load_hyperparams

    if args.conf is None:
        from sb3_twinning.hyperparams import default_path

        args.conf = default_path(args.algo)
    if not args.conf.is_file():
        fail(f"--conf {args.conf}: no such file")
    try:
        env = gym.make(args.env)
    except gym.error.Error as exc:
        fail(f"--env {args.env}: {exc}")
    try:
        params = load_hyperparams(args.conf, args.env, int(env.action_space.shape[0]))
    except OSError as exc:
        fail(f"--conf {args.conf}: {exc}")
    except ValueError as exc:  # its message names the file
        fail(str(exc))
    n_timesteps = int(params.pop("n_timesteps", 7500))
    policy = params.pop("policy", None)
    n_cycles = env.unwrapped.config.n_cycles
    if args.episodes is not None:
        n_timesteps = args.episodes * n_cycles
    common = {"seed": args.seed, "tensorboard_log": args.tensorboard_log, "verbose": args.verbose}
    if args.algo == "ddpg":
        model: DDPG = make_ddpg_baseline(env, **common, **params)
        episodes, extra_steps = divmod(n_timesteps, n_cycles)  # a budget of whole episodes has none extra
        n_bootstrap = params.get("n_bootstrap_episodes", N_BOOTSTRAP)
        n_timesteps = baseline_timesteps(episodes, n_cycles, n_bootstrap) + extra_steps
    else:
        model = RTDDPG(policy or "RTPolicy", env, **common, **params)
    model.learn(n_timesteps, progress_bar=args.progress_bar, tb_log_name=args.algo)
    rewards = np.array(model.env.envs[0].get_episode_rewards())
    saved = atomic_write(args.save if args.save.suffix else Path(f"{args.save}.zip"), model.save)
    print(
        f"{args.algo}: {len(rewards)} episodes, first {rewards[0]:.2f}, last-10 mean {rewards[-10:].mean():.2f}"
    )
    print(f"saved {saved}")


def output_folder(out: Path) -> Path:
    """Create ``out`` if needed and check that files can be written there; exit with status 2 if not.

    :param out: the ``--out`` folder.
    """
    if out.exists() and not out.is_dir():
        fail(f"--out {out}: exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=out).close()
    except OSError as exc:
        fail(f"--out {out}: cannot write there ({exc.strerror or exc})")
    return out


def copy_shared(alias: dict[Job, Job], out: Path) -> None:
    """Give each job that trains identically to another (:func:`~sb3_twinning.experiments.cases.canonical_jobs`)
    a copy of that job's result, when it exists; an invalid copy is replaced.

    :param alias: duplicate job → the job whose result it shares.
    :param out: experiment output folder.
    """
    from sb3_twinning.experiments.cases import check_result
    from sb3_twinning.experiments.runner import resume_jobs

    for job in resume_jobs(list(alias), out, check_result):
        source = alias[job].path(out)
        if source.exists():
            atomic_write(job.path(out), lambda handle, source=source: handle.write(source.read_bytes()))


def reproduce(args: argparse.Namespace) -> None:
    """Run a study, write per-seed records, figures and ``report.md``, print the summary.

    The previous ``report.md`` is moved to ``report.previous.md`` first, so that a rerun that stops early
    never leaves a report that looks current; the new one is written (atomically) at the end. Ctrl-C keeps
    every finished seed and exits with status 130; failed jobs exit with status 1 after the others' results
    were written. Rerunning the same command resumes.
    """
    from sb3_twinning.experiments.cases import CASES, canonical_jobs
    from sb3_twinning.experiments.runner import InvalidResult, JobsFailed

    start = time.perf_counter()
    out = output_folder(args.out)
    if args.study == "pendulum":
        reproduce_pendulum(args, out)
        return
    if (out / "report.md").exists():
        os.replace(out / "report.md", out / "report.previous.md")
    cases = [case for name, case in CASES.items() if args.study in (name, "all")]
    jobs = [
        Job(c.name, m, s, args.episodes)
        for c in cases
        for m in c.run_methods(args.side_studies)
        for s in range(args.seeds)
    ]
    unique, alias = canonical_jobs(jobs)
    try:
        run_study(args, out, unique, alias)
        report_study(args, out, cases, alias, start)
    except KeyboardInterrupt:
        written = sum(job.path(out).exists() for job in jobs)
        print(
            f"interrupted: {written} of {len(jobs)} seeds written; rerun the same command to resume",
            file=sys.stderr,
        )
        raise SystemExit(130) from None
    except (JobsFailed, InvalidResult) as exc:
        print(f"sb3-twinning: {exc}\nrerun the same command to redo the failed seeds", file=sys.stderr)
        raise SystemExit(1) from None


def reproduce_pendulum(args: argparse.Namespace, out: Path) -> None:
    """``reproduce pendulum``: RTDDPG and RTTD3 against rl-zoo3's tuned DDPG, TD3 and SAC on Pendulum-v1
    (:mod:`sb3_twinning.experiments.pendulum`), through the same runner; ``OUT/pendulum/report.md``.

    :param args: the ``reproduce`` arguments (``--steps`` is the budget; ``--episodes`` is not used).
    :param out: experiment output folder.
    """
    from sb3_twinning.experiments import pendulum
    from sb3_twinning.experiments.runner import InvalidResult, JobsFailed

    report = out / "pendulum" / "report.md"
    if report.exists():
        os.replace(report, report.with_name("report.previous.md"))
    try:
        path = pendulum.run_study(out, args.seeds, args.steps, args.workers, args.backend, args.address)
    except KeyboardInterrupt:
        jobs = pendulum.jobs(args.seeds, args.steps or pendulum.budget())
        written = sum(job.path(out).exists() for job in jobs)
        print(f"interrupted: {written} of {len(jobs)} seeds written; rerun the same command to resume",
              file=sys.stderr)  # fmt: skip
        raise SystemExit(130) from None
    except (JobsFailed, InvalidResult, ImportError) as exc:
        print(f"sb3-twinning: {exc}", file=sys.stderr)
        raise SystemExit(1) from None
    print(f"\nwrote {path}")


def run_study(args: argparse.Namespace, out: Path, unique: list[Job], alias: dict[Job, Job]) -> None:
    """The model selection (if asked for and not done) and the jobs without a valid result.

    :param args: the ``reproduce`` arguments.
    :param out: experiment output folder.
    :param unique: the jobs to train.
    :param alias: duplicate job → the job whose result it shares (copied, also when interrupted).
    """
    from sb3_twinning.experiments import model_selection
    from sb3_twinning.experiments.cases import check_result, job_function, write_offline_twin
    from sb3_twinning.experiments.report import model_selection_markdown
    from sb3_twinning.experiments.runner import run_jobs

    if args.study in ("model-selection", "all"):
        ms_out = out / "model-selection"
        if not (ms_out / "table.csv").exists():
            model_selection.main(["--out", str(ms_out)])
        print(model_selection_markdown(ms_out))
    if not unique:
        return
    fn = job_function(write_offline_twin(out))
    try:
        run_jobs(unique, fn, out, workers=args.workers, backend=args.backend, address=args.address,
                 check=check_result)  # fmt: skip
    finally:
        copy_shared(alias, out)


def report_study(
    args: argparse.Namespace, out: Path, cases: list[Case], alias: dict[Job, Job], start: float
) -> None:
    """Figures, the printed summary and ``report.md`` of the study's results.

    :param args: the ``reproduce`` arguments.
    :param out: experiment output folder.
    :param cases: the cases run.
    :param alias: duplicate job → the job whose result it shares (its training time is counted once).
    :param start: ``time.perf_counter()`` when the command started.
    """
    from sb3_twinning.experiments.cases import CASES, OFFLINE_TWIN
    from sb3_twinning.experiments.figures import case_figures, study_figures
    from sb3_twinning.experiments.records import load_case
    from sb3_twinning.experiments.report import (
        compute_time,
        model_selection_markdown,
        print_summary,
        write_report,
    )

    results, figures, studies = {}, {}, {}
    for case in cases:
        loaded = load_case(out, case.name, episodes=args.episodes, seeds=range(args.seeds))
        run = case.run_methods(args.side_studies)
        results[case.name] = {m: r for m, r in loaded.items() if m in run}  # not stale or unasked methods
        folder = out / case.name / "figures"
        figures[case.name] = case_figures(case, results[case.name], folder)
        studies[case.name] = study_figures(case, results[case.name], folder)
        print_summary(case, results[case.name])
    twin_file = out / OFFLINE_TWIN if cases else None
    notes = {case.name: case.notes(twin_file) for case in cases}
    model_sel = model_selection_markdown(out / "model-selection")
    training = compute_time(results, {(j.case, j.method, j.seed) for j in alias})
    elapsed = time.perf_counter() - start
    report = write_report(
        out / "report.md", results, figures, CASES, model_sel, elapsed, notes, training, studies
    )
    print(
        f"\nwrote {report} and figures under {out}/<case>/figures in {elapsed / 60:.1f} min "
        f"(training time of the results: {training / 60:.1f} min)"
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``sb3-twinning`` (the studies: model selection, the cases of ``CASES``, all)."""
    from sb3_twinning.experiments.cases import CASES

    parser = argparse.ArgumentParser(
        prog="sb3-twinning", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = parser.add_subparsers(dest="command", required=True)
    tr = sub.add_parser("train", help="one run from an rl-zoo3-style YAML file")
    tr.add_argument(
        "--conf", type=Path, default=None, help="hyperparameter YAML (default: the packaged <algo>.yml)"
    )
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
    rp.add_argument("study", choices=("model-selection", *CASES, "all", "pendulum"))
    rp.add_argument("--seeds", type=int, default=3, help="seeds per method (paper: 25)")
    rp.add_argument("--episodes", type=int, default=50, help="episodes per run (paper: 250)")
    rp.add_argument(
        "--steps", type=int, default=None, help="pendulum only: env steps per run (default: rl-zoo3's 20000)"
    )
    rp.add_argument("--out", type=Path, default=Path("out/reproduce"))
    rp.add_argument("--workers", type=int, default=None, help="parallel seeds (default: all cores)")
    rp.add_argument("--backend", choices=("auto", "ray", "process", "serial"), default="auto")
    rp.add_argument("--address", default=None, help="address of an existing Ray cluster")
    rp.add_argument(
        "--side-studies",
        "--ablation",
        dest="side_studies",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="run the cases' side studies too and report each in a section of its own: case 2's ablation "
        "(model-based only without the GP bootstrap and from a 100x wider twin start) and, in cases 1 and 2, "
        "the DDPG baseline and RT with the tuned DDPG settings (hyperparams/ddpg_tuned.yml) next to the "
        "paper's; default: on",
    )
    rp.set_defaults(func=reproduce)
    return parser


def main(argv: list[str] | None = None) -> None:
    """Entry point of ``sb3-twinning``.

    :param argv: arguments (default ``sys.argv[1:]``).
    """
    from sb3_twinning.common.defaults import N_BOOTSTRAP

    args = build_parser().parse_args(argv)
    if getattr(args, "seeds", 1) < 1:
        fail(f"--seeds {args.seeds}: must be >= 1")
    if getattr(args, "workers", None) is not None and args.workers < 1:
        fail(f"--workers {args.workers}: must be >= 1")
    if getattr(args, "episodes", None) is not None and args.episodes <= N_BOOTSTRAP:
        fail(f"--episodes {args.episodes}: must exceed the {N_BOOTSTRAP} bootstrap episodes")
    args.func(args)


if __name__ == "__main__":
    main()
