"""Lobe angles: smoothing and maxima, recovery of planted lobe directions with errors."""

from __future__ import annotations

import numpy as np
import pytest

from forcespace.correlation.g2 import CorrelationParams, pair_correlation
from forcespace.correlation.lobes import lobe_angles, profile_maxima

from .helpers import Frame


def test_maxima_of_a_known_profile_wrap_around_180() -> None:
    # 1 + 0.3 cos(2 (t - 170 deg)): one maximum at 170 deg
    t0 = np.deg2rad(170.0)
    coef = np.array([1.0, 0.3 * np.cos(2 * t0), 0.3 * np.sin(2 * t0)])
    got = profile_maxima(coef)
    assert got[0] == pytest.approx(170.0, abs=1e-3) and np.isnan(got[1])


def test_lobe_angles_from_exact_counts() -> None:
    edges = np.linspace(0, np.pi, 91)
    centres = 0.5 * (edges[1:] + edges[:-1])
    prof = 1 + 0.2 * np.exp(-((centres - np.deg2rad(35)) ** 2) / 0.02)
    prof += 0.1 * np.exp(-((centres - np.deg2rad(125)) ** 2) / 0.02)
    counts = np.round(1e6 * prof)[None, :].astype(np.int64).repeat(3, axis=0)
    lob = lobe_angles(counts, np.ones(3), edges, 1.0, 2.0, 8, 0, 0)
    assert lob.theta_1 == pytest.approx(35.0, abs=1.0)
    assert lob.theta_2 == pytest.approx(125.0, abs=1.0)
    assert (
        lob.smooth_profile(np.deg2rad(np.array([35.0])))[0]
        > lob.smooth_profile(np.deg2rad(np.array([80.0])))[0]
    )


def test_planted_lobes_are_recovered_within_bootstrap_errors() -> None:
    # Background gas plus pairs oriented at 30 deg (strong) and 120 deg (weaker).
    rng = np.random.default_rng(8)
    side = 25.0
    frames = []
    for _ in range(24):
        bg = rng.random((300, 2)) * side
        parts = [bg]
        for angle, k in ((30.0, 60), (120.0, 40)):
            base = rng.random((k, 2)) * side
            th = np.deg2rad(angle + 6.0 * rng.standard_normal(k))
            r = rng.uniform(1.5, 3.5, k)
            parts += [base, base + np.column_stack([r * np.cos(th), r * np.sin(th)])]
        frames.append(Frame(np.concatenate(parts), side * np.eye(2)))
    params = CorrelationParams(
        h_max=4.0, radial_max=4.0, lobe_r_min=1.0, lobe_r_max=4.0, n_bootstrap=100, seed=2
    )
    lob = pair_correlation(frames, params, n_threads=2).lobes
    assert np.isfinite(lob.theta_1_err) and 0 < lob.theta_1_err < 5
    assert abs(lob.theta_1 - 30.0) < max(4 * lob.theta_1_err, 1.5)
    assert abs(lob.theta_2 - 120.0) < max(4 * lob.theta_2_err, 2.0)


def test_single_lobe_gives_nan_second_angle_without_warnings() -> None:
    import warnings

    edges = np.linspace(0, np.pi, 37)
    centres = 0.5 * (edges[1:] + edges[:-1])
    rng = np.random.default_rng(9)
    prof = 1 + 0.3 * np.cos(2 * (centres - np.deg2rad(60)))
    counts = rng.poisson(1e5 * prof, size=(6, centres.size))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        lob = lobe_angles(counts, np.ones(6), edges, 1.0, 2.0, 1, 30, 1)
    assert lob.theta_1 == pytest.approx(60.0, abs=1.0) and np.isnan(lob.theta_2)
    assert 0 < lob.theta_1_err < 1.0 and np.isnan(lob.theta_2_err)
