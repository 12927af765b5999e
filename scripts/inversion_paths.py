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
4. ``--salr-alphas`` x ``--salr-betas``: a family outside (1)-(3), short-range
   attraction and a longer-range repulsive barrier (the SALR potentials that make
   finite clusters in simple fluids), V = alpha (-ln g2) + beta Lambda((|h| - r_b)/w_b)
   with the hat Lambda(x) = max(0, 1 - |x|), r_b = ``--salr-centre``, w_b =
   ``--salr-width``: does a clustered fluid exist, i.e. a converged chain whose g2 peak
   is far above the fluid side's 1.5, from both starts?

5. ``--gem-eps`` x ``--gem-widths``: bounded, cluster-forming potentials. A stable pair
   potential cannot be negative at |h| -> 0 (N vertices collapsed on one point cost
   N^2 V(0)/2, which must be >= -N B: Ruelle's H-stability), yet the data's g2 is
   largest there. Bounded repulsions whose Fourier transform changes sign make exactly
   that: clusters of overlapping particles (the generalized exponential model
   V = eps exp(-(|h|/s)^n), n > 2; Likos, Mladek, Gottwald, Kahl, J. Chem. Phys. 126,
   224502 (2007)). Does one give a converged fluid with the data's g2 peak?

6. ``--imc-gem eps,s``: the inversion of (2) started from that potential of (5) instead
   of the ideal gas (``invert_potential(start_table=...)``): can Newton steps reshape a
   stable cluster state into the data's?

``--sections`` picks which of 1-6 run (default 1,2,3).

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
    from forcespace.montecarlo.inversion import RefineParams, pmf_start, potential_params_of

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--root", default="forcespace-demo")
    ap.add_argument("--point", default="0.76,10")
    ap.add_argument("--alphas", default="0.05,0.07,0.09,0.1,0.2")
    ap.add_argument("--sweeps", type=int, default=600, help="sweeps of each alpha chain")
    ap.add_argument("--iterations", type=int, default=14)
    ap.add_argument("--max-step", type=float, default=0.3)
    ap.add_argument("--verify-sweeps", type=int, default=2000)
    ap.add_argument("--verify-below", type=float, default=4.0)
    ap.add_argument("--salr-alphas", default="0.1,0.2,0.4")
    ap.add_argument("--salr-betas", default="0.25,0.5,1")
    ap.add_argument("--salr-centre", type=float, default=1.0)
    ap.add_argument("--salr-width", type=float, default=0.7)
    ap.add_argument("--gem-eps", default="1,3,10")
    ap.add_argument("--gem-widths", default="1,2,4")
    ap.add_argument("--gem-exponent", type=float, default=4.0)
    ap.add_argument("--imc-gem", default="3,4", help="eps,s of the start of section 6")
    ap.add_argument("--sections", default="1,2,3", help="which of the sections 1-4 to run")
    ap.add_argument("--seed", type=int, default=3)
    args = ap.parse_args(argv)
    sections = {int(x) for x in args.sections.split(",")}
    phi, sig = (float(x) for x in args.point.split(","))
    (point,) = load_points(args.root, [(phi, sig)])
    refine = RefineParams(n_iterations=args.iterations, max_step=args.max_step)
    bins = comparison_bins(point.corr, refine.rebin, refine.r_min, refine.r_max, refine.min_counts)
    pot_params = potential_params_of(point.pot)
    print(
        f"# {point.label}: N_v {point.n_v}, mu {point.mu:.4f}, {bins.index.size} bins, "
        f"r in [{refine.r_min}, {refine.r_max}], data g2 max {np.asarray(point.corr.g2).max():.1f}"
    )
    pmf = pmf_start(point.pot, point.corr, refine.r_min)
    if 1 in sections:
        scaled_pmf(point, pmf, pot_params, bins, args)
    if 4 in sections:
        salr(point, pmf, pot_params, bins, args)
    if 5 in sections:
        gem(point, pot_params, bins, args)
    if 6 in sections:
        eps, width = (float(x) for x in args.imc_gem.split(","))
        table = eps * np.exp(-((radius_grid(point) / width) ** args.gem_exponent))
        title = (
            f"6. Inverse Monte Carlo from eps exp(-(|h|/s)^{args.gem_exponent:g}), "
            f"eps {eps:g}, s {width:g}"
        )
        inverse_monte_carlo(point, refine, bins, args, {2}, table, title)
    if sections & {2, 3}:
        inverse_monte_carlo(point, refine, bins, args, sections)
    return 0


def radius_grid(point) -> np.ndarray:
    """|h| at the centres of the g2 bins (the potential tables' nodes)."""
    xe = np.asarray(point.pot.x_edges, dtype=float)
    ye = np.asarray(point.pot.y_edges, dtype=float)
    xc, yc = 0.5 * (xe[1:] + xe[:-1]), 0.5 * (ye[1:] + ye[:-1])
    return np.hypot(xc[:, None], yc[None, :])


def row(run, c, n_v: int) -> str:
    """chi2, acceptance, the largest sampled g2, E/N_v by quarter, tau_E, converged."""
    q = [f"{x.mean():.2f}" for x in np.array_split(np.asarray(run.energy) / n_v, 4)]
    return (
        f"{c.chi2_per_dof:.2f} | {run.vertex_acceptance:.3f} | {c.g_sampled.max():.1f} | "
        f"{', '.join(q)} | {run.tau_energy:.0f} | {run.converged} |"
    )


def salr(point, pmf, pot_params, bins, args) -> None:
    from forcespace.potential.invert import potential_from_v2

    xe, ye = point.pot.x_edges, point.pot.y_edges
    r = radius_grid(point)
    bump = np.maximum(0.0, 1.0 - np.abs(r - args.salr_centre) / args.salr_width)
    print(
        f"\n## 4. V = alpha (-ln g2) + beta Lambda((|h| - {args.salr_centre:g})/"
        f"{args.salr_width:g}) + the paper's core, {args.sweeps} sweeps"
    )
    top = np.asarray(point.corr.g2).max()
    print(f"| alpha | beta | start | chi2/bin | acceptance | MC g2 max (data: {top:.1f}) "
          "| E/N_v by quarter | tau_E | converged |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    for alpha in (float(a) for a in args.salr_alphas.split(",")):
        for beta in (float(b) for b in args.salr_betas.split(",")):
            table = alpha * pmf + beta * bump
            pot = potential_from_v2(xe, ye, table, pot_params)
            for start in ("data", "random"):
                run, c = chain(point, pot, bins, args.sweeps, start, args.seed)
                print(f"| {alpha:g} | {beta:g} | {start} | {row(run, c, point.n_v)}", flush=True)


def gem(point, pot_params, bins, args) -> None:
    from forcespace.montecarlo.compare import sampled_pair_correlation
    from forcespace.potential.invert import potential_from_v2

    xe, ye = point.pot.x_edges, point.pot.y_edges
    r = radius_grid(point)
    n = args.gem_exponent
    top = np.asarray(point.corr.g2).max()
    print(f"\n## 5. V = eps exp(-(|h|/s)^{n:g}) + the paper's core, {args.sweeps} sweeps")
    print(f"| eps | s | start | chi2/bin | acceptance | MC g2 max (data: {top:.1f}) "
          "| E/N_v by quarter | tau_E | converged |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    shapes = [("data", radial_annuli(point.corr))]
    for eps in (float(a) for a in args.gem_eps.split(",")):
        for width in (float(b) for b in args.gem_widths.split(",")):
            pot = potential_from_v2(xe, ye, eps * np.exp(-((r / width) ** n)), pot_params)
            for start in ("data", "random"):
                run, c = chain(point, pot, bins, args.sweeps, start, args.seed)
                print(f"| {eps:g} | {width:g} | {start} | {row(run, c, point.n_v)}", flush=True)
            pc = sampled_pair_correlation(run, point.corr.params)
            shapes.append((f"eps {eps:g}, s {width:g} (random start)", radial_annuli(pc)))
    print("\nRadial g2 by annulus (the shape of the clustering):")
    print("| g2 of | " + " | ".join(f"{a:g}-{b:g}" for a, b in ANNULI) + " |")
    print("|---|" + "---|" * len(ANNULI))
    for name, values in shapes:
        print(f"| {name} | " + " | ".join(f"{v:.2f}" for v in values) + " |")


ANNULI = ((0, 0.1), (0.1, 0.3), (0.3, 0.5), (0.5, 1), (1, 2), (2, 3), (3, 4), (4, 5), (5, 6),
          (6, 7), (7, 8))  # fmt: skip


def radial_annuli(pc) -> list[float]:
    """Radial g2 of a PairCorrelation averaged over each annulus of ``ANNULI``."""
    e = np.asarray(pc.r_edges, dtype=float)
    n, area = np.asarray(pc.n_v, dtype=float), np.asarray(pc.area, dtype=float)
    pairs = np.asarray(pc.radial_counts, dtype=float).sum(axis=0)
    ideal = np.sum(n * (n - 1) / area) * np.pi * (e[1:] ** 2 - e[:-1] ** 2)
    out = []
    for a, b in ANNULI:
        sel = (e[:-1] >= a - 1e-9) & (e[1:] <= b + 1e-9)
        out.append(float(pairs[sel].sum() / ideal[sel].sum()))
    return out


def scaled_pmf(point, pmf, pot_params, bins, args) -> None:
    from forcespace.potential.invert import potential_from_v2

    print("\n## 1. V = alpha (-ln g2) + the paper's core")
    print("| alpha | start | chi2/bin | acceptance | MC g2 max | E/N_v first -> last quarter |")
    print("|---|---|---|---|---|---|")
    for alpha in (float(a) for a in args.alphas.split(",")):
        pot = potential_from_v2(point.pot.x_edges, point.pot.y_edges, alpha * pmf, pot_params)
        for start in ("data", "random"):
            run, c = chain(point, pot, bins, args.sweeps, start, args.seed)
            q = np.array_split(np.asarray(run.energy) / point.n_v, 4)
            print(f"| {alpha:g} | {start} | {c.chi2_per_dof:.2f} | {run.vertex_acceptance:.3f} "
                  f"| {c.g_sampled.max():.1f} | {q[0].mean():.2f} -> {q[-1].mean():.2f} |",
                  flush=True)  # fmt: skip


def inverse_monte_carlo(
    point,
    refine,
    bins,
    args,
    sections,
    start_table=None,
    title="2. Inverse Monte Carlo from the ideal gas",
) -> None:
    from forcespace.montecarlo.inversion import invert_potential, iteration_potential

    print(f"\n## {title}")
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
        start_table=start_table,
    )  # fmt: skip
    print("| iteration | chi2/bin | transposed | chain converged | energy drift z | "
          "acceptance | step after |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    for k in range(h.chi2.size):
        print(f"| {k} | {h.chi2[k]:.2f} | {h.transposed_chi2[k]:.2f} | "
              f"{bool(h.chain_converged[k])} | {h.energy_drift[k]:.1f} | "
              f"{h.vertex_acceptance[k]:.3f} | {h.step[k]:.3f} |")  # fmt: skip
    print(f"best {h.best} (converged: {h.converged}), chi2 {h.chi2[h.best]:.2f}")
    if 3 not in sections:
        return
    # every sample that came close to the data, trusted or not, and the best trusted one
    close = [k for k in range(h.chi2.size) if h.chi2[k] <= args.verify_below]
    print("\n## 3. Potentials run long: equilibrium, or a chain passing through?")
    print("| iteration | start | sweeps | chi2/bin | acceptance | E/N_v by quarter | tau_E "
          "| converged |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|")
    for k in sorted(set(close) | {int(h.best)}):
        pot = iteration_potential(point.pot, point.corr, refine, h, k, start_table)
        for start in ("data", "random"):
            run, c = chain(point, pot, bins, args.verify_sweeps, start, args.seed + 18)
            q = [f"{x.mean():.1f}" for x in np.array_split(np.asarray(run.energy) / point.n_v, 4)]
            print(f"| {k} | {start} | {args.verify_sweeps} | {c.chi2_per_dof:.2f} | "
                  f"{run.vertex_acceptance:.3f} | {', '.join(q)} | {run.tau_energy:.0f} | "
                  f"{run.converged} |", flush=True)  # fmt: skip


if __name__ == "__main__":
    raise SystemExit(main())
