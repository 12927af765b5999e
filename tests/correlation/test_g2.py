"""g2 of height frames: ideal-gas limit, per-frame normalisation, merging, round trip."""

from __future__ import annotations

import numpy as np
import pytest

import forcespace
from forcespace.correlation.g2 import CorrelationParams, PairCorrelation, merge, pair_correlation
from forcespace.errors import ParameterError

from .helpers import TILTED, ideal_gas

# Coarse bins so that every bin holds hundreds of pairs per frame (near-Gaussian z-scores).
COARSE = CorrelationParams(
    h_max=12.0,
    bin_width=1.0,
    radial_max=12.0,
    radial_fine_max=1.0,
    radial_fine_width=0.25,
    radial_bin_width=0.5,
    lobe_r_min=1.0,
    lobe_r_max=6.0,
    lobe_bins=18,
    n_bootstrap=20,
)


@pytest.fixture(scope="module")
def gas() -> PairCorrelation:
    """Ideal gas in the tilted cell, window far beyond half the cell (many images)."""
    rng = np.random.default_rng(10)
    scale = [1.0, 1.1, 0.9, 1.05] * 5
    frames = [ideal_gas(rng, int(500 * s), TILTED * np.sqrt(s)) for s in scale]
    return pair_correlation(frames, COARSE, n_threads=2)


def _z(value: np.ndarray, err: np.ndarray) -> np.ndarray:
    return (value - 1.0) / err


def test_ideal_gas_g2_is_one_within_its_error_everywhere(gas: PairCorrelation) -> None:
    z = _z(gas.g2, gas.g2_err)
    # 20 frames: z follows Student's t with 19 dof, <z^2> = 19/17
    assert 0.85 < float(np.mean(z * z)) < 1.4
    assert float(np.abs(z).max()) < 6.0
    assert abs(float(gas.g2.mean()) - 1.0) < 3 * float(np.sqrt(np.mean(gas.g2_err**2)) / 24)


def test_ideal_gas_near_the_short_diagonal(gas: PairCorrelation) -> None:
    # Reduced basis b1 = (20, 0), b2 = (-7, 20): the short diagonal b1 + b2 = (13, 20) has
    # its midpoint (6.5, 10) inside the window; bins around it must still read 1.
    ix = np.searchsorted(gas.x_edges, 6.5) - 1
    iy = np.searchsorted(gas.y_edges, 10.0) - 1
    block = _z(gas.g2, gas.g2_err)[ix - 1 : ix + 2, iy - 1 : iy + 2]
    assert np.abs(block).max() < 5.0


def test_ideal_gas_radial_and_angular_profiles_are_one(gas: PairCorrelation) -> None:
    zr = _z(gas.g2_radial, gas.g2_radial_err)
    assert np.abs(zr).max() < 5.5 and 0.7 < float(np.mean(zr * zr)) < 1.6
    za = _z(gas.lobes.profile, gas.lobes.profile_err)
    assert np.abs(za).max() < 5.0


def test_bookkeeping(gas: PairCorrelation) -> None:
    assert gas.counts.dtype == np.int64 and gas.counts.shape == (24, 24)
    assert gas.n_frames == 20 and gas.radial_counts.shape == (20, gas.r_edges.size - 1)
    assert gas.mean_n_v == pytest.approx(np.mean(gas.n_v))
    assert gas.mean_area == pytest.approx(400.0 * np.mean([1.0, 1.1, 0.9, 1.05]))
    assert gas.x_centres.shape == (24,) and gas.r_centres.shape == gas.g2_radial.shape
    # the radial and Cartesian histograms count the same pairs where they overlap
    assert gas.radial_counts.sum() > 0 and gas.counts.sum() > gas.radial_counts.sum() * 0.9
    assert not gas.clustering.converged or gas.clustering.peak_height < 1.0


def test_per_frame_normalisation_uses_each_frames_n_and_area() -> None:
    # Two frames of very different density: averaging per frame gives g2 = 1 exactly in
    # expectation, while pooling counts with a mean weight would not.
    rng = np.random.default_rng(11)
    frames = [ideal_gas(rng, 800, TILTED), ideal_gas(rng, 200, TILTED * 2.0)]
    corr = pair_correlation(frames, COARSE.replace(n_bootstrap=0), n_threads=2)
    w = corr.area / (corr.n_v * (corr.n_v - 1.0))
    assert float(corr.g2.mean()) == pytest.approx(1.0, abs=0.02)
    pooled = corr.counts * w.mean() / 1.0
    assert abs(float(pooled.mean()) / corr.n_frames - 1.0) > 0.1


def test_merge_is_exact_for_counts_and_equal_to_one_pass() -> None:
    rng = np.random.default_rng(12)
    frames = [ideal_gas(rng, 150 + 20 * k, TILTED) for k in range(5)]
    params = COARSE.replace(n_bootstrap=10)
    whole = pair_correlation(frames, params, n_threads=1)
    parts = merge(
        pair_correlation(frames[:2], params, n_threads=2),
        pair_correlation(frames[2:], params, n_threads=1),
    )
    np.testing.assert_array_equal(whole.counts, parts.counts)
    np.testing.assert_array_equal(whole.radial_counts, parts.radial_counts)
    np.testing.assert_array_equal(whole.angular_counts, parts.angular_counts)
    np.testing.assert_allclose(whole.g2, parts.g2, rtol=1e-12)
    np.testing.assert_allclose(whole.g2_err, parts.g2_err, rtol=1e-9, atol=1e-12)
    assert whole.lobes.theta_1 == parts.lobes.theta_1
    with pytest.raises(ParameterError, match="different CorrelationParams"):
        merge(whole, pair_correlation(frames[:1], params.replace(seed=3), n_threads=1))


def test_save_load_round_trip(tmp_path, gas: PairCorrelation) -> None:
    path = gas.save(tmp_path / "g2.h5")
    back = PairCorrelation.load(path)
    np.testing.assert_array_equal(back.counts, gas.counts)
    np.testing.assert_array_equal(back.g2, gas.g2)
    assert back.params == gas.params and back.lobes.theta_1 == gas.lobes.theta_1
    assert back.provenance.stage == "correlation"


def test_top_level_export_and_progress() -> None:
    calls: list[tuple[int, int]] = []
    frames = [ideal_gas(np.random.default_rng(13), 50, TILTED) for _ in range(3)]
    forcespace.pair_correlation(
        frames, COARSE, progress=lambda d, t, _: calls.append((d, t)), n_threads=1
    )
    assert calls == [(1, 3), (2, 3), (3, 3)]


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"bin_width": 0.7}, "whole number of bins"),
        ({"h_max": -1.0}, "h_max"),
        ({"lobe_r_max": 20.0}, "lobe_r_max"),
        ({"fit_h_max": 0.0}, "fit_h_max"),
        ({"radial_fine_width": 0.3}, "radial_fine_width"),
    ],
)
def test_bad_parameters_raise(changes, match) -> None:
    with pytest.raises(ParameterError, match=match):
        CorrelationParams(**changes)


def test_empty_frames_and_bad_threads_raise() -> None:
    with pytest.raises(ParameterError, match="frames"):
        pair_correlation([])
    with pytest.raises(ParameterError, match="n_threads"):
        pair_correlation([ideal_gas(np.random.default_rng(0), 5, TILTED)], n_threads=0)
