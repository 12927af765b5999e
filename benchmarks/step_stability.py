"""Why the adaptive step is what it is: steps per strain and v_max from one equilibrated state.

    python benchmarks/step_stability.py [--n 500] [--phi 0.78] [--sigma 10]
        [--equilibration 0.6] [--strain 0.1] [--seed 1]

A random start is sheared (explicit springs, disp_max 1e-3) for ``--equilibration``
strain; from that one state each (springs, disp_max) of the table below is run for
``--strain`` strain. Printed per run: steps per strain, the median of v_max / rate
(v_max: the largest non-affine or sliding speed, which sets dt = disp_max / v_max) and
of the largest non-affine speed over the rate, the largest overlap and the mean rate.
With explicit springs v_max grows with disp_max (the step sits at the springs'
stability bound, forcespace.suspension.step); with implicit springs it does not, and
the steps fall as 1/disp_max. The reference is the first row, explicit at 1e-3
(LF_DEM's scheme and step).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import time

import numpy as np

from forcespace.suspension.initial import random_configuration
from forcespace.suspension.params import SuspensionParams
from forcespace.suspension.resistance import resolve_solver
from forcespace.suspension.state import Model, initial_state
from forcespace.suspension.step import advance, simulator

RUNS = (
    ("explicit", 1e-3),
    ("explicit", 2e-3),
    ("explicit", 4e-3),
    ("implicit", 1e-3),
    ("implicit", 2e-3),
    ("implicit", 4e-3),
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=500)
    ap.add_argument("--phi", type=float, default=0.78)
    ap.add_argument("--sigma", type=float, default=10.0)
    ap.add_argument("--equilibration", type=float, default=0.6)
    ap.add_argument("--strain", type=float, default=0.1)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    n = args.n
    base_params = SuspensionParams(n_particles=n, phi=args.phi, sigma=args.sigma, disp_max=1e-3)
    model = Model.from_params(base_params)
    x, r, side = random_configuration(n, args.phi, np.random.default_rng(args.seed))
    state = initial_state(x, r, (side, side), model)
    sim0 = simulator(model, resolve_solver("auto", n))
    while state.strain < args.equilibration:
        state = advance(state, sim0.evaluate(state), model)
    print(f"N = {n}, phi = {args.phi}, sigma = {args.sigma}: from strain {state.strain:.3f}, "
          f"{args.strain} strain per run")  # fmt: skip
    print(f"{'springs':>8s} {'disp_max':>8s} {'steps/strain':>12s} {'v_max/rate':>10s} "
          f"{'v_na/rate':>9s} {'overlap':>8s} {'rate':>8s} {'wall s':>6s}")  # fmt: skip
    for springs, disp in RUNS:
        m = Model.from_params(base_params.replace(disp_max=disp, springs=springs))
        sim = simulator(m, resolve_solver("auto", n))
        s, rows, start = state, [], time.perf_counter()
        while s.strain < state.strain + args.strain:
            ev = sim.evaluate(s)
            uv = ev.velocity.reshape(n, 3)
            v_na = np.hypot(uv[:, 0] - ev.shear_rate * s.positions[:, 1], uv[:, 1]).max()
            rows.append((disp / ev.dt_accuracy / ev.shear_rate, v_na / ev.shear_rate,
                         ev.max_overlap, ev.shear_rate, ev.dt))  # fmt: skip
            s = advance(s, ev, m)
        a = np.array(rows)
        rate = np.sum(a[:, 3] * a[:, 4]) / np.sum(a[:, 4])
        print(f"{springs:>8s} {disp:8.0e} {len(a) / args.strain:12.0f} {np.median(a[:, 0]):10.1f} "
              f"{np.median(a[:, 1]):9.1f} {a[:, 2].max():8.4f} {rate:8.4g} "
              f"{time.perf_counter() - start:6.0f}", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
