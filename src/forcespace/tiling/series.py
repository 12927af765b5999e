"""The tilings of one state point (stage 2's result) and the box they share.

A state point's frames share one force scale (decision 7), so their means are the
point's physical tiling box: the number of vertices N_v (rounded mean) and
sigma = <Gamma_yy> (decision 7 makes this sigma_box = 15), and the box parameter mu
of the mean area, A = sigma^2 (1/mu^2 - 1) (the seed's box family M(mu)). The Monte
Carlo and the free energy run at that box (:func:`physical_box`, :func:`data_mu`).
"""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar

import numpy as np

from forcespace.results import Provenance, Result
from forcespace.tiling.build import ForceTiling

__all__ = ["TilingSeries", "data_mu", "physical_box"]

#: Per-frame columns of :meth:`TilingSeries.frame_table` (ForceTiling attributes).
FRAME_COLUMNS = (
    "strain", "n_v", "area", "sigma", "pressure", "n1", "rho_v", "mu", "stress_ratio",
    "n_crossings", "drag_correction", "torque_asymmetry",
)  # fmt: skip


@dataclasses.dataclass(frozen=True)
class TilingSeries(Result):
    """Stage-2 result of one state point: the tilings of all its snapshots."""

    tilings: tuple[ForceTiling, ...]
    provenance: Provenance = dataclasses.field(default_factory=Provenance)

    SCHEMA_VERSION: ClassVar[int] = 1

    @property
    def mean_n_v(self) -> float:
        """Mean number of vertices over the frames."""
        return float(np.mean([t.n_v for t in self.tilings]))

    @property
    def mean_sigma(self) -> float:
        """Mean Gamma_yy over the frames [force_scale] (sigma_box under decision 7)."""
        return float(np.mean([t.sigma for t in self.tilings]))

    def frame_table(self) -> dict[str, np.ndarray]:
        """Per-frame summary columns (strain, N_v, A, P-script, N1-script, rho_v, mu, ...)."""
        return {
            n: np.array([getattr(t, n) for t in self.tilings], dtype=float) for n in FRAME_COLUMNS
        }


def physical_box(series: TilingSeries) -> tuple[int, float]:
    """(N_v, sigma): the point's rounded mean number of vertices and mean Gamma_yy."""
    return max(2, round(series.mean_n_v)), series.mean_sigma


def data_mu(series: TilingSeries, lo: float, hi: float) -> float:
    """The tiling box parameter mu of the data, from the mean area: A = sigma^2 (1/mu^2 - 1).

    Clipped into (lo, hi) (the Monte Carlo's allowed mu range).
    """
    sigma = series.mean_sigma
    area = float(np.mean([t.area for t in series.tilings]))
    mu = 1.0 / math.sqrt(1.0 + area / sigma**2)
    eps = 1e-6 * (hi - lo)
    return float(min(max(mu, lo + eps), hi - eps))
