"""Is the steady-state rheology converged in the time step? disp_max against its results.

    python benchmarks/timestep_convergence.py [--n 500] [--phi 0.78] [--sigma 10]
        [--disp-max 1e-3 2e-3 4e-3] [--equilibration 1.0] [--strain 2.0] [--seed 1]
        [--springs explicit|implicit] [--explicit-reference]

For each ``--disp-max`` the same random start (``--seed``) is sheared at (phi, sigma)
under stress control; after ``--equilibration`` strain the time-weighted steady-state
eta_r, mu = sigma_xy / P and the shear rate are averaged over ``--strain`` strain
(batch-means errors over 10 blocks, ``forcespace.suspension.summary.time_weighted_mean``).
Printed per disp_max: the averages with errors, their deviation from the smallest
disp_max in units of the combined error, steps per strain and wall time. The time
step is a numerical parameter: a larger disp_max is acceptable where the deviations
stay within the statistical errors. ``--springs`` chooses the contact-spring scheme
(forcespace.suspension.step); with ``--explicit-reference`` the first row, against
which the deviations are measured, is the explicit scheme at the smallest disp_max.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse
import math
import time

from forcespace.suspension.params import SuspensionParams
from forcespace.suspension.run import simulate
from forcespace.suspension.summary import time_weighted_mean


def steady_averages(
    n: int,
    phi: float,
    sigma: float,
    disp_max: float,
    equilibration: float,
    strain: float,
    seed: int,
    springs: str = "explicit",
) -> dict:
    """Time-weighted steady-state eta_r, mu and shear rate at one disp_max."""
    record = 10
    p = SuspensionParams(
        n_particles=n, phi=phi, sigma=sigma, disp_max=disp_max, seed=seed,
        equilibration_strain=equilibration, n_snapshots=2, snapshot_strain_interval=strain,
        record_interval=record, springs=springs,
    )  # fmt: skip
    start = time.perf_counter()
    traj = simulate(p)
    rh = traj.rheology
    wall = time.perf_counter() - start
    mask = rh.strain >= equilibration
    dt = rh.dt[mask]
    sxy, sxy_e = time_weighted_mean(rh.sigma_xy[mask], dt, 10)
    rate, rate_e = time_weighted_mean(rh.shear_rate[mask], dt, 10)
    press, press_e = time_weighted_mean(rh.pressure[mask], dt, 10)
    eta = sxy / rate
    mu = sxy / press
    return {
        "disp_max": disp_max, "eta": eta, "eta_err": eta * math.hypot(sxy_e / sxy, rate_e / rate),
        "mu": mu, "mu_err": mu * math.hypot(sxy_e / sxy, press_e / press),
        "rate": rate, "rate_err": rate_e,
        "steps_per_strain": traj.steps_per_strain(equilibration),
        "wall_s": wall,
    }  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=500)
    ap.add_argument("--phi", type=float, default=0.78)
    ap.add_argument("--sigma", type=float, default=10.0)
    ap.add_argument("--disp-max", type=float, nargs="+", default=[1e-3, 2e-3, 4e-3])
    ap.add_argument("--equilibration", type=float, default=1.0)
    ap.add_argument("--strain", type=float, default=2.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--springs", choices=("explicit", "implicit"), default="explicit")
    ap.add_argument("--explicit-reference", action="store_true")
    args = ap.parse_args()
    simulate(SuspensionParams(n_particles=50, equilibration_strain=0.001, n_snapshots=1))
    print(
        f"N = {args.n}, phi = {args.phi}, sigma = {args.sigma}, seed {args.seed}, "
        f"average over strain {args.equilibration} .. {args.equilibration + args.strain}"
    )
    print(
        f"{'springs':>8s} {'disp_max':>8s} {'eta_r':>16s} {'dev':>6s} {'mu':>16s} {'dev':>6s} "
        f"{'rate':>18s} {'steps/strain':>12s} {'wall s':>7s}"
    )
    ref = None
    runs = [(args.springs, d) for d in sorted(args.disp_max)]
    if args.explicit_reference:
        runs.insert(0, ("explicit", min(args.disp_max)))
    for springs, d in runs:
        r = steady_averages(
            args.n, args.phi, args.sigma, d, args.equilibration, args.strain, args.seed, springs
        )
        ref = ref or r

        def dev(name: str, r: dict = r, ref: dict = ref) -> float:
            err = math.hypot(r[name + "_err"], ref[name + "_err"])
            return (r[name] - ref[name]) / err if err > 0 else 0.0

        print(
            f"{springs:>8s} {d:8.1e} {r['eta']:9.4g} ± {r['eta_err']:<5.2g} {dev('eta'):+6.2f} "
            f"{r['mu']:9.4f} ± {r['mu_err']:<5.2g} {dev('mu'):+6.2f} "
            f"{r['rate']:10.4g} ± {r['rate_err']:<5.2g} {r['steps_per_strain']:12.0f} "
            f"{r['wall_s']:7.0f}",
            flush=True,
        )


if __name__ == "__main__":
    main()
