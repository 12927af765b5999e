"""sigma = 1 trajectories with forcespace's and LF_DEM's lubrication choices (issue 17 5b).

`scripts/lfdem_choices.py` measures what the two choices (``lubrication_stress``,
``lubrication_distance``; docs/lfdem.md) do at a fixed configuration. This script runs
whole trajectories with each, so that the structure (the contact number) can follow:

* N = 500, sigma = 1, phi in (0.76, 0.78), the paper's parameters (LF_DEM's disp_max
  1e-3, explicit springs), two starts (seeds 1 and 2) per phi;
* choice ``forcespace`` (dipole, centre) and ``lfdem`` (stresslet, radii_sum);
* each run ``--strain`` strain long (default 4); the steady state is averaged by
  stage ``summarize`` (window detected from strain 1 on, block jackknife);
* printed: eta_r, P, mu, mu_strain and Z (contacts per particle, mean over the same
  window with a batch-means error of 8 blocks) per run, the two starts pooled, and the
  LF_DEM choice over forcespace's with its z-score, and the same ratios start by start
  (the two runs of a start share their initial configuration, so their ratio is the
  sharper measurement).

Issue 17 found forcespace's sigma = 1 pressure 4.5 % low, mu 4.5 % high and Z 19-27 %
low against LF_DEM's runs (which the project does not have); the ratios printed here
are what the choices alone account for.

Usage: ``.venv/bin/python scripts/lfdem_sigma1_runs.py [--strain 4] [--processes 2]``
(about 8 CPU-minutes a run at 4 strain on this machine kind; 8 runs).
"""

from __future__ import annotations

import argparse
import itertools
import math
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from forcespace.suspension.params import SuspensionParams
from forcespace.suspension.run import simulate
from forcespace.suspension.summary import SummaryParams, summarize

CHOICES = {
    "forcespace": {"lubrication_stress": "dipole", "lubrication_distance": "centre"},
    "lfdem": {"lubrication_stress": "stresslet", "lubrication_distance": "radii_sum"},
}
PHIS = (0.76, 0.78)
SEEDS = (1, 2)
EQUILIBRATION = 1.0  # strain before the window; the summary's detection starts here
QUANTITIES = ("eta_r", "pressure", "mu", "mu_strain", "z")


def run(job: tuple[float, str, int, float]) -> tuple[tuple[float, str, int], object]:
    phi, choice, seed, strain = job
    equilibration = EQUILIBRATION
    n_snapshots = 10
    params = SuspensionParams(
        n_particles=500, phi=phi, sigma=1.0, seed=seed, equilibration_strain=equilibration,
        n_snapshots=n_snapshots, snapshot_strain_interval=(strain - equilibration) / n_snapshots,
        **CHOICES[choice],
    )  # fmt: skip
    return (phi, choice, seed), simulate(params)


def contact_number(trajectories, start: float) -> tuple[float, float]:
    """Contacts per particle over strain >= start, time weighted; error of 8 batch means
    per run, combined over the runs."""
    means, errs = [], []
    for traj in trajectories:
        rh = traj.rheology
        m = rh.strain >= start
        z = 2.0 * rh.n_contacts[m] / traj.params.n_particles
        w = rh.dt[m]
        blocks = [
            np.sum(zb * wb) / np.sum(wb)
            for zb, wb in zip(np.array_split(z, 8), np.array_split(w, 8), strict=True)
        ]
        means.append(np.sum(z * w) / np.sum(w))
        errs.append(np.std(blocks, ddof=1) / math.sqrt(len(blocks)))
    mean = float(np.mean(means))
    err = float(math.sqrt(sum(e * e for e in errs)) / len(errs))
    if len(means) > 1:
        err = max(err, float(np.std(means, ddof=1) / math.sqrt(len(means))))
    return mean, err


def summary_row(trajectories, phi: float) -> dict[str, tuple[float, float]]:
    s = summarize(trajectories, SummaryParams(strain_min=EQUILIBRATION), phi=phi, sigma=1.0)
    row = {
        "eta_r": (s.eta_r, s.eta_r_err),
        "pressure": (s.pressure, s.pressure_err),
        "mu": (s.mu, s.mu_err),
        "mu_strain": (s.mu_strain, s.mu_strain_err),
        "z": contact_number(trajectories, s.steady_start_strain),
    }
    row["start"] = (s.steady_start_strain, math.nan)
    return row


def fmt(v: tuple[float, float]) -> str:
    return f"{v[0]:8.4g} +- {v[1]:<7.2g}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--strain", type=float, default=4.0)
    parser.add_argument("--processes", type=int, default=2)
    args = parser.parse_args()
    jobs = [(phi, c, s, args.strain) for phi, c, s in itertools.product(PHIS, CHOICES, SEEDS)]
    with ProcessPoolExecutor(args.processes) as pool:
        trajectories = dict(pool.map(run, jobs))

    head = "  ".join(f"{q:>19}" for q in QUANTITIES)
    print(f"N = 500, sigma = 1, {args.strain:g} strain a run, window from strain {EQUILIBRATION:g}")
    print(f"phi   choice      seed  start  {head}")
    pooled = {}
    for phi, choice in itertools.product(PHIS, CHOICES):
        runs = [trajectories[(phi, choice, s)] for s in SEEDS]
        for seed, traj in zip(SEEDS, runs, strict=True):
            row = summary_row([traj], phi)
            cells = "  ".join(fmt(row[q]) for q in QUANTITIES)
            print(f"{phi:.2f}  {choice:10s}  {seed:4d}  {row['start'][0]:5.2f}  {cells}")
        pooled[(phi, choice)] = summary_row(runs, phi)
        cells = "  ".join(fmt(pooled[(phi, choice)][q]) for q in QUANTITIES)
        print(f"{phi:.2f}  {choice:10s}  both  {pooled[(phi, choice)]['start'][0]:5.2f}  {cells}")
    print()
    print("LF_DEM's choices over forcespace's (two starts pooled), and the z-score of the change")
    print(f"phi   {'  '.join(f'{q:>18}' for q in QUANTITIES)}")
    for phi in PHIS:
        a, b = pooled[(phi, "forcespace")], pooled[(phi, "lfdem")]
        cells = []
        for q in QUANTITIES:
            (va, ea), (vb, eb) = a[q], b[q]
            ratio = vb / va
            z = (vb - va) / math.hypot(ea, eb)
            cells.append(f"{ratio:8.4f} (z {z:+5.1f})")
        print(f"{phi:.2f}  {'  '.join(cells)}")
    print()
    print("The same, start by start (each start's two runs share their initial configuration)")
    print(f"phi   seed  {'  '.join(f'{q:>9}' for q in QUANTITIES)}")
    for phi, seed in itertools.product(PHIS, SEEDS):
        a = summary_row([trajectories[(phi, "forcespace", seed)]], phi)
        b = summary_row([trajectories[(phi, "lfdem", seed)]], phi)
        print(f"{phi:.2f}  {seed:4d}  {'  '.join(f'{b[q][0] / a[q][0]:9.4f}' for q in QUANTITIES)}")
    steps = {k: t.steps_per_strain(1.0) for k, t in trajectories.items()}
    for choice in CHOICES:
        ratios = [steps[(p, choice, s)] / steps[(p, "forcespace", s)] for p in PHIS for s in SEEDS]
        ratio = np.mean(ratios)
        print(f"steps per strain, {choice} / forcespace: {ratio:.3f}")


if __name__ == "__main__":
    main()
