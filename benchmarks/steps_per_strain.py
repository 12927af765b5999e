"""Measure forcespace's own time steps per unit strain in steady state on a (phi, sigma) grid.

    python benchmarks/steps_per_strain.py [--n 500] [--phi 0.76 0.78 0.80]
        [--sigma 1 10 100] [--equilibration 1.0] [--window 0.3] [--disp-max 1e-3]
        [--max-minutes 20] [--springs explicit|implicit] [--out steps.json]

For each state point a random start is sheared (stress control, the paper's model,
Euler, ``--disp-max``) for ``--equilibration`` strain, then the steps taken over the
next ``--window`` strain are counted (one rheology row every ``record_interval``
steps). Printed, per point: steps per unit strain, our count against LF_DEM's step
model (``forcespace.estimate.lfdem_steps_per_strain``), the mean shear rate and the
seconds per step. A point that jams (the shear rate goes to zero) or runs past
``--max-minutes`` is reported as such, with the steps per strain seen so far.

``--out`` writes the table as JSON in the format of
``forcespace/data/steps_per_strain.json``, which ``forcespace estimate`` fits
(:func:`forcespace.estimate.fit_step_model`).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse
import datetime as dt
import json
import platform
import time

import numpy as np

from forcespace.errors import ConvergenceError
from forcespace.estimate import lfdem_steps_per_strain
from forcespace.suspension.params import SuspensionParams
from forcespace.suspension.run import simulate


class _OutOfTime(Exception):
    pass


def measure(
    n: int,
    phi: float,
    sigma: float,
    equilibration: float,
    window: float,
    disp_max: float,
    max_s: float,
    seed: int,
    springs: str = "explicit",
) -> dict:
    """Steady-state steps per strain at one point (see the module docstring)."""
    record = 10
    p = SuspensionParams(
        n_particles=n, phi=phi, sigma=sigma, disp_max=disp_max, seed=seed,
        equilibration_strain=equilibration, n_snapshots=2, snapshot_strain_interval=window,
        record_interval=record, max_overlap=1.0, springs=springs,
    )  # fmt: skip
    start = time.perf_counter()
    seen: list[float] = []  # strain at every recorded row (one per ``record`` steps)

    def watch(done: int, total: int, message: str = "") -> None:
        seen.append(done / 1000.0)
        if time.perf_counter() - start > max_s:
            raise _OutOfTime

    status = "steady"
    try:
        traj = simulate(p, progress=watch)
        strain, rate = traj.rheology.strain, traj.rheology.shear_rate
    except (_OutOfTime, ConvergenceError) as exc:
        status = "out_of_time" if isinstance(exc, _OutOfTime) else "jammed"
        out = {
            "phi": phi, "sigma": sigma, "n_particles": n, "status": status,
            "strain_reached": seen[-1] if seen else 0.0, "wall_s": time.perf_counter() - start,
            "disp_max": disp_max, "springs": springs,
        }  # fmt: skip
        half = len(seen) // 2  # the second half of the run: a lower bound if not yet steady
        if len(seen) > 10 and seen[-1] > seen[half]:
            out["steps_per_strain_late"] = (len(seen) - 1 - half) * record / (seen[-1] - seen[half])
            out["strain_late_from"] = seen[half]
        return out
    wall = time.perf_counter() - start
    steady = strain >= equilibration
    rows = int(steady.sum())
    steps = traj.steps_per_strain(equilibration)
    total_steps = len(strain) * record
    return {
        "phi": phi, "sigma": sigma, "n_particles": n, "status": status,
        "steps_per_strain": steps, "equilibration_steps_per_strain": float(
            (len(strain) - rows) * record / max(equilibration, 1e-12)),
        "mean_shear_rate": float(np.mean(rate[steady])),
        "ms_per_step": 1e3 * wall / total_steps, "wall_s": wall, "disp_max": disp_max,
        "springs": springs,
    }  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=500)
    ap.add_argument("--phi", type=float, nargs="+", default=[0.76, 0.78, 0.80])
    ap.add_argument("--sigma", type=float, nargs="+", default=[1.0, 10.0, 100.0])
    ap.add_argument("--equilibration", type=float, default=1.0)
    ap.add_argument("--window", type=float, default=0.3)
    ap.add_argument("--disp-max", type=float, default=1e-3)
    ap.add_argument("--max-minutes", type=float, default=20.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--springs", choices=("explicit", "implicit"), default="explicit")
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    simulate(SuspensionParams(n_particles=50, equilibration_strain=0.001, n_snapshots=1))
    print(
        f"N = {args.n}, springs {args.springs}, disp_max = {args.disp_max}, "
        f"equilibration {args.equilibration}, window {args.window}"
    )
    print(
        f"{'phi':>5s} {'sigma':>6s} {'steps/strain':>12s} {'vs LF_DEM model':>15s} "
        f"{'rate':>9s} {'ms/step':>8s} {'wall s':>7s}  status"
    )
    points = []
    for phi in args.phi:
        for sigma in args.sigma:
            r = measure(
                args.n,
                phi,
                sigma,
                args.equilibration,
                args.window,
                args.disp_max,
                60.0 * args.max_minutes,
                args.seed,
                args.springs,
            )
            points.append(r)
            if r["status"] == "steady":
                ref = lfdem_steps_per_strain(phi, sigma, args.disp_max)
                print(
                    f"{phi:5.3f} {sigma:6g} {r['steps_per_strain']:12.0f} "
                    f"{r['steps_per_strain'] / ref:15.3f} {r['mean_shear_rate']:9.3g} "
                    f"{r['ms_per_step']:8.2f} {r['wall_s']:7.0f}  steady",
                    flush=True,
                )
            else:
                late = r.get("steps_per_strain_late", float("nan"))
                print(
                    f"{phi:5.3f} {sigma:6g} {late:12.0f} {'-':>15s} {'-':>9s} {'-':>8s} "
                    f"{r['wall_s']:7.0f}  {r['status']} at strain {r['strain_reached']:.3f} "
                    f"(steps/strain over the second half of the run)",
                    flush=True,
                )
            if args.out:
                table = {
                    "description": "forcespace's steady-state steps per unit strain "
                    "(benchmarks/steps_per_strain.py)",
                    "measured": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
                    "machine": f"{platform.machine()} {os.cpu_count()} cpu",
                    "equilibration_strain": args.equilibration, "window_strain": args.window,
                    "points": points,
                }  # fmt: skip
                with open(args.out, "w", encoding="utf-8") as fh:
                    json.dump(table, fh, indent=1)


if __name__ == "__main__":
    main()
