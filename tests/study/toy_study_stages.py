"""Toy stages for the runner tests: importable (Dask pickles them by reference).

Three stages: ``sample`` (per point, random numbers), ``square`` (per point, reads
``sample``; optionally slow through the FORCESPACE_TOY_DELAY environment variable,
which does not enter any key) and ``summary`` (study-wide, reads every ``square``).
"""

from __future__ import annotations

import dataclasses
import functools
import os
import time
from collections.abc import Callable, Sequence

import numpy as np

from forcespace.params import Params, require_range
from forcespace.progress import report
from forcespace.results import Provenance, Result
from forcespace.study.runner import Stage, TaskContext, study_tables


@dataclasses.dataclass(frozen=True)
class ToyParams(Params):
    n: int = 16  # samples per point
    scale: float = 1.0
    phi: float = 0.5  # set by the grid
    sigma: float = 1.0  # set by the grid

    def validate(self) -> None:
        require_range("n", self.n, 1, 10**6)
        require_range("scale", self.scale, 0.0, None, lo_open=True)


@dataclasses.dataclass(frozen=True)
class SummaryParams(Params):
    power: float = 1.0

    def validate(self) -> None:
        require_range("power", self.power, 0.0, 4.0)


@dataclasses.dataclass(frozen=True)
class ToySample(Result):
    values: np.ndarray  # (n,)
    phi: float
    sigma: float
    provenance: Provenance = dataclasses.field(default_factory=Provenance)


@dataclasses.dataclass(frozen=True)
class ToySummary(Result):
    means: np.ndarray  # (n_points,)
    provenance: Provenance = dataclasses.field(default_factory=Provenance)


def compute_sample(ctx: TaskContext) -> ToySample:
    p = ctx.params
    values = ctx.rng().normal(size=p.n) * p.scale + p.phi * p.sigma
    return ToySample(values=values, phi=p.phi, sigma=p.sigma)


def compute_square(ctx: TaskContext) -> ToySample:
    delay = float(os.environ.get("FORCESPACE_TOY_DELAY", "0"))
    report(ctx.progress, 0, 2, "squaring")
    if delay:
        time.sleep(delay)
    sample = ctx.upstream["sample"]
    report(ctx.progress, 2, 2, "done")
    return ToySample(values=np.asarray(sample.values) ** 2, phi=sample.phi, sigma=sample.sigma)


def compute_summary(ctx: TaskContext) -> ToySummary:
    (squares,) = ctx.upstream.values()  # "square" (or "pool" in REPLICA_STAGES)
    means = np.array([np.mean(s.values) ** ctx.params.power for s in squares])
    return ToySummary(means=means)


def compute_fail(ctx: TaskContext) -> ToySample:
    from forcespace.errors import ConvergenceError

    raise ConvergenceError(f"toy failure at {ctx.point.label}")


def compute_sample_unless_sigma10(ctx: TaskContext) -> ToySample:
    """``sample``, except that it fails at sigma = 10 unless FORCESPACE_TOY_FIXED is set
    (a state point that "jams")."""
    if ctx.point.sigma == 10 and not os.environ.get("FORCESPACE_TOY_FIXED"):
        from forcespace.errors import ConvergenceError

        raise ConvergenceError(f"toy jam at {ctx.point.label}")
    return compute_sample(ctx)


def compute_pool(ctx: TaskContext) -> ToySample:
    """A per-point consumer of a replica stage: the replicas' values, concatenated."""
    samples = ctx.upstream["sample"]
    assert isinstance(samples, tuple) and len(samples) == ctx.n_replicas
    values = np.concatenate([np.asarray(s.values) for s in samples])
    return ToySample(values=values, phi=samples[0].phi, sigma=samples[0].sigma)


def compute_all_means(ctx: TaskContext) -> ToySummary:
    """A study-wide consumer of a replica stage: one mean per (point, replica)."""
    return ToySummary(means=np.array([np.mean(s.values) for s in ctx.upstream["sample"]]))


TOY_STAGES = (
    Stage("sample", "sample", (), "point", compute_sample, params=ToyParams),
    Stage("square", "sample", ("sample",), "point", compute_square),
    Stage("summary", "summary", ("square",), "study", compute_summary, params=SummaryParams),
)

TOY_REGISTRY = study_tables(TOY_STAGES)

# the same graph with a sample stage that fails at sigma = 10
JAMMING_STAGES = (
    Stage("sample", "sample", (), "point", compute_sample_unless_sigma10, params=ToyParams),
    *TOY_STAGES[1:],
)

REPLICA_STAGES = (
    Stage("sample", "sample", (), "replica", compute_sample, params=ToyParams),
    Stage("pool", "sample", ("sample",), "point", compute_pool),
    Stage("summary", "summary", ("pool",), "study", compute_summary, params=SummaryParams),
    Stage("every", "summary", ("sample",), "study", compute_all_means),
)


def toy_cli(stages: Sequence[Stage] = TOY_STAGES) -> Callable[[Sequence[str]], int]:
    """``forcespace.cli.main`` with ``forcespace run`` bound to ``stages``, not the paper's."""
    from forcespace.cli import all_commands, main
    from forcespace.commands.run import run_stages

    commands = tuple(
        dataclasses.replace(c, run=functools.partial(run_stages, pipeline=stages))
        if c.name == "run"
        else c
        for c in all_commands()
    )
    return functools.partial(main, commands=commands)
