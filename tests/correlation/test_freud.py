"""Agreement with freud's PMFTXY bin by bin (METHODS.md 7.3 rotation recipe)."""

from __future__ import annotations

import numpy as np
import pytest

from forcespace.correlation.g2 import CorrelationParams, pair_correlation

from .helpers import SEED_BOX, ideal_gas

freud = pytest.importorskip("freud")

from forcespace.correlation.freud_recipe import pmftxy_counts  # noqa: E402


def test_counts_agree_with_freud_pmftxy_bin_by_bin() -> None:
    frame = ideal_gas(np.random.default_rng(20), 1500, SEED_BOX)
    params = CorrelationParams(n_bootstrap=0)
    corr = pair_correlation([frame], params, n_threads=2)
    ref = pmftxy_counts(frame.heights, frame.lattice, params.h_max, corr.counts.shape[0])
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
