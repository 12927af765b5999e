"""Agreement with freud's PMFTXY bin by bin (METHODS.md 7.3 rotation recipe)."""

from __future__ import annotations

import numpy as np
import pytest

from forcespace.correlation.g2 import CorrelationParams, pair_correlation
from forcespace.geometry.box import PeriodicCell

from .helpers import SEED_BOX, ideal_gas

freud = pytest.importorskip("freud")


def freud_counts(heights: np.ndarray, lattice: np.ndarray, h_max: float, nbins: int) -> np.ndarray:
    """PMFTXY bin counts in the lab frame of the heights (rotation trick, METHODS.md 7.3)."""
    basis = PeriodicCell(lattice).reduced().matrix
    alpha = float(np.arctan2(basis[1, 0], basis[0, 0]))
    c, s = np.cos(-alpha), np.sin(-alpha)
    rot = np.array([[c, -s], [s, c]])
    m3 = np.zeros((3, 3))
    m3[:2, :2] = rot @ basis
    box = freud.box.Box.from_matrix(m3)
    pts = np.zeros((heights.shape[0], 3))
    pts[:, :2] = heights @ rot.T
    pts = box.wrap(pts)
    pmft = freud.pmft.PMFTXY(h_max, h_max, nbins)
    pmft.compute((box, pts), query_orientations=np.full(heights.shape[0], -alpha))
    return np.asarray(pmft.bin_counts, dtype=np.int64)


def test_counts_agree_with_freud_pmftxy_bin_by_bin() -> None:
    frame = ideal_gas(np.random.default_rng(20), 1500, SEED_BOX)
    params = CorrelationParams(n_bootstrap=0)
    corr = pair_correlation([frame], params, n_threads=2)
    ref = freud_counts(frame.heights, frame.lattice, params.h_max, corr.counts.shape[0])
    diff = corr.counts - ref
    # freud bins in float32: a pair within ~1e-6 of an edge may land in the neighbour bin
    assert np.abs(diff).max() <= 1
    assert np.count_nonzero(diff) < 0.01 * diff.size
    assert abs(int(diff.sum())) <= 10
    # normalisation: freud's PCF is A/N^2 per unit area; the seed's g2 is that x N/(N-1)
    n = frame.heights.shape[0]
    pcf = ref * corr.mean_area / (n * n * params.bin_width**2)
    np.testing.assert_allclose(
        corr.g2, pcf * n / (n - 1), atol=corr.mean_area / (n * (n - 1) * params.bin_width**2)
    )
