"""forcespace.montecarlo: Monte Carlo of the vertex gas in the tiling box (stage 5, METHODS.md 5.3).

* ``box``: the seed's box family M(mu), A(mu), D = M' M^-1;
* ``energy``: :func:`total_energy`, :func:`du_dmu` (cell lists, all images) and the
  brute-force :func:`total_energy_reference`;
* ``sample``: :func:`monte_carlo`, :class:`MonteCarloParams`, :class:`MonteCarloRun`;
* ``compare``: the sampled g2 against the target g2;
* ``refine``: iterative Boltzmann inversion (:func:`refine_potential`).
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
from forcespace.montecarlo.refine import RefinementHistory, refine_potential
from forcespace.montecarlo.sample import MonteCarloParams, MonteCarloRun, monte_carlo

__all__ = [
    "G2Comparison",
    "MonteCarloParams",
    "MonteCarloRun",
    "RefinementHistory",
    "box_area",
    "box_area_derivative",
    "box_derivative_map",
    "compare_g2",
    "du_dmu",
    "monte_carlo",
    "mu_of_area",
    "refine_potential",
    "sampled_pair_correlation",
    "tiling_box",
    "total_energy",
    "total_energy_reference",
]
