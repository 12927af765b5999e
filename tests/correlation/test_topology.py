"""The topological split of g2's pair counts (forcespace.correlation.topology)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from tests.tiling.helpers import random_frame

from forcespace.correlation import CorrelationParams, pair_correlation
from forcespace.correlation.topology import tile_pair_distances, topological_pairs
from forcespace.errors import DataFormatError
from forcespace.tiling.build import TilingParams, build_tiling


@pytest.fixture(scope="module")
def tilings():
    return [build_tiling(random_frame(120, seed=s), TilingParams(scale="fixed")) for s in (1, 2)]


def test_bonded_voids_are_one_edge_force_apart(tilings) -> None:
    # h_right - h_left = R f: the bonded distances are the edges' |f|, one per edge
    for t in tilings:
        bonded, _ = tile_pair_distances(t)
        f = np.sort(np.linalg.norm(t.edge_force, axis=1))
        assert bonded.size <= f.size
        # every bonded distance is some edge's |f| (two edges may join one pair of voids)
        nearest = np.abs(f[np.searchsorted(f, bonded).clip(0, f.size - 1)] - bonded)
        below = np.abs(f[(np.searchsorted(f, bonded) - 1).clip(0, f.size - 1)] - bonded)
        assert np.all(np.minimum(nearest, below) < 1e-9 * max(1.0, f.max()))
        if bonded.size == f.size:
            np.testing.assert_allclose(np.sort(bonded), f, rtol=1e-9, atol=1e-12)


def test_counts_nest_inside_the_brute_force_total(tilings) -> None:
    params = CorrelationParams(h_max=2.0, radial_max=2.0, lobe_r_max=2.0, n_bootstrap=0)
    corr = pair_correlation(tilings, params, n_threads=1)
    split = topological_pairs(tilings, corr)
    assert np.all(split.bonded <= split.same_tile)
    assert np.all(split.same_tile <= split.total + 1e-9)
    # ordered pairs: every count is even, and the bonded pairs within radial_max are all
    # found by the independent pair count of stage 3
    assert np.all(split.bonded % 2 == 0)
    assert split.bonded.sum() > 0
    frac = split.bonded_fraction
    assert np.nanmax(frac) <= 1.0
    # bonded pairs: as many as distances under radial_max, counted twice
    expected = sum(int(np.sum(tile_pair_distances(t)[0] < params.radial_max)) for t in tilings)
    assert split.bonded.sum() == 2 * expected


def test_mismatched_frames_are_refused(tilings) -> None:
    params = CorrelationParams(h_max=2.0, radial_max=2.0, lobe_r_max=2.0, n_bootstrap=0)
    corr = pair_correlation(tilings, params, n_threads=1)
    with pytest.raises(DataFormatError, match="2 frames"):
        topological_pairs(tilings[:1], corr)
    other = dataclasses.replace(tilings[0], n_v=tilings[0].n_v + 1)
    with pytest.raises(DataFormatError, match="N_v"):
        topological_pairs([other, tilings[1]], corr)
