"""Copy a finished study's report into the repository, small enough to commit.

    python scripts/publish_results.py ROOT DEST --commit SHA [--no-quantize]

Writes into DEST (e.g. ``docs/results/workstation``):

- ``summary.csv`` and ``study.toml``, as the report and the run wrote them;
- ``figures/``, every PNG of ``ROOT/report/figures`` (build the report first, e.g.
  ``forcespace report ROOT --points representative``), re-encoded with a 256-colour
  palette (lossless for these line and map figures to the eye, about half the bytes;
  ``--no-quantize`` copies them as they are);
- ``timings.csv``, one row per finished task of the study's current plan (stage,
  point, replica, wall and CPU seconds, start, host; records of stale keys left out),
  and ``timings_by_stage.csv``, their sums per stage;
- ``failures.json``, the failure records the run left (a point that shear-jammed);
- ``provenance.json``: the commit that produced the results, the commands, the
  forcespace version and the first and last task times.

No raw snapshot, trajectory or HDF5 result is copied.
"""

from __future__ import annotations

import argparse
import csv
import json
import platform
import shutil
import tomllib
from pathlib import Path

from PIL import Image

import forcespace
from forcespace.report.load import open_study
from forcespace.study.runner import task_failures, task_timings
from forcespace.study.status import stage_totals

TIMING_FIELDS = ("stage", "point", "replica", "wall_s", "cpu_s", "started", "host", "key")


def _copy_figures(source: Path, dest: Path, quantize: bool) -> int:
    dest.mkdir(parents=True, exist_ok=True)
    figures = sorted(source.glob("*.png"))
    for path in figures:
        if not quantize:
            shutil.copy2(path, dest / path.name)
            continue
        with Image.open(path) as image:
            palette = image.convert("RGB").quantize(
                colors=256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE
            )
            palette.save(dest / path.name, optimize=True)
    return len(figures)


def _write_timings(root: Path, dest: Path) -> list[dict[str, object]]:
    planned = {task.key for task in open_study(root).tasks}  # not stale keys' records
    rows = sorted(
        (r for r in task_timings(root) if r.get("key") in planned),
        key=lambda r: (str(r.get("started")), str(r["stage"])),
    )
    with (dest / "timings.csv").open("w", newline="") as out:
        writer = csv.DictWriter(out, fieldnames=TIMING_FIELDS, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
    with (dest / "timings_by_stage.csv").open("w", newline="") as out:
        writer = csv.writer(out)
        writer.writerow(("stage", "tasks", "wall_s", "cpu_s"))
        for stage, (n, wall, cpu) in stage_totals(rows).items():
            writer.writerow((stage, n, round(wall, 1), round(cpu, 1)))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", type=Path, help="the study folder (results/, report/)")
    parser.add_argument("dest", type=Path, help="the folder to write, e.g. docs/results/NAME")
    parser.add_argument("--commit", required=True, help="the commit that produced the run")
    parser.add_argument("--no-quantize", action="store_true", help="copy the PNGs unchanged")
    args = parser.parse_args()

    report = args.root / "report"
    if not (report / "summary.csv").is_file():
        parser.error(f"{report / 'summary.csv'} is missing: run forcespace report ROOT first")
    args.dest.mkdir(parents=True, exist_ok=True)
    shutil.copy2(report / "summary.csv", args.dest / "summary.csv")
    shutil.copy2(args.root / "study.toml", args.dest / "study.toml")
    n_figures = _copy_figures(report / "figures", args.dest / "figures", not args.no_quantize)
    rows = _write_timings(args.root, args.dest)
    failures = task_failures(args.root)
    (args.dest / "failures.json").write_text(json.dumps(failures, indent=1) + "\n")
    started = [str(r["started"]) for r in rows if r.get("started")]
    name = tomllib.loads((args.root / "study.toml").read_text())["name"]
    provenance = {
        "commit": args.commit,
        "forcespace": forcespace.__version__,
        "python": platform.python_version(),
        "commands": [
            f"forcespace run src/forcespace/studies/{name}.toml --root ROOT",
            "forcespace report ROOT --points representative",
        ],
        "first_task_start": min(started, default=None),
        "last_task_start": max(started, default=None),
        "tasks_timed": len(rows),
        "figures": n_figures,
    }
    (args.dest / "provenance.json").write_text(json.dumps(provenance, indent=1) + "\n")
    print(f"{args.dest}: {n_figures} figures, {len(rows)} timed tasks, {len(failures)} failures")


if __name__ == "__main__":
    main()
