"""Benchmark of stage 1: wall time per step and per unit strain, against one factorization.

    python benchmarks/bench_simulate.py [--sizes 500 2000] [--steps 300] [--warmup-strain 0.05]

phi = 0.78, sigma = 10 sigma0, one core (BLAS and numba threads set to 1 here), Euler,
disp_max = 1e-3. For each N: a random start is sheared for ``--warmup-strain``, then
``--steps`` steps are timed, each followed by one more numeric Cholesky factorization
plus two solves of that step's matrix (the physical floor of a step), timed apart. Printed:
ms per step, the ratio step / (factorization + solves) (target <= 1.5), steps per
unit strain in the timed window, seconds per unit strain, and the same at LF_DEM's
step count, against LF_DEM's reference (METHODS.md 10: 220 s at N = 500, 1530 s at
N = 2000 on this machine kind; target <= 1/3 of it at N = 2000).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse
import time

import numpy as np

from forcespace.suspension.initial import random_configuration
from forcespace.suspension.params import SuspensionParams
from forcespace.suspension.resistance import resolve_solver
from forcespace.suspension.step import Engine, Model, advance, initial_state

LFDEM_SECONDS_PER_STRAIN = {500: 220.0, 2000: 1530.0}
LFDEM_STEPS_PER_STRAIN = {500: 33_900, 2000: 33_500}


def _floor(engine: Engine, rhs: np.ndarray) -> float:
    """Seconds of one numeric factorization + the two solves of the last step's matrix."""
    t0 = time.perf_counter()
    engine.solver.factor(engine.last_data)
    engine.solver.solve(rhs)
    return time.perf_counter() - t0


def bench(n: int, steps: int, warmup_strain: float, solver: str) -> dict:
    p = SuspensionParams(n_particles=n, phi=0.78, sigma=10.0, solver=solver)
    m = Model.from_params(p)
    x, r, side = random_configuration(n, 0.78, np.random.default_rng(1))
    state = initial_state(x, r, (side, side), m)
    engine = Engine(m, resolve_solver(solver, n))
    while state.strain < warmup_strain:
        state = advance(state, engine.evaluate(state), m)
    s0 = state.strain
    rhs = np.ones((3 * n, 2))
    step = floor = 0.0
    for _ in range(steps):  # step and floor interleaved: both see the same machine load
        t0 = time.perf_counter()
        state = advance(state, engine.evaluate(state), m)
        step += time.perf_counter() - t0
        floor += _floor(engine, rhs)
    step /= steps
    floor /= steps
    per_strain = steps / (state.strain - s0)
    return {
        "n": n,
        "solver": engine.solver.backend,
        "ms_step": 1e3 * step,
        "ms_floor": 1e3 * floor,
        "ratio": step / floor,
        "steps_per_strain": per_strain,
        "s_per_strain": step * per_strain,
        "s_per_strain_lfdem_steps": step * LFDEM_STEPS_PER_STRAIN.get(n, per_strain),
        "pairs": int(state.pair_i.shape[0]),
        "contacts": int((state.contact_state != 0).sum()),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[500, 2000])
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--warmup-strain", type=float, default=0.05)
    ap.add_argument("--solver", default="auto")
    args = ap.parse_args()
    for n in args.sizes:
        b = bench(n, args.steps, args.warmup_strain, args.solver)
        ref = LFDEM_SECONDS_PER_STRAIN.get(n)
        print(
            f"N={b['n']} solver={b['solver']} pairs={b['pairs']} contacts={b['contacts']}: "
            f"{b['ms_step']:.2f} ms/step, factorization+2 solves {b['ms_floor']:.2f} ms, "
            f"step/floor = {b['ratio']:.2f} (target <= 1.5)"
        )
        line = (
            f"  {b['steps_per_strain']:.0f} steps/strain -> {b['s_per_strain']:.0f} s/strain; "
            f"at LF_DEM's {LFDEM_STEPS_PER_STRAIN.get(n, 0)} steps/strain: "
            f"{b['s_per_strain_lfdem_steps']:.0f} s/strain"
        )
        if ref:
            line += (
                f"; LF_DEM {ref:.0f} s/strain -> ratio {b['s_per_strain_lfdem_steps'] / ref:.3f}"
                f" at equal steps, {b['s_per_strain'] / ref:.3f} at our dt"
            )
        print(line)


if __name__ == "__main__":
    main()
