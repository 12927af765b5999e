"""Full-scale check (slow): the seed's N_v and bins in a box smaller than the window."""

from __future__ import annotations

import numpy as np
import pytest

from forcespace.correlation.g2 import CorrelationParams, pair_correlation

from .helpers import ideal_gas


@pytest.mark.slow
def test_ideal_gas_at_mu_045_where_the_window_exceeds_half_the_cell() -> None:
    # sigma = 15, mu = 0.45: A = 886, half the nearest-plane distance 12.1 < 12 sqrt(2)
    # (METHODS.md 5.4), so corners of the default window see two images of a pair.
    mu, sigma = 0.45, 15.0
    box = np.array([[-sigma, sigma / mu], [-sigma / mu, sigma]])
    rng = np.random.default_rng(50)
    frames = [ideal_gas(rng, 3000, box) for _ in range(12)]
    corr = pair_correlation(frames, CorrelationParams(n_bootstrap=20), n_threads=2)
    assert corr.mean_area == pytest.approx(sigma**2 * (1 / mu**2 - 1), rel=1e-9)
    # pool 0.1 bins into 1.2 x 1.2 blocks (~1.5e4 pairs per block and frame): g2 = 1
    c = corr.g2.reshape(20, 12, 20, 12).mean(axis=(1, 3))
    e = np.sqrt((corr.g2_err**2).reshape(20, 12, 20, 12).sum(axis=(1, 3))) / 144
    z = (c - 1.0) / e
    assert np.abs(z).max() < 5.0 and 0.6 < float(np.mean(z * z)) < 1.6
    zr = (corr.g2_radial - 1.0) / corr.g2_radial_err
    assert np.abs(zr[corr.r_centres > 0.5]).max() < 5.5
