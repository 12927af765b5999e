"""``forcespace demo [--root DIR]``: the built-in demo study, end to end, then its report.

Copies the shipped ``demo`` study file (or ``--study NAME``: ``tiny``, ``paper``) to
``<root>/study.toml``, runs every stage at every state point with
:func:`forcespace.study.runner.run_study` (skipping finished tasks, so an
interrupted demo resumes), builds the report with
:func:`forcespace.report.build_report` and prints where it is.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from forcespace.commands._config import BAR_FORMAT, check_output, keep_study_file, starting_line
from forcespace.errors import ParameterError

NAME = "demo"
HELP = "run the built-in demo study end to end (12-27 minutes on 2 cores) and build its report"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``forcespace demo``."""
    parser.add_argument(
        "--root",
        type=Path,
        default=Path("forcespace-demo"),
        help="folder for results/ and report/ (default: ./forcespace-demo)",
    )
    parser.add_argument(
        "--study",
        default="demo",
        help="shipped study to run: demo (default), tiny, workstation or paper",
    )
    parser.add_argument(
        "--scheduler",
        default=None,
        help="'serial', 'local' (a local Dask cluster; default) or a dask.distributed address",
    )
    parser.add_argument("--workers", type=int, default=None, help="local workers (default: cores)")
    parser.add_argument("--no-progress", action="store_true", help="draw no progress bar")


def run(args: argparse.Namespace) -> int:
    """Run the demo study, build its report, print one line."""
    from forcespace.estimate import point_priorities
    from forcespace.progress import tqdm_progress
    from forcespace.report import build_report
    from forcespace.studies import study_path
    from forcespace.study.config import load_study
    from forcespace.study.pipeline import PIPELINE, REGISTRY
    from forcespace.study.runner import run_study

    if args.workers is not None and args.workers < 1:
        raise ParameterError(f"--workers={args.workers} must be at least 1")
    root = check_output(args.root, folder=True).resolve()
    copy = keep_study_file(study_path(args.study), root, replace=False)
    study = load_study(copy, registry=REGISTRY)
    progress, close = (
        (None, None) if args.no_progress else tqdm_progress(study.name, bar_format=BAR_FORMAT)
    )
    if progress is not None:
        from forcespace.io.hdf5 import is_complete
        from forcespace.study.runner import plan_study

        tasks = plan_study(study, PIPELINE, root)
        n_done = sum(is_complete(t.path) for t in tasks)
        progress(n_done, len(tasks), starting_line(study, n_done, len(tasks), args.workers))
    try:
        outcome = run_study(
            study,
            PIPELINE,
            root,
            scheduler=args.scheduler,
            progress=progress,
            n_workers=args.workers,
            priority=point_priorities(study),
        )
    finally:
        if close is not None:
            close()
    index = build_report(root, copy)
    print(
        f"{study.name}: {len(outcome.computed)} tasks computed, {len(outcome.skipped)} already "
        f"done; report: {index}"
    )
    return 0
