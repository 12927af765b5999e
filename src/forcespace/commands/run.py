"""``forcespace run STUDY.toml``: run the whole pipeline over a study's grid.

A thin layer over :func:`forcespace.study.runner.run_study`: it loads the study,
runs the paper's pipeline :data:`forcespace.study.pipeline.PIPELINE` (a tuple of
:class:`~forcespace.study.runner.Stage`; :func:`run_stages` runs any other, e.g. a
test's toy pipeline), runs every task that is not yet done
under ``--root`` and prints a one-line summary. ``--dry-run`` lists the tasks
and whether each is done; ``--status`` prints the stages x state points table of
what is done (also while the study runs elsewhere) and the task time recorded so far
per stage (``<root>/timings/``); ``--point I`` runs only state
point ``I`` (one SLURM array job per point, docs/cluster.md).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from forcespace.commands._config import (
    BAR_FORMAT,
    STUDY_COPY,
    check_output,
    keep_study_file,
    starting_line,
)
from forcespace.commands.report import add_points_argument
from forcespace.errors import ParameterError

if TYPE_CHECKING:
    from forcespace.study.config import StatePoint, Study
    from forcespace.study.runner import Stage, StudyRun

NAME = "run"
HELP = "run a study (every stage at every state point), skipping finished tasks"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``forcespace run``."""
    parser.add_argument(
        "study",
        type=Path,
        help="the study file (TOML), or a shipped study: tiny, demo, workstation, paper",
    )
    parser.add_argument(
        "--root",
        type=Path,
        default=None,
        help="folder holding results/ (default: the study file's folder if it is the "
        "study.toml of a results root, e.g. a finished demo's, else ./<study name>)",
    )
    parser.add_argument(
        "--scheduler",
        default=None,
        help="'serial' (in this process), 'local' (a local Dask cluster) or the address of a "
        "dask.distributed scheduler, e.g. tcp://host:8786 (default: local if more than one "
        "task is to be computed, else serial)",
    )
    parser.add_argument(
        "--workers", type=int, default=None, help="workers of the local cluster (default: cores)"
    )
    parser.add_argument(
        "--point",
        type=int,
        default=None,
        metavar="I",
        help="run only the per-point stages of state point I (0-based, in grid order; "
        "--dry-run prints each task's I); with --dry-run or --status: show only that point",
    )
    parser.add_argument("--dry-run", action="store_true", help="list the tasks, compute nothing")
    parser.add_argument(
        "--status",
        action="store_true",
        help="print the stages x state points table of finished tasks, compute nothing",
    )
    parser.add_argument(
        "--fail-fast",
        action="store_true",
        help="stop at the first failed task (default: run every task that does not need it, "
        "then exit with status 1 naming the failures)",
    )
    parser.add_argument(
        "--task-timeout",
        type=float,
        default=None,
        metavar="SECONDS",
        help="time limit of each task: a task still running after it fails (recorded like "
        "any failed task, the others go on; a simulation resumes from its checkpoint on a "
        "rerun); default: none",
    )
    parser.add_argument("--no-progress", action="store_true", help="draw no progress bar")
    parser.add_argument(
        "--no-report",
        action="store_true",
        help="do not build <root>/report/index.html at the end of a full run",
    )
    add_points_argument(parser, "--report-points")


def study_file(name: Path) -> Path:
    """The study file ``name``, or the shipped study of that name (``demo``, ``tiny``...)."""
    from forcespace.studies import available_studies, study_path

    if name.exists() or name.suffix or len(name.parts) != 1:
        return name
    if str(name) in available_studies():
        return study_path(str(name))
    raise ParameterError(
        f"{name}: no such study file, nor a shipped study ({', '.join(available_studies())})"
    )


def default_root(study_path: Path, study_name: str) -> Path:
    """Where a study's results are when ``--root`` is not given.

    The folder of ``study_path`` if it is the ``study.toml`` that a run keeps in its
    root (``results/`` or ``report/`` beside it: a finished demo's folder), so that
    ``--status``, ``--dry-run`` and a rerun see that folder's results; otherwise
    ``./<study name>``.
    """
    folder = study_path.resolve().parent
    if study_path.name == STUDY_COPY and any((folder / d).is_dir() for d in ("results", "report")):
        return folder
    return Path.cwd() / study_name


def point_tasks(tasks: Sequence[Any], grid: Sequence[Any], point: int | None) -> list[Any]:
    """The tasks of state point ``point`` (all of ``tasks`` for ``None``), range-checked."""
    if point is None:
        return list(tasks)
    if not 0 <= point < len(grid):
        raise ParameterError(
            f"--point {point} must lie in [0, {len(grid) - 1}] (the study has {len(grid)} "
            "state points)"
        )
    return [t for t in tasks if t.point == grid[point]]


def refuse_other_study(root: Path, name: str) -> None:
    """Refuse a ``--root`` whose ``study.toml`` belongs to a study of another name.

    A study edited and run again in its root replaces the copy (same name); another
    study's root is refused before any work, so its study file (what ``forcespace
    report`` reads) is never replaced. A kept copy without a ``name`` is not checked.
    """
    import tomllib

    from forcespace.commands._config import STUDY_COPY
    from forcespace.errors import ParameterError

    kept = root / STUDY_COPY
    if not kept.is_file():
        return
    try:
        other = tomllib.loads(kept.read_text(encoding="utf-8")).get("name")
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        other = None  # not a study we can read: keep_study_file decides
    if isinstance(other, str) and other != name:
        raise ParameterError(
            f"{kept}: the root holds study {other!r}, not {name!r}; choose another --root "
            "(its study.toml is not replaced)"
        )


