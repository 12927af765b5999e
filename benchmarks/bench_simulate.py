"""Benchmark of stage 1: wall time per step and per unit strain, against one factorization.

    python benchmarks/bench_simulate.py [--sizes 500 2000] [--steps 300] [--warmup-strain 0.05]

phi = 0.78, sigma = 10 sigma0, one core (BLAS and numba threads set to 1 here), Euler,
disp_max = 1e-3. For each N: a random start is sheared for ``--warmup-strain``, then
``--steps`` steps are timed, each followed by one more numeric Cholesky factorization
plus two solves of that step's matrix (the physical floor of a step), timed apart. Printed:
ms per step, the ratio step / (factorization + solves) (target <= 1.5), steps per
unit strain in the timed window, seconds per unit strain, the same at LF_DEM's
step count, against LF_DEM's reference (METHODS.md 10: 220 s at N = 500, 1530 s at
N = 2000 on this machine kind; target <= 1/3 of it at N = 2000), and the time of one
factorization + two solves of the last step's matrix with every installed sparse
back-end (PARDISO, CHOLMOD, qdldl), as ratios to the fastest, measured in the same run.
Where ``pypardiso`` is installed (issue 15 item 8: the library beside forcespace's own
ctypes binding of the same PARDISO), it is timed on the same matrix as a step would use
it: ``factorize`` (phase 12: its analysis runs again for every new matrix) and
``solve``; ``pydiso`` has no wheel for this Python (its 0.2.0 sdist needs MKL's
development files), so it is not timed.

The steps per strain of the timed window are those of a transient right after a random
start, a few times fewer than in steady state (about 29,000-40,000 at this state with
explicit springs, the same as LF_DEM's: benchmarks/steps_per_strain.py). Compare at
equal steps; the "transient dt" ratio is not a steady-state figure.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse
import time

import numpy as np

from forcespace.errors import ParameterError
from forcespace.suspension.forces import Evaluation
from forcespace.suspension.initial import random_configuration
from forcespace.suspension.params import SuspensionParams
from forcespace.suspension.resistance import BACKENDS, CholeskySolver, resolve_solver
from forcespace.suspension.state import Model, initial_state
from forcespace.suspension.step import advance, simulator

LFDEM_SECONDS_PER_STRAIN = {500: 220.0, 2000: 1530.0}
LFDEM_STEPS_PER_STRAIN = {500: 33_900, 2000: 33_500}


def _floor(solver: CholeskySolver, data: np.ndarray, rhs: np.ndarray) -> float:
    """Seconds of one numeric factorization of ``data`` + the two solves of ``rhs``."""
    t0 = time.perf_counter()
    solver.factor(data)
    solver.solve(rhs)
    return time.perf_counter() - t0


def backend_times(ev: Evaluation, repeats: int = 20) -> dict[str, float]:
    """Median ms of one factorization + two solves of ``ev``'s matrix, per installed back-end."""
    pattern, data = ev.system.pattern, ev.system.matrix
    rhs = np.ones((3 * pattern.n, 2))
    out = {}
    for name in BACKENDS:
        if name == "splu":  # general LU: not a contender
            continue
        try:
            solver = CholeskySolver(pattern, resolve_solver(name))
        except ParameterError:  # not installed here
            continue
        solver.factor(data)  # the analysis, outside the timing
        times = [_floor(solver, data, rhs) for _ in range(repeats)]
        out[name] = 1e3 * float(np.median(times))
    library = pypardiso_ms(ev, rhs, repeats)
    if library is not None:
        out["pypardiso (library)"] = library
    return out


def pypardiso_ms(ev: Evaluation, rhs: np.ndarray, repeats: int) -> float | None:
    """Median ms of pypardiso's factorize + solve of ``ev``'s matrix (None if absent).

    PARDISO's SPD mode (mtype 2) on the upper triangle in CSR, which is the pattern's
    lower CSC read row-wise. Each repeat hands it a fresh copy of the values, as every
    step does (pypardiso keeps a factor only for a matrix equal to the one it factored).
    """
    try:
        from pypardiso import PyPardisoSolver
    except ImportError:
        return None
    import scipy.sparse as sp

    pattern = ev.system.pattern
    dim = 3 * pattern.n
    solver = PyPardisoSolver(mtype=2)
    times = []
    for _ in range(repeats):
        upper = sp.csr_matrix(
            (ev.system.matrix.copy(), pattern.indices, pattern.indptr),
            shape=(dim, dim),
        )
        t0 = time.perf_counter()
        solver.factorize(upper)
        solver.solve(upper, rhs)
        times.append(time.perf_counter() - t0)
    solver.free_memory(everything=True)
    return 1e3 * float(np.median(times))


