"""forcespace.montecarlo: Monte Carlo of the vertex gas in the tiling box (stage 5, METHODS.md 5.3).

* ``box``: the seed's box family M(mu), A(mu), D = M' M^-1;
* ``energy``: :func:`total_energy`, :func:`du_dmu` (cell lists, all images) and the
  brute-force :func:`total_energy_reference`;
* ``sample``: :func:`monte_carlo`, :class:`MonteCarloParams`, :class:`MonteCarloRun`;
* ``compare``: the sampled g2 against the target g2;
* ``inversion``: g2 -> the pair potential that reproduces it, by inverse Monte Carlo or
  IBI (:func:`invert_potential`, METHODS.md 11).
"""

from forcespace.montecarlo.box import (
    box_area,
    box_area_derivative,
    box_derivative_map,
    mu_of_area,
    tiling_box,
)
from forcespace.montecarlo.compare import G2Comparison, compare_g2, sampled_pair_correlation
from forcespace.montecarlo.energy import du_dmu, total_energy, total_energy_reference
from forcespace.montecarlo.inversion import InversionHistory, RefineParams, invert_potential
from forcespace.montecarlo.sample import MonteCarloParams, MonteCarloRun, monte_carlo

__all__ = [
    "G2Comparison",
    "InversionHistory",
    "MonteCarloParams",
    "MonteCarloRun",
    "RefineParams",
    "box_area",
    "box_area_derivative",
    "box_derivative_map",
    "compare_g2",
    "du_dmu",
    "invert_potential",
    "monte_carlo",
    "mu_of_area",
    "sampled_pair_correlation",
    "tiling_box",
    "total_energy",
    "total_energy_reference",
]
