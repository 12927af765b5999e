"""Benchmark: the whole study's cost, from rates measured now, against LF_DEM's reference.

1. Measures the per-stage rates on this machine (forcespace.estimate.measure_rates,
   about a minute) and prints the paper study's core-hours per stage and in total,
   with the ratio to LF_DEM's reference for the paper study's simulations (about
   310 core-hours on this machine kind; the issue's target for all stages: < 150),
   for the shipped study (LF_DEM's explicit contact springs, disp_max 1e-3) and for
   the same study with implicit springs at disp_max 2e-3 (docs/studies.md).
2. Runs the tiny study end to end in this process (serial scheduler, every stage)
   and builds its report, and compares the report's time per figure with the floor
   of the same number of bare matplotlib PNGs (one line plot each) rendered here.

Run: python benchmarks/bench_pipeline.py
"""

from __future__ import annotations

import dataclasses
import io
import shutil
import tempfile
import time
from pathlib import Path

from forcespace.estimate import LFDEM_PAPER_CORE_HOURS, estimate_study, measure_rates
from forcespace.report import build_report
from forcespace.studies import study_path
from forcespace.study.config import load_study
from forcespace.study.pipeline import PIPELINE, REGISTRY
from forcespace.study.runner import run_study


def _bare_pngs(n: int) -> float:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    start = time.perf_counter()
    for k in range(n):
        fig = Figure(figsize=(5.2, 3.9), layout="constrained")
        FigureCanvasAgg(fig)
        fig.add_subplot().plot([0, 1, 2], [k, 1, 0], "o-")
        fig.savefig(io.BytesIO(), format="png", dpi=90)
    return time.perf_counter() - start


def main() -> None:
    """Print the paper study's estimate and the tiny study's end-to-end timings."""
    rates = measure_rates()
    paper = load_study(study_path("paper"), registry=REGISTRY)
    estimate = estimate_study(paper, rates)
    print(f"rates: {rates.to_json()}")
    for line in estimate.lines():
        print(line)
    implicit = dataclasses.replace(
        paper,
        params={
            **paper.params,
            "simulate": paper.params["simulate"].replace(springs="implicit", disp_max=2e-3),
        },
    )
    variants = (
        ("explicit springs, disp_max 1e-3", estimate),
        ("implicit springs, disp_max 2e-3", estimate_study(implicit, rates)),
    )
    for label, est in variants:
        total = est.total_core_hours
        print(
            f"paper study ({label}), all stages: {total:.1f} core-hours = "
            f"{total / LFDEM_PAPER_CORE_HOURS:.2f} x LF_DEM's {LFDEM_PAPER_CORE_HOURS:g} "
            f"(target < 150 core-hours); simulate {est.stage('simulate').core_hours:.1f}; "
            f"wall {est.wall_hours(64):.2f} h on one 64-core node (scheduled, longest chains "
            f"first; target < 3 h)"
        )

    tiny = load_study(study_path("tiny"), registry=REGISTRY)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        shutil.copyfile(study_path("tiny"), root / "study.toml")
        start = time.perf_counter()
        run_study(tiny, PIPELINE, root, scheduler="serial")
        run_s = time.perf_counter() - start
        start = time.perf_counter()
        index = build_report(root)
        report_s = time.perf_counter() - start
        n_fig = len(list((index.parent / "figures").glob("*.png")))
    floor = _bare_pngs(n_fig)
    print(f"tiny study: {run_s:.1f} s for {len(tiny.grid)} points x 7 stages + 2 study-wide")
    print(
        f"report: {report_s:.1f} s for {n_fig} figures ({report_s / n_fig * 1e3:.0f} ms each); "
        f"bare PNG floor {floor / n_fig * 1e3:.0f} ms each; ratio {report_s / floor:.2f}"
    )


if __name__ == "__main__":
    main()
