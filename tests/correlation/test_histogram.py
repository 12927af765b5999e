"""The pair-counting kernel: oracle agreement, images, basis and thread invariance."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from forcespace.correlation.g2 import CorrelationParams
from forcespace.correlation.histogram import count_frame, count_frame_numpy, frame_arrays
from forcespace.errors import DataFormatError

from .helpers import TILTED, Frame, ideal_gas, planted

SMALL = CorrelationParams(
    h_max=6.0,
    bin_width=0.5,
    radial_max=8.0,
    radial_fine_max=0.5,
    radial_fine_width=0.05,
    radial_bin_width=0.25,
    lobe_r_min=1.0,
    lobe_r_max=5.0,
    lobe_bins=36,
)


def _equal(a, b) -> None:
    np.testing.assert_array_equal(a.counts, b.counts)
    np.testing.assert_array_equal(a.radial, b.radial)
    np.testing.assert_array_equal(a.angular, b.angular)


@pytest.mark.parametrize("h_max", [6.0, 15.0])
def test_numba_matches_numpy_oracle_in_tilted_cell(h_max: float) -> None:
    # h_max = 15 exceeds the cell (plane spacings ~19-20): several images per pair.
    params = SMALL.replace(h_max=h_max, radial_max=h_max)
    frame = ideal_gas(np.random.default_rng(1), 60, TILTED)
    h, lat = frame_arrays(frame)
    fast = count_frame(h, lat, params.binning(), 2)
    _equal(fast, count_frame_numpy(h, lat, params.binning()))
    assert fast.counts.sum() > 0 and fast.area == pytest.approx(400.0)


def test_every_image_is_counted_in_a_tiny_cell() -> None:
    # Two points in a 1 x 1 cell: all images of the pair in a window of half-width 3.
    lat = np.eye(2)
    d = np.array([0.25, 0.375])
    frame = Frame(np.array([[0.1, 0.2], np.array([0.1, 0.2]) + d]), lat)
    params = SMALL.replace(h_max=3.0, radial_max=3.0, lobe_r_max=3.0)
    fc = count_frame(*frame_arrays(frame), params.binning(), 1)
    # images of +d and -d with every component in [-3, 3): 6 x 6 each, self-images excluded
    assert fc.counts.sum() == 2 * 36
    edges = params.binning().x_edges
    x = np.arange(-3, 3) + d[0]
    y = np.arange(-3, 3) + d[1]
    expected = np.zeros_like(fc.counts)
    for sign in (1, -1):
        np.add.at(
            expected,
            (
                np.searchsorted(edges, sign * x, "right")[:, None] - 1,
                np.searchsorted(edges, sign * y, "right")[None, :] - 1,
            ),
            1,
        )
    np.testing.assert_array_equal(fc.counts, expected)


def test_thread_count_does_not_change_counts() -> None:
    frame = ideal_gas(np.random.default_rng(2), 300, TILTED)
    h, lat = frame_arrays(frame)
    b = SMALL.binning()
    _equal(count_frame(h, lat, b, 1), count_frame(h, lat, b, 3))


def test_invariant_under_change_of_lattice_basis_and_images() -> None:
    rng = np.random.default_rng(3)
    frame = ideal_gas(rng, 250, TILTED)
    unimodular = np.array([[2, 1], [-5, -2]])  # det +1
    shifts = rng.integers(-4, 5, size=(250, 2))
    other = Frame(frame.heights + shifts @ TILTED.T, TILTED @ unimodular)
    left = Frame(frame.heights, TILTED[:, ::-1])  # left-handed basis of the same lattice
    b = SMALL.replace(h_max=12.0, radial_max=12.0).binning()
    ref = count_frame(*frame_arrays(frame), b, 2)
    _equal(ref, count_frame(*frame_arrays(other), b, 2))
    _equal(ref, count_frame(*frame_arrays(left), b, 2))


def test_planted_displacement_appears_at_plus_and_minus_d_not_mirrored() -> None:
    d0 = np.array([2.2, 0.7])
    frame = planted(np.random.default_rng(4), 40, TILTED, d0)
    params = SMALL
    fc = count_frame(*frame_arrays(frame), params.binning(), 2)
    edges = params.binning().x_edges

    def at(v: np.ndarray) -> int:
        ix, iy = np.searchsorted(edges, v, "right") - 1
        return int(fc.counts[ix, iy])

    assert at(d0) >= 40 and at(-d0) >= 40
    mirrored = [np.array([d0[0], -d0[1]]), np.array([-d0[0], d0[1]])]
    assert all(at(m) < 10 for m in mirrored)


@pytest.mark.parametrize(
    ("heights", "lattice", "match"),
    [
        (np.zeros((5, 3)), np.eye(2), "heights must be"),
        (np.zeros((1, 2)), np.eye(2), "at least 2"),
        (np.zeros((5, 2)), np.eye(3), "lattice must be"),
        (np.full((5, 2), np.nan), np.eye(2), "NaN"),
        (np.zeros((5, 2)), np.ones((2, 2)), "degenerate"),
    ],
)
def test_malformed_frames_raise_naming_the_frame(heights, lattice, match) -> None:
    with pytest.raises(DataFormatError, match=f"frame 7: .*{match}"):
        frame_arrays(Frame(heights, lattice), 7)
    with pytest.raises(DataFormatError, match="frame 7"):
        frame_arrays(object(), 7)


def test_counts_are_exactly_centrosymmetric() -> None:
    # ordered pairs: every +dh has its -dh, so g2(h) = g2(-h) bin by bin
    frame = ideal_gas(np.random.default_rng(5), 400, TILTED)
    fc = count_frame(*frame_arrays(frame), SMALL.binning(), 2)
    np.testing.assert_array_equal(fc.counts, fc.counts[::-1, ::-1])
    assert np.all(fc.radial % 2 == 0) and np.all(fc.angular % 2 == 0)


@settings(max_examples=25, deadline=None)
@given(
    a1=st.tuples(st.floats(2.0, 12.0), st.floats(-6.0, 6.0)),
    a2=st.tuples(st.floats(-30.0, 30.0), st.floats(2.0, 12.0)),
    n=st.integers(2, 25),
    h_half_bins=st.integers(3, 16),
    seed=st.integers(0, 2**31 - 1),
)
def test_kernel_matches_oracle_for_random_cells(a1, a2, n, h_half_bins, seed) -> None:
    lat = np.column_stack([a1, a2])
    if np.linalg.det(lat) < 1.0:
        return
    params = SMALL.replace(
        h_max=0.5 * h_half_bins, radial_max=0.5 * h_half_bins, lobe_r_max=0.5 * h_half_bins
    )
    frame = ideal_gas(np.random.default_rng(seed), n, lat)
    h, lt = frame_arrays(frame)
    _equal(count_frame(h, lt, params.binning(), 2), count_frame_numpy(h, lt, params.binning()))
