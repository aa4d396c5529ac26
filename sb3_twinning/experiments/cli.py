"""sb3-twinning: reinforcement twinning for Stable-Baselines3, from the shell.

  train      one run of any registered algorithm on any env, configured by an rl-zoo3-style YAML file
  reproduce  a study (the paper's cases, the comparisons with rl-zoo3's peers, the benchmark suite): one record per method
             and seed, figures and report.md; a rerun reuses the valid records it finds (--fresh: none)
  revalidate the best trials of a tuning study on seeds it never saw, before one is picked (docs/tuning.md)

Examples:
  sb3-twinning train --episodes 50 --tensorboard-log runs    # RTDDPG on FWMAV-v0, the packaged rtddpg.yml
  sb3-twinning train --algo rttd3 --env Pendulum-v1 --steps 20000
  sb3-twinning train --algo ddpg --conf my_ddpg.yml --episodes 50 --save out/ddpg --overwrite
  sb3-twinning reproduce case1 --seeds 3 --episodes 50 --out out/
  sb3-twinning reproduce case2 --no-side-studies --out out/    # without the ablation and tuned-DDPG runs
  sb3-twinning reproduce case1 --fresh --out out/              # train every run again after a code change
  sb3-twinning reproduce all --seeds 25 --episodes 250 --out out/paper   # the paper's scale
  sb3-twinning reproduce pendulum --seeds 10 --out out/        # RT on Pendulum-v1 vs tuned peers
  sb3-twinning reproduce suite --out out/                      # three envs, RT vs DDPG/TD3/SAC (hours; resumable)
  sb3-twinning revalidate --storage sqlite:///tune.db --study-name rtddpg-fwmav --algo rtddpg --out out/
"""

from __future__ import annotations

import argparse
import itertools
import os
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from sb3_twinning.algorithms import ALGORITHMS
from sb3_twinning.common.atomic import atomic_write, non_folder_entry
from sb3_twinning.experiments.runner import Job

if TYPE_CHECKING:
    from sb3_twinning.experiments.case import Case
    from sb3_twinning.experiments.report import RunCounts
    from sb3_twinning.experiments.runner import JobFunction
    from sb3_twinning.experiments.study import Study, StudyJobs

#: What ``reproduce`` trains a job with: None is the studies' own (:func:`~sb3_twinning.experiments.study.run_job`);
#: the tests put a picklable function of synthetic records here.
JOB_FUNCTION: JobFunction | None = None
#: Seeds per method of ``reproduce`` without ``--seeds`` (a comparison has its own: :attr:`Comparison.seeds`).
DEFAULT_SEEDS = 3


def fail(message: str) -> NoReturn:
    """Report a bad argument as one line on stderr and exit with status 2 (as argparse does).

    :param message: what is wrong, naming the bad value.
    """
    print(f"sb3-twinning: error: {' '.join(message.split())}", file=sys.stderr)
    raise SystemExit(2)


def _train_arguments(args: argparse.Namespace, env: Any) -> dict[str, Any]:
    """The YAML entry of ``--env`` in ``--conf`` (or the algorithm's shipped file; none there: {})."""
    from sb3_twinning.hyperparams.reader import load_hyperparams, read_entry

    entry = ALGORITHMS[args.algo]
    conf = args.conf
    if conf is None and entry.hyperparams is not None:
        from sb3_twinning.hyperparams import default_path

        conf = default_path(entry.hyperparams)
        try:
            read_entry(conf, args.env)
        except ValueError:  # the shipped file has no entry for this env: the defaults
            print(f"{args.algo}: no shipped settings for {args.env} in {conf.name}; using the defaults")
            return {}
        except OSError as exc:
            fail(f"{conf}: {exc}")
    if conf is None:
        return {}
    if not conf.is_file():
        fail(f"--conf {conf}: no such file")
    try:
        return load_hyperparams(conf, args.env, int(env.action_space.shape[0]))
    except OSError as exc:
        fail(f"--conf {conf}: {exc}")
    except ValueError as exc:  # its message names the file
        fail(str(exc))


