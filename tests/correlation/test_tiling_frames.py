"""Stage 2 -> 3: a force tiling of a sheared (Lees-Edwards) snapshot is a valid height frame."""

from __future__ import annotations

import numpy as np
import pytest

from forcespace.correlation.g2 import CorrelationParams, pair_correlation
from forcespace.correlation.histogram import count_frame, count_frame_numpy, frame_arrays

synthetic = pytest.importorskip("forcespace.tiling.synthetic")
build = pytest.importorskip("forcespace.tiling.build")


def test_tiling_heights_and_lattice_feed_the_kernel_exactly() -> None:
    snap = synthetic.random_snapshot(200, np.random.default_rng(40), le_fraction=0.3)
    tiling = build.build_tiling(snap)
    params = CorrelationParams(
        h_max=40.0, bin_width=2.0, radial_max=40.0, radial_fine_width=0.05, n_bootstrap=0
    )
    h, lat = frame_arrays(tiling)
    fast = count_frame(h, lat, params.binning(), 2)
    slow = count_frame_numpy(h, lat, params.binning())
    np.testing.assert_array_equal(fast.counts, slow.counts)
    np.testing.assert_array_equal(fast.radial, slow.radial)
    corr = pair_correlation([tiling], params, n_threads=2)
    assert corr.mean_area == pytest.approx(tiling.area, rel=1e-9)
    assert corr.n_v[0] == tiling.n_v