def _warn(line: str) -> None:
    """One warning line of the runner (a damaged result found and recomputed) on stderr."""
    print(f"forcespace: warning: {line}", file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    """Run the paper's pipeline over the study (:func:`run_stages`)."""
    from forcespace.study.pipeline import PIPELINE

    return run_stages(args, PIPELINE, paper=True)


def run_stages(args: argparse.Namespace, pipeline: Sequence[Stage], *, paper: bool = False) -> int:
    """Load the study, run ``pipeline`` over it, print one summary line.

    The study's tables are the stages' (:func:`forcespace.study.runner.study_tables`).
    ``paper`` says that ``pipeline`` is the paper's: a full run then keeps the study
    file in the root and builds the report, and tasks are ordered by the paper's cost
    model (:func:`forcespace.estimate.point_priorities`).
    """
    from forcespace.study.config import load_study
    from forcespace.study.runner import plan_study, study_tables

    if args.workers is not None and args.workers < 1:
        raise ParameterError(f"--workers={args.workers} must be at least 1")
    args.study = study_file(args.study)
    study = load_study(args.study, registry=study_tables(pipeline))
    root = args.root if args.root is not None else default_root(args.study, study.name)
    if root.exists() and not root.is_dir():
        raise ParameterError(f"{root}: --root is a file, not a folder")
    tasks = point_tasks(plan_study(study, pipeline, root), study.grid, args.point)
    for stage in pipeline:  # a study some stage cannot serve fails here, before any work
        if stage.check is not None:
            stage.check(study)
    if args.status or args.dry_run:
        print(f"{study.name}: results under {root.resolve()}", file=sys.stderr)
    if args.status:
        _print_status(tasks, root)
        return 0
    if args.dry_run:
        _print_dry_run(study, tasks)
        return 0
    check_output(root, folder=True)
    full_pipeline = args.point is None and paper
    if full_pipeline:
        refuse_other_study(root, study.name)
        study_copy = keep_study_file(args.study, root)
    priority = None
    if paper:  # longest chains first (step model)
        from forcespace.estimate import point_priorities

        priority = point_priorities(study)
    outcome = _run_tasks(args, study, pipeline, root, tasks, priority)
    if outcome is None:
        return 1
    print(
        f"{study.name}: {len(outcome.computed)} tasks computed, {len(outcome.skipped)} already "
        f"done ({outcome.scheduler}); results in {outcome.root / 'results'}"
    )
    if full_pipeline and not args.no_report:
        from forcespace.report import build_report

        index = build_report(outcome.root, study_copy, points=args.points)
        print(f"{study.name}: report in {index}")
    return 0


def _print_status(tasks: Sequence[Any], root: Path) -> None:
    """``--status``: the stages x state points table, the timings, the planned failures."""
    from forcespace.io.hdf5 import is_complete
    from forcespace.study.runner import task_failures, task_timings
    from forcespace.study.status import status_table, timing_lines

    for line in status_table(tasks, lambda t: is_complete(t.path)):
        print(line)
    planned = {t.key for t in tasks}
    for line in timing_lines(task_timings(root), planned):
        print(line)
    for failure in task_failures(root):
        if failure.get("key") in planned:
            print(f"failed: {failure['label']}: {failure['message']} ({failure['when']})")


def _print_dry_run(study: Study, tasks: Sequence[Any]) -> None:
    """``--dry-run``: each task, done or to do, with its state point's number and path."""
    from forcespace.io.hdf5 import is_complete

    number = {p: k for k, p in enumerate(study.grid)}
    for task in tasks:
        state = "done" if is_complete(task.path) else "todo"
        where = "-" if task.point is None else str(number[task.point])
        print(f"{state}  {where:>4}  {task.label:<40s} {task.path}")
    n_done = sum(is_complete(t.path) for t in tasks)
    print(f"{study.name}: {len(tasks)} tasks, {n_done} done, {len(tasks) - n_done} to do")


def _run_tasks(
    args: argparse.Namespace,
    study: Study,
    pipeline: Sequence[Stage],
    root: Path,
    tasks: Sequence[Any],
    priority: Mapping[StatePoint, float] | None,
) -> StudyRun | None:
    """Run the study under a progress bar; None (failures printed) if tasks failed."""
    from forcespace.io.hdf5 import is_complete
    from forcespace.progress import tqdm_progress
    from forcespace.study.runner import StudyIncomplete, run_study

    progress, close = (
        (None, None) if args.no_progress else tqdm_progress(study.name, bar_format=BAR_FORMAT)
    )
    if progress is not None:
        n_done = sum(is_complete(t.path) for t in tasks)
        progress(n_done, len(tasks), starting_line(study, n_done, len(tasks), args.workers))
    try:
        return run_study(
            study,
            pipeline,
            root,
            scheduler=args.scheduler,
            progress=progress,
            n_workers=args.workers,
            point_index=args.point,
            priority=priority,
            keep_going=not args.fail_fast,
            notify=_warn,
            task_timeout=args.task_timeout,
        )
    except StudyIncomplete as exc:
        if close is not None:
            close()
            close = None
        print(f"forcespace: {study.name}: {exc}", file=sys.stderr)
        print(
            f"forcespace: `forcespace run {args.study} --status` lists the failures; "
            f"`forcespace report {root} --partial` shows what is there; a rerun retries them",
            file=sys.stderr,
        )
        return None
    finally:
        if close is not None:
            close()
