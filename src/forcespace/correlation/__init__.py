"""Stage 3: pair correlations g2(h) of tiling vertices in force space.

* :mod:`.g2`: :class:`CorrelationParams`, :class:`PairCorrelation`,
  :func:`pair_correlation` (seed Eq. 4) and :func:`merge`;
* :mod:`.histogram`: the numba pair-counting kernel over all periodic images;
* :mod:`.normalize`: per-frame normalisation A/(N_v(N_v-1)) and frame averages;
* :mod:`.clustering`: the SI fit 1 + C(exp(1/(a + b h^2)) - 1), H, xi, I;
* :mod:`.lobes`: the lobe angles theta_1, theta_2 of the butterfly pattern.
"""

from forcespace.correlation.clustering import ClusteringFit, fit_clustering
from forcespace.correlation.g2 import CorrelationParams, PairCorrelation, merge, pair_correlation
from forcespace.correlation.lobes import LobeAngles, lobe_angles

__all__ = [
    "ClusteringFit",
    "CorrelationParams",
    "LobeAngles",
    "PairCorrelation",
    "fit_clustering",
    "lobe_angles",
    "merge",
    "pair_correlation",
]
