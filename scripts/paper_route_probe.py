"""What the paper's literal route responds to: the potential's anisotropy or its length scale.

Issue 13, item 5. On the workstation study the paper route's mu* correlates with the
simulated mu (r = 0.77, docs/theory.md 5.1a), but so does almost every number of the
tilings: at sigma_box fixed the data's own box area is A_d = sigma^2 (1/mu_d^2 - 1), so
the vertex density rho_v = N_v/A_d and every length of g2 carry the data's mu (r(rho_v,
mu_sim) = 0.994 on that study). The paper's claim is that the *anisotropy* of the
force-space correlations sets mu*. This script asks which one the route actually
responds to, at every point of a finished study (ROOT), by rerunning stage
``paper_route`` with the point's own parameters and seed (``original`` must reproduce
the stored mu*) on the point's bare potential V2 and on four transforms of it:

* ``mirrored``: V(h_x, h_y) -> V(h_x, -h_y), the anisotropy's shear sense reversed
  (lobes at +theta go to -theta); the box family keeps its sense;
* ``rotated``: V(h) -> V(R_90 h), lobes turned by 90 degrees;
* ``isotropic``: the smooth part set to 0 (only the hard core left): no anisotropy;
* ``compressed``: V(h) -> V(h/0.8), every length of the potential 20 % shorter, the
  anisotropy unchanged.

and, as the yardstick of the estimator's own scatter (its effective sample size is about
1), ``reseeded``: the bare V2 with another seed.

mu* is printed at the study's f_p* and at ``--f-p-star`` values (the curve's
eps(mu) at the physical N_v does not depend on f_p*). If mu* moves with ``compressed``
but not with ``mirrored``/``rotated``, the route reads the potential's length scale (the
data's density, hence the data's own box) and not its anisotropy.

Usage: ``.venv/bin/python scripts/paper_route_probe.py ROOT [--f-p-star 6.5e-4 3.2e-3]``
(each point's paper route 5 times; about 16 core-seconds a run on the demo).
"""

from __future__ import annotations

import argparse
import dataclasses
import math

import numpy as np
from scipy.interpolate import RegularGridInterpolator

from forcespace.freeenergy.curve import free_energy
from forcespace.freeenergy.minimum import minimize_free_energy
from forcespace.potential.model import EffectivePotential
from forcespace.report.load import open_study

COMPRESSION = 0.8


def nodes(pot: EffectivePotential) -> tuple[np.ndarray, np.ndarray]:
    nx, ny = pot.table.shape
    return pot.x0 + pot.spacing_x * np.arange(nx), pot.y0 + pot.spacing_y * np.arange(ny)


def symmetric(pot: EffectivePotential) -> bool:
    x, y = nodes(pot)
    return (
        x.size == y.size
        and math.isclose(pot.spacing_x, pot.spacing_y, rel_tol=1e-12)
        and np.allclose(x, -x[::-1], atol=1e-9 * pot.spacing_x)
        and np.allclose(y, -y[::-1], atol=1e-9 * pot.spacing_y)
    )


def transforms(pot: EffectivePotential) -> dict[str, EffectivePotential]:
    """The bare potential and its four transforms (same grid, same core and cut-off)."""
    if not symmetric(pot):
        raise SystemExit("the potential's table is not on a square grid symmetric about 0")
    x, y = nodes(pot)
    table = np.asarray(pot.table, dtype=float)
    look = RegularGridInterpolator((x, y), table, bounds_error=False, fill_value=0.0)
    gx, gy = np.meshgrid(x, y, indexing="ij")
    compressed = look(np.stack([gx / COMPRESSION, gy / COMPRESSION], axis=-1))
    tables = {
        "original": table,
        "mirrored": table[:, ::-1],  # T(x, -y): nodes y_j -> -y_j
        "rotated": np.rot90(table),  # T(y, -x) up to the symmetry V(h) = V(-h)
        "isotropic": np.zeros_like(table),
        "compressed": compressed,
    }
    return {k: dataclasses.replace(pot, table=np.ascontiguousarray(t)) for k, t in tables.items()}


def mu_star(curve, f_p_star: float) -> float:
    p = curve.params
    return minimize_free_energy(
        curve.paper.mu, curve.paper_epsilon_phys, None, f_p_star, p.sigma, p.n_v
    )[0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root")
    parser.add_argument("--f-p-star", type=float, nargs="*", default=[6.5e-4, 3.2e-3])
    args = parser.parse_args()
    study = open_study(args.root)
    names = ("original", "reseeded", "mirrored", "rotated", "isotropic", "compressed")
    print("paper route mu* (its own params and seed) for the bare V2 and its transforms")
    print(f"{'point':18s} {'f_p*':>8s} {'stored':>7s} " + " ".join(f"{n:>10s}" for n in names))
    for point in study.grid:
        stored = study.load("paper_route", point)
        pot = study.load("potential", point)
        curves = {n: free_energy(v, stored.params) for n, v in transforms(pot).items()}
        curves["reseeded"] = free_energy(pot, stored.params.replace(seed=stored.params.seed + 1))
        for f in dict.fromkeys([stored.params.f_p_star, *args.f_p_star]):
            ref = stored.paper_mu_star if f == stored.params.f_p_star else mu_star(stored, f)
            cells = " ".join(f"{mu_star(curves[n], f):10.4f}" for n in names)
            print(f"{point.label:18s} {f:8.2g} {ref:7.4f} {cells}")


if __name__ == "__main__":
    main()
