"""Benchmark of stage 6: the cost of mu* at the physical N_v, by each estimator.

System: the seed's hard core with its Fermi cut-off (h_HC = 0.02, h_CO = 10, cut-off
radius 13.07: the pair range of a data potential), sigma = 15, pairs counted once.

Figures (numba compilation excluded by a warm-up; each extrapolated linearly from a
short timed run, which is exact for fixed-cost sweeps and configurations):

1. the mechanical route at N_v = 3000 with the default FreeEnergyParams: 7 NVT nodes
   x (200 production + 100 tuning sweeps), dU/dmu recorded every 5 sweeps;
2. the NPT check at N_v = 3000: 1000 + 100 sweeps, a box move every 2 sweeps;
3. the reference, measured in the same run: the paper's estimator at N_v = 1024 with
   N_MC = 25000 configurations per mu, over the default 11-point mu grid (one size
   only; the seed also runs 128 ... 768).

Printed: each wall time, and the ratio of the paper's single-size cost to the
mechanical route's. Target (issue 7): a state point's mu* at the physical N_v in
under 20 minutes on 2 cores.

    .venv/bin/python benchmarks/bench_freeenergy.py
"""

from __future__ import annotations

import time

import numpy as np

from forcespace.freeenergy.curve import FreeEnergyParams
from forcespace.freeenergy.uniform import uniform_energies
from forcespace.montecarlo.sample import monte_carlo
from forcespace.potential.analytic import hard_core_potential


def timed(fn, *args, **kwargs) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    """(wall, process CPU) seconds of one call."""
    t0, c0 = time.perf_counter(), time.process_time()
    fn(*args, **kwargs)
    return time.perf_counter() - t0, time.process_time() - c0


def main() -> None:
    v = hard_core_potential()
    p = FreeEnergyParams()
    rng = np.random.default_rng(0)

    # warm-up (compilation)
    uniform_energies(v, 0.36, 64, 2, p.sigma, rng)
    small = {"n_vertices": 64, "n_tune_sweeps": 0, "record_every": 1}
    monte_carlo(v, p.mc_params("nvt", 2, p.f_p_star).replace(**small))
    monte_carlo(v, p.mc_params("npt", 10, p.f_p_star).replace(box_move_every=1, **small))

    n_short, n_conf = 20, 10
    nvt = p.mc_params("nvt", n_short, p.f_p_star).replace(n_tune_sweeps=0, mu_init=0.36)
    npt = p.mc_params("npt", n_short, p.f_p_star).replace(n_tune_sweeps=0)
    per_nvt = np.array(timed(monte_carlo, v, nvt)) / n_short
    per_npt = np.array(timed(monte_carlo, v, npt)) / n_short
    per_conf = np.array(timed(uniform_energies, v, 0.36, 1024, n_conf, p.sigma, rng)) / n_conf

    mech = len(p.mechanical_mu) * (p.n_sweeps + p.n_tune_sweeps) * per_nvt
    npt_total = (p.npt_sweeps + p.n_tune_sweeps) * per_npt
    paper = 25000 * len(p.mu_grid) * per_conf
    print("figure                                   per unit (wall/CPU)     total (wall/CPU)")
    rows = [
        (f"mechanical, N_v=3000, {len(p.mechanical_mu)} nodes x "
         f"{p.n_sweeps + p.n_tune_sweeps} sweeps", per_nvt, "sweep", mech),
        (f"NPT check, N_v=3000, {p.npt_sweeps + p.n_tune_sweeps} sweeps", per_npt, "sweep",
         npt_total),
        (f"paper, N_v=1024, N_MC=25000, {len(p.mu_grid)} mu", per_conf, "config", paper),
    ]  # fmt: skip
    for name, per, unit, total in rows:
        print(f"{name:<40} {per[0] * 1e3:7.1f}/{per[1] * 1e3:7.1f} ms/{unit:<6} "
              f"{total[0] / 60:7.1f}/{total[1] / 60:7.1f} min")  # fmt: skip
    print(f"ratio paper(N_v=1024) / mechanical(N_v=3000), CPU: {paper[1] / mech[1]:.2f}")
    both = (mech[1] + npt_total[1]) / 60
    print(f"mu* at the physical N_v (mechanical), CPU: {mech[1] / 60:.1f} min; "
          f"with the NPT check {both:.1f} min (target < 20 min)")  # fmt: skip


if __name__ == "__main__":
    main()
