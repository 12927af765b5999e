"""How much of the data's g2 is the tiling's topology? (docs/theory.md, "the vertices are bonded")

For each state point of a finished study, the radial pair counts of stage 3 split by
:func:`forcespace.correlation.topology.topological_pairs` into bonded voids (one contact
force apart) and voids of one tile, per annulus; beside them the quantiles of the
contact forces |f| (the bond lengths in force space) and the excess number of vertices
within |h| < R of a vertex over an ideal gas at the same density,

    n_ex(R) = <pairs within R> / N_v - (N_v - 1) pi R^2 / A,

whose large-R value is S(k -> 0) - 1 of the vertex gas.

Usage (the table in docs/theory.md):

    .venv/bin/python scripts/g2_topology.py --root forcespace-demo
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from theory_diagnosis import load_points

ANNULI = ((0.0, 0.1), (0.1, 0.3), (0.3, 0.5), (0.5, 1.0), (1.0, 2.0), (2.0, 3.0))
RADII = (1.0, 2.0, 3.0)


def excess_neighbours(corr, radius: float) -> float:
    edges = np.asarray(corr.r_edges)
    inside = edges[1:] <= radius + 1e-9
    n_v = np.asarray(corr.n_v, dtype=float)
    area = np.asarray(corr.area, dtype=float)
    pairs = np.asarray(corr.radial_counts, dtype=float)[:, inside].sum(axis=1)
    return float(np.mean(pairs / n_v - (n_v - 1) * np.pi * radius**2 / area))


def main(argv: list[str] | None = None) -> int:
    from forcespace.correlation.topology import topological_pairs

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--root", default="forcespace-demo", help="a finished study's folder")
    ap.add_argument("--points", default="", help="phi,sigma;phi,sigma (default: all)")
    args = ap.parse_args(argv)
    from forcespace.study.config import load_study
    from forcespace.study.pipeline import REGISTRY

    if args.points:
        points = [tuple(float(x) for x in p.split(",")) for p in args.points.split(";")]
    else:
        study = load_study(Path(args.root) / "study.toml", registry=REGISTRY)
        points = [(p.phi, p.sigma) for p in study.grid]
    head = "".join(f" bond/tile {a:g}-{b:g}".ljust(20) for a, b in ANNULI)
    print(f"{'point':18s} {'N_v':>5s} {'rho':>5s} {'|f| q10/50/90':>17s} " + head)
    for p in load_points(args.root, points):
        split = topological_pairs(p.series.tilings, p.corr)
        e = split.r_edges
        cells = []
        for a, b in ANNULI:
            sel = (e[:-1] >= a - 1e-9) & (e[1:] <= b + 1e-9)
            tot = split.total[sel].sum()
            bond, tile = split.bonded[sel].sum() / tot, split.same_tile[sel].sum() / tot
            cells.append(f" {bond:.2f}/{tile:.2f}".ljust(20))
        q = split.edge_force_quantiles
        rho = p.corr.mean_n_v / p.corr.mean_area
        print(
            f"{p.label:18s} {p.corr.mean_n_v:5.0f} {rho:5.2f} {q[0]:5.2f}/{q[2]:4.2f}/{q[4]:5.2f} "
            + "".join(cells)
        )
    print()
    print(f"{'point':18s} " + " ".join(f"n_ex(R={r:g})".rjust(11) for r in RADII))
    for p in load_points(args.root, points):
        print(f"{p.label:18s} " + " ".join(f"{excess_neighbours(p.corr, r):11.2f}" for r in RADII))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
