"""Benchmark of the estimate under load: the paper study's total, quiet and with a busy core.

    python benchmarks/bench_estimate_load.py [--repeats 5] [--pin] [--clock cpu|wall]
                                             [--write-references [--reference-repeats 15]]

Measures the rates twice (forcespace.estimate.measure_rates: every rate timed
``--repeats`` times next to its reference kernel), first as the machine is, then with
another process busy (``python -c "while True: pass"``; ``--pin``: it on the second
core, this one on the first), and prints for each the load averages, the paper study's
total core-hours as normalised (each rate's same-run ratio to its reference x the
reference's quiet time in forcespace/data/estimate_references.json) and as timed, the
simulation step against LF_DEM's from the same-run reference, and the ratio of the two
totals (target: within 30%). ``--clock wall`` times with the wall clock instead of the
process's CPU time, to see what the clock alone does.

``--write-references`` first measures the reference kernels (measure_references: each
installed sparse back-end at N = 200, 500, 2000 and the Monte Carlo kernel, the minimum
of ``--reference-repeats``) and writes them, with the load averages, into the package's
references file. Do it on a quiet machine of the kind the LF_DEM figures were taken on.
BLAS and numba threads are set to 1 here, as in every forcespace task.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse
import dataclasses
import subprocess
import sys
import time

import forcespace.estimate as est
from forcespace.studies import study_path
from forcespace.study.config import load_study
from forcespace.study.pipeline import REGISTRY


def _load() -> str:
    load, cores = est.machine_load()
    return f"load {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} on {cores} cores"


def _busy(pin: bool) -> subprocess.Popen:
    code = "while True: pass"
    if pin:
        code = "import os\nos.sched_setaffinity(0, {1})\n" + code
    proc = subprocess.Popen([sys.executable, "-c", code])
    time.sleep(1.0)
    if proc.poll() is not None:
        raise RuntimeError(f"the busy process exited (status {proc.returncode})")
    return proc


def _measure(label: str, repeats: int, study, refs) -> tuple[float, float]:
    print(f"[{label}] before: {_load()}", flush=True)
    start = time.perf_counter()
    rates = est.measure_rates(repeats=repeats)
    wall = time.perf_counter() - start
    e = est.estimate_study(study, rates, references=refs)
    print(f"[{label}] measured in {wall:.0f} s wall; after: {_load()}")
    for line in rates.timing_lines():
        print(f"[{label}]   {line}")
    sim = e.stage("simulate").core_hours
    print(
        f"[{label}] total {e.total_core_hours:.4g} core-hours normalised (simulate {sim:.4g}), "
        f"{e.as_timed_core_hours:.4g} as timed"
    )
    for line in e.normalization:
        if line.startswith("step at"):
            print(f"[{label}] {line}")
    return e.total_core_hours, float(e.as_timed_core_hours)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--pin", action="store_true", help="pin the busy process to core 1")
    parser.add_argument("--clock", choices=("cpu", "wall"), default="cpu")
    parser.add_argument("--write-references", action="store_true")
    parser.add_argument("--reference-repeats", type=int, default=15)
    args = parser.parse_args()
    if args.clock == "wall":
        est._clock = time.perf_counter
    if args.pin:
        os.sched_setaffinity(0, {0})
    if args.write_references:
        before = _load()
        refs = est.measure_references(repeats=args.reference_repeats)
        how = (
            f"benchmarks/bench_estimate_load.py --write-references: minimum of "
            f"{args.reference_repeats} repeats of {est.CLOCK_NAME}, {before} before, {_load()} "
            "after (a machine shared with other jobs: not really quiet)"
        )
        refs = dataclasses.replace(refs, how=how)
        est.references_path().write_text(refs.to_json() + "\n", encoding="utf-8")
        print(f"wrote {est.references_path()}: {how}")
        for name, quiet in refs.kernels.items():
            med, hi = refs.spread[name]
            print(
                f"  {name:<22s} {1e3 * quiet:8.3f} ms (median {1e3 * med:.3f}, max {1e3 * hi:.3f})"
            )
    refs = est.load_references()
    study = load_study(study_path("paper"), registry=REGISTRY)
    quiet = _measure("as is", args.repeats, study, refs)
    busy = _busy(args.pin)
    try:
        loaded = _measure("busy core", args.repeats, study, refs)
    finally:
        busy.kill()
        busy.wait()
    print(
        f"paper study, {args.clock} clock: normalised {quiet[0]:.4g} vs {loaded[0]:.4g} "
        f"core-hours (busy / as is = {loaded[0] / quiet[0]:.3f}; target within 30%); "
        f"as timed {quiet[1]:.4g} vs {loaded[1]:.4g} ({loaded[1] / quiet[1]:.3f})"
    )


if __name__ == "__main__":
    main()