class ProgressLines(BaseCallback):
    """A line on stdout at every tenth of the run: env steps done, episodes finished, the last episode's return;
    steps and episodes are counted from the start of this ``learn`` (not the model's earlier steps).

    :param name: what trains (the line's prefix).
    """

    def __init__(self, name: str) -> None:
        super().__init__()
        self.name = name
        self.start = 0
        self.total = 0
        self.episodes = 0
        self.last: float | None = None
        self.tenth = 0

    def _on_training_start(self) -> None:
        self.start = self.model.num_timesteps  # e.g. a baseline's pre-filled bootstrap steps
        self.total = int(self.locals["total_timesteps"]) - self.start

    def _on_step(self) -> bool:
        for info in self.locals.get("infos", []):
            if "episode" in info:  # SB3's Monitor closes an episode
                self.episodes += 1
                self.last = float(info["episode"]["r"])
        done = self.model.num_timesteps - self.start
        if self.total and done * 10 >= (self.tenth + 1) * self.total:
            self.tenth = min(10, done * 10 // self.total)
            episodes = f"{self.episodes} episode{'' if self.episodes == 1 else 's'}"
            last = "" if self.last is None else f", last episode return {self.last:.2f}"
            print(f"{self.name}: {done}/{self.total} steps, {episodes}{last}", flush=True)
        return True


def _save_path(args: argparse.Namespace) -> Path:
    """Where ``train`` saves the model (``--save``, ``.zip`` added); exit with status 2 if a file is there
    and ``--overwrite`` was not given."""
    path = args.save if args.save.suffix else Path(f"{args.save}.zip")
    if path.exists() and not args.overwrite:
        fail(f"--save {path}: exists; give --overwrite to replace it, or another --save")
    return path


def train(args: argparse.Namespace) -> None:
    """One run of ``--algo`` on ``--env`` configured by a YAML file; saves the model, prints the final rewards."""
    import gymnasium as gym

    from sb3_twinning.common.baseline import episode_length
    from sb3_twinning.common.rt_env import check_rt_spaces
    from sb3_twinning.tuning import model_class

    entry = ALGORITHMS[args.algo]
    save = _save_path(args)
    try:
        env = gym.make(args.env)
    except gym.error.Error as exc:
        fail(f"--env {args.env}: {exc}")
    try:
        check_rt_spaces(env, entry.cls.__name__)
    except ValueError as exc:
        fail(f"--env {args.env}: {exc}")
    params = _train_arguments(args, env)
    n_timesteps = params.pop("n_timesteps", None)
    policy = params.pop("policy", "RTPolicy" if entry.is_rt else "MlpPolicy")
    common = {"seed": args.seed, "tensorboard_log": args.tensorboard_log, "verbose": args.verbose}
    try:
        model = model_class(entry.cls, params)(policy, env, **common, **params)
    except (
        ValueError,
        TypeError,
        KeyError,
        AssertionError,
        RuntimeError,
        ImportError,
        gym.error.Error,
    ) as exc:
        # a bad setting, as the constructors (SB3's, torch's layers, the twin's) report it: one line, no traceback
        fail(f"{entry.cls.__name__} on {args.env}: {type(exc).__name__}: {exc}")
    bootstrap = int(getattr(model, "n_bootstrap_episodes", 0))  # RT's, or those a baseline played when built
    if args.steps is not None:
        n_timesteps = args.steps
    elif args.episodes is not None:
        if args.episodes <= bootstrap:
            fail(f"--episodes {args.episodes}: must exceed the {bootstrap} bootstrap episodes")
        prefilled = bootstrap if entry.prefills_bootstrap else 0
        n_timesteps = (args.episodes - prefilled) * episode_length(model)
    if n_timesteps is None and not entry.is_rt:
        fail(f"--algo {args.algo} on {args.env}: give --steps or --episodes (no n_timesteps in its settings)")
    bar = sys.stderr.isatty() if args.progress_bar is None else args.progress_bar
    budget = "the algorithm's default budget" if n_timesteps is None else f"{n_timesteps} env steps"
    print(f"{args.algo}: training on {args.env} for {budget}", flush=True)
    callback = None if bar else ProgressLines(args.algo)
    model.learn(n_timesteps, callback=callback, progress_bar=bar, tb_log_name=args.algo)
    rewards = np.array(model.env.envs[0].get_episode_rewards())
    saved = atomic_write(save, model.save)
    first = (
        f"first {rewards[0]:.2f}, last-10 mean {rewards[-10:].mean():.2f}" if len(rewards) else "no episode"
    )
    print(f"{args.algo}: {len(rewards)} episodes, {first}")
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


def copy_shared(alias: dict[Job, Job], out: Path, jobs: StudyJobs) -> None:
    """Give each job that trains identically to another (:func:`~sb3_twinning.experiments.study.canonical_jobs`)
    a copy of that job's result, when it exists; an invalid copy is replaced.

    :param alias: duplicate job → the job whose result it shares.
    :param out: experiment output folder.
    :param jobs: the studies' job function and check.
    """
    from sb3_twinning.experiments.runner import resume_jobs

    for job in resume_jobs(list(alias), out, jobs.check):
        source = alias[job].path(out)
        if source.exists():
            atomic_write(job.path(out), lambda handle, source=source: handle.write(source.read_bytes()))


def _interrupted(jobs: list[Job], out: Path) -> NoReturn:
    written = sum(job.path(out).exists() for job in jobs)
    print(
        f"interrupted: {written} of {len(jobs)} seeds written; rerun the same command to resume",
        file=sys.stderr,
    )
    raise SystemExit(130) from None


def reproduce(args: argparse.Namespace) -> None:
    """Run a study, write per-seed records, figures and ``report.md``, print the summary.

    The previous ``report.md`` is moved to ``report.previous.md`` first, so that a rerun that stops early
    never leaves a report that looks current; the new one is written (atomically) at the end. Ctrl-C keeps
    every finished seed and exits with status 130; failed jobs exit with status 1 after the others' results
    were written. Rerunning the same command resumes.
    """
    from sb3_twinning.experiments.comparison import COMPARISONS
    from sb3_twinning.experiments.paper import CASES
    from sb3_twinning.experiments.runner import InvalidResult, JobsFailed
    from sb3_twinning.experiments.study import StudyJobs, canonical_jobs

    start = time.perf_counter()
    out = output_folder(args.out)
    if args.study in COMPARISONS or args.study == "suite":
        reproduce_comparison(args, out)
        return
    args.seeds = args.seeds or DEFAULT_SEEDS
    if (out / "report.md").exists():
        os.replace(out / "report.md", out / "report.previous.md")
    cases = [case for name, case in CASES.items() if args.study in (name, "all")]
    studies: dict[str, Study] = {case.name: case.study for case in cases}
    jobs = [
        job
        for c in cases
        for job in c.study.jobs(args.seeds, args.episodes, c.run_methods(args.side_studies))
    ]
    unique, alias = canonical_jobs(jobs, studies)
    study_jobs = StudyJobs(studies, JOB_FUNCTION)
    if args.fresh:
        with_selection = args.study in ("model-selection", "all")
        start_fresh(jobs, out, [out / "model-selection"] if with_selection else [])
    runs = count_runs(unique, out, study_jobs)
    try:
        run_study(args, out, unique, alias, study_jobs)
        report_study(args, out, cases, alias, start, runs)
    except KeyboardInterrupt:
        _interrupted(jobs, out)
    except (JobsFailed, InvalidResult) as exc:
        print(f"sb3-twinning: {exc}\nrerun the same command to redo the failed seeds", file=sys.stderr)
        raise SystemExit(1) from None
    except ImportError as exc:  # e.g. --backend ray without the [ray] extra
        fail(str(exc))


def count_runs(jobs: Sequence[Job], out: Path, study_jobs: StudyJobs) -> RunCounts:
    """How many of ``jobs`` have a valid record in ``out`` already (the runner reuses them) and how many will
    be trained now; said on stdout.

    :param jobs: the runs to do (one per distinct training).
    :param out: experiment output folder.
    :param study_jobs: the studies' result check (the runner's).
    """
    from sb3_twinning.experiments.report import RunCounts
    from sb3_twinning.experiments.runner import pending_jobs

    pending = len(pending_jobs(jobs, out, study_jobs.check))
    counts = RunCounts(len(jobs) - pending, pending, out)
    if counts.reused:
        print(
            f"sb3-twinning: reusing {counts.reused} of {len(jobs)} runs from {out} (from an earlier invocation; "
            f"--fresh trains them again); running {counts.ran}",
            flush=True,
        )
    return counts


def start_fresh(jobs: Sequence[Job], out: Path, extra: Sequence[Path] = ()) -> Path | None:
    """``--fresh``: move the records of ``jobs`` (and the ``extra`` files or folders) that exist into a new
    folder ``OUT/earlier-<date>-<time>/``, under the same relative paths (nothing is deleted); say so. What
    is below a symlink in place of a folder is not in ``OUT`` and stays (the runner moves the link aside).

    :param jobs: the invocation's jobs.
    :param out: experiment output folder.
    :param extra: other results of the invocation below ``out`` (the model selection's folder).
    :return: the folder they were moved to, or None if there was nothing to move.
    """
    found = [
        p
        for p in (*(job.path(out) for job in jobs), *extra)
        if os.path.lexists(p) and non_folder_entry(out, p) is None  # not below a symlink: that is not ours
    ]
    if not found:
        return None
    stamp = time.strftime("%Y%m%d-%H%M%S")
    for i in itertools.count():
        aside = out / f"earlier-{stamp}{f'-{i}' if i else ''}"
        try:
            aside.mkdir()
            break
        except FileExistsError:
            continue
    for path in found:
        target = aside / path.relative_to(out)
        target.parent.mkdir(parents=True, exist_ok=True)
        os.replace(path, target)
    print(f"sb3-twinning: --fresh: moved {len(found)} earlier results to {aside} (delete it when not needed)")
    return aside


def reproduce_comparison(args: argparse.Namespace, out: Path) -> None:
    """``reproduce pendulum`` or ``reproduce suite``: RT against its peers on envs beyond the drone
    (:mod:`sb3_twinning.experiments.comparison`), every comparison's seeds through one run of the runner;
    ``OUT/<name>/report.md`` per comparison, and for the suite ``OUT/suite-report.md`` with its goals and cost.

    :param args: the ``reproduce`` arguments (``--steps`` replaces every comparison's budget, ``--seeds``
        its own seeds; ``--episodes`` is not used).
    :param out: experiment output folder.
    """
    from sb3_twinning.experiments.comparison import COMPARISONS, SUITE, write_report, write_suite_report
    from sb3_twinning.experiments.runner import InvalidResult, JobsFailed
    from sb3_twinning.experiments.study import StudyJobs

    start = time.perf_counter()
    comparisons = SUITE if args.study == "suite" else (COMPARISONS[args.study],)
    sizes = {c.name: (args.seeds or c.seeds, c.study.budget_of(args.steps).amount) for c in comparisons}
    for comparison in comparisons:
        report = out / comparison.name / "report.md"
        if report.exists():
            os.replace(report, report.with_name("report.previous.md"))
    jobs = [job for c in comparisons for job in c.study.jobs(*sizes[c.name])]
    study_jobs = StudyJobs({c.name: c.study for c in comparisons}, JOB_FUNCTION)
    if args.fresh:
        start_fresh(jobs, out)
    runs = count_runs(jobs, out, study_jobs)
    try:
        train_jobs(jobs, study_jobs, out, args)
        paths = [write_report(c, out, *sizes[c.name], runs) for c in comparisons]
        if args.study == "suite":
            paths.append(write_suite_report(comparisons, out, sizes, runs, time.perf_counter() - start))
    except KeyboardInterrupt:
        _interrupted(jobs, out)
    except (JobsFailed, InvalidResult) as exc:
        print(f"sb3-twinning: {exc}", file=sys.stderr)
        raise SystemExit(1) from None
    except ImportError as exc:  # the peers' rl-zoo3 files, MuJoCo, or Ray, not installed
        fail(str(exc))
    print(f"\n{runs}\nwrote {', '.join(map(str, paths))}")


def train_jobs(jobs: Sequence[Job], study_jobs: StudyJobs, out: Path, args: argparse.Namespace) -> None:
    """Train the jobs without a valid result in ``out`` where the command's runner options say
    (``--workers``, ``--backend``, ``--address``).

    :param jobs: the jobs.
    :param study_jobs: the studies' job function and check.
    :param out: experiment output folder.
    :param args: the command's arguments.
    """
    from sb3_twinning.experiments.runner import run_jobs

    run_jobs(
        list(jobs),
        study_jobs,
        out,
        workers=args.workers,
        backend=args.backend,
        address=args.address,
        check=study_jobs.check,
    )


def revalidate(args: argparse.Namespace) -> None:
    """``revalidate``: the top trials of an Optuna study on unseen seeds, ranked on the final reward
    (:mod:`sb3_twinning.experiments.revalidation`); resumable as ``reproduce`` is.

    :param args: the ``revalidate`` arguments.
    """
    from sb3_twinning.experiments.records import load_method
    from sb3_twinning.experiments.revalidation import (
        revalidation_rows,
        revalidation_study,
        top_trials,
        write_revalidation,
    )
    from sb3_twinning.experiments.runner import InvalidResult, JobsFailed
    from sb3_twinning.experiments.study import StudyJobs

    out = output_folder(args.out)
    try:
        trials = top_trials(args.storage, args.study_name, args.top)
        study = revalidation_study(args.algo, args.study_name, trials, args.episodes)
    except (ValueError, ImportError) as exc:  # no such study or no complete trial; no Optuna
        fail(str(exc))
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    print(
        f"sb3-twinning: re-validating trials {', '.join(str(t.number) for t in trials)} of {args.study_name!r} "
        f"(values {', '.join(f'{t.value:.2f}' for t in trials)}) on seeds {seeds[0]} … {seeds[-1]}",
        flush=True,
    )
    jobs = study.jobs(args.seeds, args.episodes, first_seed=args.first_seed)
    study_jobs = StudyJobs({study.name: study}, JOB_FUNCTION)
    runs = count_runs(jobs, out, study_jobs)
    try:
        train_jobs(jobs, study_jobs, out, args)
    except KeyboardInterrupt:
        _interrupted(jobs, out)
    except (JobsFailed, InvalidResult) as exc:
        print(f"sb3-twinning: {exc}\nrerun the same command to redo the failed seeds", file=sys.stderr)
        raise SystemExit(1) from None
    except ImportError as exc:
        fail(str(exc))
    folder = out / study.name
    results = {m: load_method(folder / m, args.episodes, seeds) for m in study.methods}
    path = write_revalidation(
        out / study.name, args.study_name, args.storage, revalidation_rows(trials, results)
    )
    print(f"\n{runs}\n{path.read_text()}wrote {path}")


def run_study(
    args: argparse.Namespace, out: Path, unique: list[Job], alias: dict[Job, Job], study_jobs: StudyJobs
) -> None:
    """The model selection (if asked for and not done) and the jobs without a valid result.

    :param args: the ``reproduce`` arguments.
    :param out: experiment output folder.
    :param unique: the jobs to train.
    :param alias: duplicate job → the job whose result it shares (copied, also when interrupted).
    :param study_jobs: the studies' job function and check.
    """
    from sb3_twinning.common.atomic import real_folder
    from sb3_twinning.experiments import model_selection
    from sb3_twinning.experiments.report import model_selection_markdown

    if args.study in ("model-selection", "all"):
        ms_out = real_folder(out, "model-selection")
        if model_selection_markdown(ms_out) is not None:
            print(f"sb3-twinning: reusing the model selection in {ms_out} (--fresh runs it again)")
        else:
            model_selection.main(["--out", str(ms_out)])
        print(model_selection_markdown(ms_out))
    if not unique:
        return
    try:
        train_jobs(unique, study_jobs, out, args)
    finally:
        copy_shared(alias, out, study_jobs)


def report_study(
    args: argparse.Namespace,
    out: Path,
    cases: list[Case],
    alias: dict[Job, Job],
    start: float,
    runs: RunCounts,
) -> None:
    """Figures, the printed summary and ``report.md`` of the study's results.

    :param args: the ``reproduce`` arguments.
    :param out: experiment output folder.
    :param cases: the cases run.
    :param alias: duplicate job → the job whose result it shares (its training time is counted once).
    :param start: ``time.perf_counter()`` when the command started.
    :param runs: the runs reused from disk and those trained now.
    """
    from sb3_twinning.experiments.figures import case_figures, study_figures
    from sb3_twinning.experiments.paper import CASES
    from sb3_twinning.experiments.records import load_case
    from sb3_twinning.experiments.report import (
        compute_time,
        duration_text,
        model_selection_markdown,
        print_summary,
        write_report,
    )

    results, figures, studies = {}, {}, {}
    for case in cases:
        run = case.run_methods(args.side_studies)
        loaded = load_case(
            out, case.name, episodes=args.episodes, seeds=range(args.seeds), methods=case.methods
        )
        results[case.name] = {m: r for m, r in loaded.items() if m in run}  # not stale or unasked methods
        figures[case.name] = case_figures(case, results[case.name], out)
        studies[case.name] = study_figures(case, results[case.name], out)
        print_summary(case, results[case.name])
    notes = {case.name: case.notes() for case in cases}
    model_sel = model_selection_markdown(out / "model-selection")
    training = compute_time(results, {(j.study, j.method, j.seed) for j in alias})
    elapsed = time.perf_counter() - start
    report = write_report(
        out / "report.md", results, figures, CASES, model_sel, elapsed, notes, training, studies, runs
    )
    print(
        f"\n{runs}\nwrote {report} and figures under {out}/<case>/figures in {duration_text(elapsed)} "
        f"(training time of the results: {duration_text(training)})"
    )


class HelpFormatter(argparse.HelpFormatter):
    """``--help`` ends every option's help with its default (``(default: …)``), unless the help already says
    it or there is none to say (None, False)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        unsaid = action.default is None or action.default is False or action.default is argparse.SUPPRESS
        if "default" in text or unsaid or not action.option_strings:
            return text
        return f"{text} (default: %(default)s)"


class CommandHelpFormatter(argparse.RawDescriptionHelpFormatter, HelpFormatter):
    """:class:`HelpFormatter` that keeps the line breaks of the description (the command's overview)."""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``sb3-twinning`` (the studies: model selection, the cases of ``CASES``, all,
    the comparisons)."""
    from sb3_twinning.experiments.comparison import COMPARISONS
    from sb3_twinning.experiments.paper import CASES
    from sb3_twinning.experiments.revalidation import FIRST_SEED, TUNED_METHODS

    parser = argparse.ArgumentParser(
        prog="sb3-twinning", description=__doc__, formatter_class=CommandHelpFormatter
    )
    sub = parser.add_subparsers(dest="command", required=True)
    about = "one run of an algorithm on an env, configured by an rl-zoo3-style YAML file; saves the model"
    tr = sub.add_parser("train", help=about, description=about, formatter_class=HelpFormatter)
    tr.add_argument(
        "--conf",
        type=Path,
        default=None,
        help="hyperparameter YAML (default: the algorithm's packaged file, if it has an entry for --env)",
    )
    tr.add_argument("--algo", choices=tuple(ALGORITHMS), default="rtddpg", help="the algorithm")
    tr.add_argument("--env", default="FWMAV-v0", help="a registered gymnasium env id with Box spaces")
    budget = tr.add_mutually_exclusive_group()
    budget.add_argument(
        "--episodes",
        type=int,
        default=None,
        help="episodes in all, GP bootstrap included (default: n_timesteps)",
    )
    budget.add_argument(
        "--steps", type=int, default=None, help="env steps (default: n_timesteps of the YAML)"
    )
    tr.add_argument("--seed", type=int, default=0, help="random seed")
    tr.add_argument(
        "--tensorboard-log",
        default=None,
        help="TensorBoard log folder (default: none); runs are named by --algo",
    )
    tr.add_argument(
        "--save", type=Path, default=Path("out/model"), help="model file, .zip added if no suffix"
    )
    tr.add_argument(
        "--overwrite", action="store_true", help="replace an existing --save file (default: refuse)"
    )
    tr.add_argument(
        "--progress-bar",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="SB3's progress bar (default: on when stderr is a terminal; off: a line at every tenth of the run)",
    )
    tr.add_argument("--verbose", type=int, default=0, help="SB3 verbosity: 0, 1 or 2")
    tr.set_defaults(func=train)
    about = (
        "run a study: one record per method and seed in OUT/<study>/<method>/, figures and OUT/report.md; "
        "valid records of an earlier invocation are reused (said on stdout and in the report)"
    )
    rp = sub.add_parser("reproduce", help=about, description=about, formatter_class=HelpFormatter)
    rp.add_argument(
        "study",
        choices=("model-selection", *CASES, "all", *COMPARISONS, "suite"),
        help="model-selection (paper §5.1), a paper case (§5.2–5.4), all of them, a comparison with "
        "rl-zoo3's tuned peers (pendulum; pendulum-mb: the model-based options), or the benchmark suite "
        "(suite: Pendulum-v1, MountainCarContinuous-v0, InvertedPendulum-v5; each env also on its own)",
    )
    rp.add_argument(
        "--seeds",
        type=int,
        default=None,
        help=f"seeds per method; a claim needs 3 to be judged, the paper ran 25 (default: {DEFAULT_SEEDS}; "
        "the suite: 10 on Pendulum-v1, 5 on the others)",
    )
    rp.add_argument(
        "--episodes",
        type=int,
        default=50,
        help="episodes per run of a case, GP bootstrap included; paper: 250",
    )
    rp.add_argument(
        "--steps", type=int, default=None, help="comparisons only: env steps per run (default: the study's)"
    )
    rp.add_argument(
        "--out", type=Path, default=Path("out/reproduce"), help="output folder, created if needed"
    )
    rp.add_argument(
        "--fresh",
        action="store_true",
        help="train every run again: first move this invocation's earlier records to OUT/earlier-<date>-<time>/ "
        "(default: reuse the valid ones)",
    )
    _runner_options(rp)
    rp.add_argument(
        "--side-studies",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="also run the cases' side studies, each reported in a section of its own: case 2's ablation "
        "(model-based only without the GP bootstrap and from a 100x wider twin start) and, in cases 1 and 2, "
        "the DDPG baseline and RT with the tuned DDPG settings (hyperparams/ddpg_tuned.yml), and RT (and "
        "model-based only) with the generic model-based update (default: on)",
    )
    rp.set_defaults(func=reproduce)
    about = (
        "re-run the top trials of an rl-zoo3 Optuna study as the paper's case-1 method they tune, on seeds the "
        "study never saw, and rank them on the final reward: OUT/revalidate-<study>/revalidation.md (resumable)"
    )
    rv = sub.add_parser("revalidate", help=about, description=about, formatter_class=HelpFormatter)
    rv.add_argument("--storage", required=True, help="the study's Optuna storage URL, e.g. sqlite:///tune.db")
    rv.add_argument("--study-name", required=True, help="the study's name")
    rv.add_argument(
        "--algo", choices=tuple(TUNED_METHODS), required=True, help="the algorithm the study tuned"
    )
    rv.add_argument("--top", type=int, default=3, help="how many of the best complete trials")
    rv.add_argument("--seeds", type=int, default=5, help="seeds per trial")
    rv.add_argument("--first-seed", type=int, default=FIRST_SEED, help="the first seed (the paper's: 0 … 24)")
    rv.add_argument("--episodes", type=int, default=250, help="episodes per run, GP bootstrap included")
    rv.add_argument(
        "--out", type=Path, default=Path("out/revalidate"), help="output folder, created if needed"
    )
    _runner_options(rv)
    rv.set_defaults(func=revalidate)
    return parser


def _runner_options(parser: argparse.ArgumentParser) -> None:
    """``--workers``, ``--backend`` and ``--address``: where a study's seeds run.

    :param parser: a study command's parser.
    """
    parser.add_argument("--workers", type=int, default=None, help="parallel seeds (default: all cores)")
    parser.add_argument(
        "--backend",
        choices=("auto", "ray", "process", "serial"),
        default="auto",
        help="where seeds run: auto is Ray if installed (the [ray] extra), else a process pool; serial for one "
        "worker",
    )
    parser.add_argument(
        "--address", default=None, help="address of an existing Ray cluster (implies --backend ray)"
    )


def main(argv: list[str] | None = None) -> None:
    """Entry point of ``sb3-twinning``.

    :param argv: arguments (default ``sys.argv[1:]``).
    """
    from sb3_twinning.common.defaults import N_BOOTSTRAP

    args = build_parser().parse_args(argv)
    if getattr(args, "seeds", None) is not None and args.seeds < 1:
        fail(f"--seeds {args.seeds}: must be >= 1")
    if getattr(args, "workers", None) is not None and args.workers < 1:
        fail(f"--workers {args.workers}: must be >= 1")
    if args.command in ("reproduce", "revalidate") and args.episodes <= N_BOOTSTRAP:
        fail(f"--episodes {args.episodes}: must exceed the {N_BOOTSTRAP} bootstrap episodes")
    if args.command == "train" and args.episodes is not None and args.episodes < 1:
        fail(f"--episodes {args.episodes}: must be >= 1")
    if args.command == "revalidate" and (args.top < 1 or args.first_seed < 0):
        fail(f"--top {args.top} must be >= 1 and --first-seed {args.first_seed} >= 0")
    if getattr(args, "steps", None) is not None and args.steps < 1:
        fail(f"--steps {args.steps}: must be >= 1")
    args.func(args)


if __name__ == "__main__":
    main()
