"""Is there a fluid pair potential between the ideal gas and the data's g2? (docs/theory.md 3)

Three measurements at one state point of a finished study (default: the demo's
(0.76, 10)), every chain NVT at the data's N_v and tiling box (``physical_box``,
``data_mu``), with jump moves, and compared with the data's g2 on the inversion's bins
(``g2_chi2``, chi2 per bin over r_min <= |h| <= r_max):

1. ``--alphas``: the scaled potential of mean force V = alpha (-ln g2) (plus the
   paper's hard core), from the data's vertices and from a random gas: chi2, the
   vertex acceptance and the largest sampled g2 against the data's.
2. ``--iterations``: the refine stage's inversion with its defaults (inverse Monte
   Carlo from the ideal gas, steps of at most ``--max-step``, backtracking): chi2, the
   chain's convergence flag and drift per iteration (the inversion's own history).
3. ``--verify-sweeps``: every potential of (2) whose short sample came within
   ``--verify-below`` chi2 per bin of the data, and the best trusted one, run again for
   that many sweeps from both starts: is its chi2 that of an equilibrium state, or of a
   chain passing through?

Usage (the tables of docs/theory.md, section 3; about 40 minutes on the shared 2-core
machine):

    .venv/bin/python scripts/inversion_paths.py --root forcespace-demo
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from theory_diagnosis import load_points


def chain(point, potential, bins, sweeps: int, start: str, seed: int):
    from forcespace.montecarlo import MonteCarloParams, monte_carlo
    from forcespace.montecarlo.compare import sampled_g2_chi2
    from forcespace.montecarlo.inversion import data_configuration

    mc = MonteCarloParams(
        n_vertices=point.n_v, sigma=point.sigma, mu_init=point.mu, ensemble="nvt",
        seed=seed, n_sweeps=sweeps, n_tune_sweeps=100, record_every=5,
        n_saved_frames=min(400, sweeps // 5), jump_fraction=0.5,
    )  # fmt: skip
    init = data_configuration(point.series.tilings, point.n_v, 1) if start == "data" else None
    run = monte_carlo(potential, mc, initial_s=init)
    chi2, _ = sampled_g2_chi2(run, point.corr, bins, 10, seed)
    return run, chi2


def main(argv: list[str] | None = None) -> int:
    from forcespace.montecarlo.compare import comparison_bins
    from forcespace.montecarlo.inversion import (
        RefineParams,
        invert_potential,
        iteration_potential,
        pmf_start,
        potential_params_of,
    )
    from forcespace.potential.invert import potential_from_v2

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--root", default="forcespace-demo")
    ap.add_argument("--point", default="0.76,10")
    ap.add_argument("--alphas", default="0.05,0.07,0.09,0.1,0.2")
    ap.add_argument("--sweeps", type=int, default=600, help="sweeps of each alpha chain")
    ap.add_argument("--iterations", type=int, default=14)
    ap.add_argument("--max-step", type=float, default=0.3)
    ap.add_argument("--verify-sweeps", type=int, default=2000)
    ap.add_argument("--verify-below", type=float, default=4.0)
    ap.add_argument("--seed", type=int, default=3)
    args = ap.parse_args(argv)
    phi, sig = (float(x) for x in args.point.split(","))
    (point,) = load_points(args.root, [(phi, sig)])
    refine = RefineParams(n_iterations=args.iterations, max_step=args.max_step)
    bins = comparison_bins(point.corr, refine.rebin, refine.r_min, refine.r_max, refine.min_counts)
    pot_params = potential_params_of(point.pot)
    print(
        f"# {point.label}: N_v {point.n_v}, mu {point.mu:.4f}, {bins.index.size} bins, "
        f"r in [{refine.r_min}, {refine.r_max}], data g2 max {np.asarray(point.corr.g2).max():.1f}"
    )
    print("\n## 1. V = alpha (-ln g2) + the paper's core")
    print("| alpha | start | chi2/bin | acceptance | MC g2 max | E/N_v first -> last quarter |")
    print("|---|---|---|---|---|---|")
    pmf = pmf_start(point.pot, point.corr, refine.r_min)
    for alpha in (float(a) for a in args.alphas.split(",")):
        pot = potential_from_v2(point.pot.x_edges, point.pot.y_edges, alpha * pmf, pot_params)
        for start in ("data", "random"):
            run, c = chain(point, pot, bins, args.sweeps, start, args.seed)
            q = np.array_split(np.asarray(run.energy) / point.n_v, 4)
            print(f"| {alpha:g} | {start} | {c.chi2_per_dof:.2f} | {run.vertex_acceptance:.3f} "
                  f"| {c.g_sampled.max():.1f} | {q[0].mean():.2f} -> {q[-1].mean():.2f} |",
                  flush=True)  # fmt: skip
    print("\n## 2. Inverse Monte Carlo from the ideal gas")
    from forcespace.montecarlo import MonteCarloParams
    from forcespace.montecarlo.inversion import data_configuration

    mc = MonteCarloParams(
        n_vertices=point.n_v, sigma=point.sigma, mu_init=point.mu, ensemble="nvt",
        seed=args.seed,
    )  # fmt: skip

    def keep(done: int, total: int, info: str) -> None:
        print(f"  iteration {done}: {info}", flush=True)

    _, h = invert_potential(
        point.pot, point.corr, mc, refine, progress=keep,
        initial_s=data_configuration(point.series.tilings, point.n_v, 1),
    )  # fmt: skip
    print("| iteration | chi2/bin | transposed | chain converged | energy drift z | "
          "acceptance | step after |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    for k in range(h.chi2.size):
        print(f"| {k} | {h.chi2[k]:.2f} | {h.transposed_chi2[k]:.2f} | "
              f"{bool(h.chain_converged[k])} | {h.energy_drift[k]:.1f} | "
              f"{h.vertex_acceptance[k]:.3f} | {h.step[k]:.3f} |")  # fmt: skip
    print(f"best {h.best} (converged: {h.converged}), chi2 {h.chi2[h.best]:.2f}")
    # every sample that came close to the data, trusted or not, and the best trusted one
    close = [k for k in range(h.chi2.size) if h.chi2[k] <= args.verify_below]
    print("\n## 3. Potentials run long: equilibrium, or a chain passing through?")
    print("| iteration | start | sweeps | chi2/bin | acceptance | E/N_v by quarter | tau_E "
          "| converged |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|")
    for k in sorted(set(close) | {int(h.best)}):
        pot = iteration_potential(point.pot, point.corr, refine, h, k)
        for start in ("data", "random"):
            run, c = chain(point, pot, bins, args.verify_sweeps, start, args.seed + 18)
            q = [f"{x.mean():.1f}" for x in np.array_split(np.asarray(run.energy) / point.n_v, 4)]
            print(f"| {k} | {start} | {args.verify_sweeps} | {c.chi2_per_dof:.2f} | "
                  f"{run.vertex_acceptance:.3f} | {', '.join(q)} | {run.tau_energy:.0f} | "
                  f"{run.converged} |", flush=True)  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
