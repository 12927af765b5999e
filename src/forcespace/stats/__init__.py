"""forcespace.stats: uncertainties of averages over correlated and weighted samples.

* :mod:`.equilibration`: :func:`statistical_inefficiency`, :func:`detect_equilibration`,
  :func:`subsample_indices`, :func:`autocorrelation`;
* :mod:`.resampling`: :func:`block_average`, :func:`block_jackknife_ratio`,
  :func:`bootstrap`, :func:`effective_sample_size`.
"""

from forcespace.stats.equilibration import (
    autocorrelation,
    detect_equilibration,
    statistical_inefficiency,
    subsample_indices,
)
from forcespace.stats.resampling import (
    block_average,
    block_jackknife_ratio,
    bootstrap,
    effective_sample_size,
)

__all__ = [
    "autocorrelation",
    "block_average",
    "block_jackknife_ratio",
    "bootstrap",
    "detect_equilibration",
    "effective_sample_size",
    "statistical_inefficiency",
    "subsample_indices",
]
