"""``forcespace estimate STUDY.toml``: the expected cost of a study, per stage, in core-hours.

A thin layer over :func:`forcespace.estimate.estimate_study`; rates are measured
on first use (about a minute) and cached with the machine's load (``--remeasure``
measures again, ``--rates FILE`` uses another cache file). Cached rates measured at a
1-minute load per core more than 0.5 away from today's are measured again, and the
output says so (``--reuse`` keeps them, saying they are stale). Each rate is timed
five times next to a reference kernel and printed with its spread; the core-hours are
those of a quiet machine of the references' kind (the same-run ratio to the reference
times its quiet time), printed beside the total as timed. Steps per unit strain come
from forcespace's own measured counts (``--steps measured``, the default; ``--steps-table
FILE`` for a table of your own from ``benchmarks/steps_per_strain.py``) or from
LF_DEM's (``--steps lfdem``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

NAME = "estimate"
HELP = "print the expected cost of a study (core-hours per stage) from measured rates"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``forcespace estimate``."""
    parser.add_argument("study", type=Path, help="the study file (TOML)")
    parser.add_argument("--rates", type=Path, default=None, help="rates cache file (JSON)")
    parser.add_argument("--remeasure", action="store_true", help="measure the rates again")
    parser.add_argument(
        "--reuse", action="store_true",
        help="use the cached rates even if measured under another load (says they are stale)",
    )  # fmt: skip
    parser.add_argument(
        "--steps", choices=("measured", "lfdem"), default="measured",
        help="steps per strain: forcespace's measured counts (default) or LF_DEM's",
    )  # fmt: skip
    parser.add_argument(
        "--steps-table", type=Path, default=None,
        help="a steps-per-strain table (JSON, benchmarks/steps_per_strain.py) for --steps measured",
    )  # fmt: skip


def run(args: argparse.Namespace) -> int:
    """Load the study and the rates, print how the rates were got, their timings, the
    per-stage table and the total."""
    from forcespace.estimate import (
        MAX_LOAD_CHANGE,
        cached_rates,
        estimate_study,
        lfdem_step_model,
        measured_step_model,
    )
    from forcespace.study.config import load_study
    from forcespace.study.pipeline import REGISTRY

    study = load_study(args.study, registry=REGISTRY)
    got = cached_rates(
        args.rates,
        remeasure=args.remeasure,
        max_load_change=None if args.reuse else MAX_LOAD_CHANGE,
    )
    rates = got.rates
    springs = study.params_for("simulate", study.grid[0]).springs
    model = (
        lfdem_step_model()
        if args.steps == "lfdem"
        else measured_step_model(args.steps_table, springs=springs)
    )
    estimate = estimate_study(study, rates, model)
    print(
        f"{study.name}: {len(study.grid)} state points; rates measured {rates.measured} "
        f"on {rates.machine}"
    )
    print(got.status)
    for line in rates.timing_lines():
        print(f"  {line}")
    for line in estimate.lines():
        print(line)
    return 0
