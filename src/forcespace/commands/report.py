"""``forcespace report STUDY_DIR``: one self-contained HTML report of a study's results.

A thin layer over :func:`forcespace.report.build_report`; the study file is
``--study``, else ``STUDY_DIR/study.toml``, else the only ``*.toml`` in the folder.
``--points`` says where the per-point figures are drawn: at every grid point (``all``,
the default) or at the points nearest the paper's examples (``representative``: a
large study's report stays a few MB).
"""

from __future__ import annotations

import argparse
from pathlib import Path

NAME = "report"
HELP = "build the HTML report (figures, tables, provenance) of a study folder"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``forcespace report``."""
    parser.add_argument("root", type=Path, help="the study folder (holding results/)")
    parser.add_argument(
        "--study",
        type=Path,
        default=None,
        help="the study file (default: ROOT/study.toml or the only *.toml in ROOT)",
    )
    parser.add_argument(
        "--partial", action="store_true", help="draw what exists even if results are missing"
    )
    add_points_argument(parser, "--points")


def add_points_argument(parser: argparse.ArgumentParser, flag: str) -> None:
    """The flag that says where a report's per-point figures are drawn (``points`` of
    :func:`forcespace.report.build_report`), for ``report`` and for ``run``'s report."""
    parser.add_argument(
        flag,
        dest="points",
        choices=("all", "representative"),
        default="all",
        help="where the report's per-point figures are drawn: 'all', at every grid point "
        "(default all), or 'representative', only at the points nearest the paper's "
        "examples (a large study's report stays a few MB)",
    )


def run(args: argparse.Namespace) -> int:
    """Build the report and print where it is."""
    from forcespace.report import build_report

    index = build_report(args.root, args.study, allow_missing=args.partial, points=args.points)
    n_figures = len(list((index.parent / "figures").glob("*.png")))
    print(f"report: {index} ({n_figures} figures)")
    return 0