def bench(n: int, steps: int, warmup_strain: float, solver: str) -> dict:
    p = SuspensionParams(n_particles=n, phi=0.78, sigma=10.0, solver=solver)
    m = Model.from_params(p)
    x, r, side = random_configuration(n, 0.78, np.random.default_rng(1))
    state = initial_state(x, r, (side, side), m)
    backend = resolve_solver(solver, n)
    sim = simulator(m, backend)
    while state.strain < warmup_strain:
        state = advance(state, sim.evaluate(state), m)
    s0 = state.strain
    rhs = np.ones((3 * n, 2))
    step = floor = 0.0
    reference = None  # a solver of the current pattern, its analysis outside the timing
    for _ in range(steps):  # step and floor interleaved: both see the same machine load
        t0 = time.perf_counter()
        ev = sim.evaluate(state)
        state = advance(state, ev, m)
        step += time.perf_counter() - t0
        if reference is None or reference.pattern is not ev.system.pattern:
            reference = CholeskySolver(ev.system.pattern, backend)
            reference.factor(ev.system.matrix)
        floor += _floor(reference, ev.system.matrix, rhs)
    step /= steps
    floor /= steps
    per_strain = steps / (state.strain - s0)
    return {
        "n": n,
        "solver": backend,
        "ms_step": 1e3 * step,
        "ms_floor": 1e3 * floor,
        "ratio": step / floor,
        "steps_per_strain": per_strain,
        "s_per_strain": step * per_strain,
        "s_per_strain_lfdem_steps": step * LFDEM_STEPS_PER_STRAIN.get(n, per_strain),
        "pairs": int(state.pair_i.shape[0]),
        "backends": backend_times(ev),
        "contacts": int((state.contact_state != 0).sum()),
    }


def _positions_at(state, sim, strain: float) -> np.ndarray:
    """Positions at ``strain`` (linear interpolation between the two last steps).

    The skin is large enough that the Verlet list (and so the unwrapped frame) never
    changes over the short strain.
    """
    while True:
        new = sim.step(state, sim.evaluate(state))
        if new.pair_i is not state.pair_i:
            raise RuntimeError("Verlet list rebuilt: increase the skin")
        if new.strain >= strain:
            w = (strain - state.strain) / (new.strain - state.strain)
            return (1 - w) * state.positions + w * new.positions
        state = new


def accuracy(n: int, disp_maxes: list[float], strain: float) -> None:
    """rms position error at a fixed strain against a fine predictor-corrector reference."""
    from dataclasses import replace

    base = SuspensionParams(n_particles=n, phi=0.76, sigma=10.0, skin=5.0)
    x, r, side = random_configuration(n, 0.76, np.random.default_rng(2))
    m0 = Model.from_params(base)
    start = initial_state(x, r, (side, side), m0)
    sim0 = simulator(m0, "qdldl")
    for _ in range(300):  # form contacts first
        start = advance(start, sim0.evaluate(start), m0)
    start = replace(start, strain=0.0, strain_rebuild=0.0, disp_na=np.zeros_like(start.disp_na))

    def run(integrator: str, disp_max: float) -> tuple[np.ndarray, float]:
        m = Model.from_params(base.replace(disp_max=disp_max))
        sim = simulator(m, "qdldl", integrator)
        t0 = time.perf_counter()
        pos = _positions_at(start, sim, strain)
        return pos, time.perf_counter() - t0

    ref, _ = run("predictor_corrector", min(disp_maxes) / 4)
    for integ in ("euler", "predictor_corrector"):
        for d in disp_maxes:
            pos, sec = run(integ, d)
            err = float(np.sqrt(np.mean(np.sum((pos - ref) ** 2, axis=1))))
            print(f"  {integ:>19s} disp_max={d:.0e}: rms position error {err:.2e} a "
                  f"after strain {strain} ({sec:.1f} s)")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[500, 2000])
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--warmup-strain", type=float, default=0.05)
    ap.add_argument("--solver", default="auto")
    ap.add_argument("--accuracy", action="store_true", help="Euler vs predictor-corrector")
    args = ap.parse_args()
    if args.accuracy:
        print("accuracy, N=100, phi=0.76, sigma=10 (reference: predictor-corrector, fine dt)")
        accuracy(100, [5e-4, 1e-3, 2e-3, 4e-3], 0.02)
        return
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
                f" at equal steps, {b['s_per_strain'] / ref:.3f} at the transient's dt"
            )
        print(line)
        times = sorted(b["backends"].items(), key=lambda kv: kv[1])
        best = times[0][1]
        listed = ", ".join(f"{k} {v:.2f} ms ({v / best:.1f}x)" for k, v in times)
        print(f"  back-ends on the last matrix (factorization + 2 solves, median): {listed}")


if __name__ == "__main__":
    main()
