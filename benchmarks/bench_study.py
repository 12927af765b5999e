"""Benchmark: the study runner's overhead per task against the floor of doing the same by hand.

System: a toy two-stage graph (per point: draw 10^4 normal numbers; then square them,
reading the first stage's result back from its file) over a grid of 40 state points,
i.e. 80 tasks. The floor ("by hand") is the same computations with the same atomic
HDF5 saves and loads, called directly, without planning, keys, cache checks or
provenance. Also measured: a second run with everything cached (the cost of
checking that 80 tasks are done), and the same study on a local Dask cluster of 2
single-threaded workers (start-up included), where the floor is the serial one.

Run: python benchmarks/bench_study.py
"""

from __future__ import annotations

import dataclasses
import tempfile
import time
from pathlib import Path

import numpy as np

from forcespace.io.hdf5 import load_result, save_result
from forcespace.params import Params
from forcespace.results import Provenance, Result
from forcespace.study.config import study_from_mapping
from forcespace.study.runner import Stage, TaskContext, run_study

N_VALUES = 10_000
N_POINTS = 40


@dataclasses.dataclass(frozen=True)
class BenchParams(Params):
    n: int = N_VALUES
    phi: float = 0.5
    sigma: float = 1.0


@dataclasses.dataclass(frozen=True)
class BenchResult(Result):
    values: np.ndarray
    provenance: Provenance = dataclasses.field(default_factory=Provenance)


def draw(ctx: TaskContext) -> BenchResult:
    return BenchResult(values=ctx.rng().normal(size=ctx.params.n))


def square(ctx: TaskContext) -> BenchResult:
    return BenchResult(values=np.asarray(ctx.upstream["draw"].values) ** 2)


STAGES = (
    Stage("draw", "bench", (), "point", draw),
    Stage("square", "bench", ("draw",), "point", square),
)


def by_hand(root: Path) -> None:
    """The floor: the same arrays, saved and re-loaded the same way, no runner."""
    for k in range(N_POINTS):
        a = BenchResult(values=np.random.default_rng(k).normal(size=N_VALUES))
        path_a = save_result(a, root / "draw" / f"{k}.h5")
        b = BenchResult(values=np.asarray(load_result(path_a).values) ** 2)
        save_result(b, root / "square" / f"{k}.h5")


def main() -> None:
    sigmas = [float(s) for s in np.geomspace(1.0, 100.0, N_POINTS)]
    study = study_from_mapping(
        {"name": "bench", "seed": 1, "grid": {"phi": [0.78], "sigma": sigmas}},
        registry={"bench": BenchParams},
    )
    n_tasks = 2 * N_POINTS
    with tempfile.TemporaryDirectory() as tmp:
        tmp_path = Path(tmp)
        by_hand(tmp_path / "warmup")
        t0 = time.perf_counter()
        by_hand(tmp_path / "hand")
        t_hand = time.perf_counter() - t0

        t0 = time.perf_counter()
        first = run_study(study, STAGES, tmp_path / "serial", scheduler="serial")
        t_serial = time.perf_counter() - t0
        assert len(first.computed) == n_tasks

        t0 = time.perf_counter()
        again = run_study(study, STAGES, tmp_path / "serial")
        t_cached = time.perf_counter() - t0
        assert len(again.skipped) == n_tasks

        t0 = time.perf_counter()
        dask_run = run_study(study, STAGES, tmp_path / "dask", scheduler="local", n_workers=2)
        t_dask = time.perf_counter() - t0
        assert len(dask_run.computed) == n_tasks

    per = 1e3 / n_tasks
    print(f"tasks: {n_tasks} ({N_POINTS} points x 2 stages, {N_VALUES} float64 per result)")
    print(f"by hand (floor):       {t_hand * per:7.2f} ms/task")
    print(
        f"runner, serial:        {t_serial * per:7.2f} ms/task  "
        f"ratio to floor {t_serial / t_hand:5.2f}"
    )
    print(
        f"runner, all cached:    {t_cached * per:7.2f} ms/task  "
        f"ratio to floor {t_cached / t_hand:5.2f}"
    )
    print(
        f"runner, local Dask x2: {t_dask * per:7.2f} ms/task  "
        f"ratio to floor {t_dask / t_hand:5.2f} (cluster start-up included)"
    )


if __name__ == "__main__":
    main()
