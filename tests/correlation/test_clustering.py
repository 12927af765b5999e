"""The SI clustering fit: the paper's numbers, parameter recovery, and a clustered process."""

from __future__ import annotations

import math

import numpy as np
import pytest

from forcespace.correlation.clustering import (
    ClusteringFit,
    clustering_measures,
    fit_clustering,
    g2_model,
    g2_model_annulus,
)
from forcespace.correlation.g2 import CorrelationParams, pair_correlation

from .helpers import Frame

PAPER = (5.17576, 0.438877, 43.8752)


def test_paper_fit_gives_the_papers_measures() -> None:
    peak, xi, intensity = clustering_measures(*PAPER)
    assert peak == pytest.approx(45.352, abs=5e-4)
    assert xi == pytest.approx(0.059500, abs=5e-7)
    assert intensity == pytest.approx(2.19693, abs=5e-6)
    # xi is the half-width at half-maximum: g2(xi) - 1 = H / 2
    assert g2_model(xi, *PAPER) - 1.0 == pytest.approx(peak / 2, rel=1e-10)


def test_annulus_average_of_model_matches_quadrature() -> None:
    lo, hi = np.array([0.0, 0.05, 0.3]), np.array([0.05, 0.1, 0.6])
    r = np.linspace(0, 1, 200001)
    for a, b, got in zip(lo, hi, g2_model_annulus(lo, hi, *PAPER)):
        rr = r * (b - a) + a
        exact = np.trapezoid(2 * rr * g2_model(rr, *PAPER), rr) / (b * b - a * a)
        assert got == pytest.approx(exact, rel=1e-6)


def test_fit_recovers_known_parameters_from_synthetic_data() -> None:
    rng = np.random.default_rng(5)
    edges = CorrelationParams().binning().r_edges
    truth = g2_model_annulus(edges[:-1], edges[1:], *PAPER)
    err = 0.02 * truth + 0.01
    fit = fit_clustering(edges, truth + err * rng.standard_normal(truth.size), err, 0.5)
    assert isinstance(fit, ClusteringFit) and fit.converged and fit.dof == 97
    for got, sig, want in zip((fit.c, fit.a, fit.b), (fit.c_err, fit.a_err, fit.b_err), PAPER):
        assert abs(got - want) < 4 * sig and sig < 0.1 * want
    peak, xi, intensity = clustering_measures(*PAPER)
    assert abs(fit.peak_height - peak) < 4 * fit.peak_height_err
    assert abs(fit.xi_hwhm - xi) < 4 * fit.xi_hwhm_err
    assert fit.xi_fwhm == pytest.approx(2 * fit.xi_hwhm)
    assert abs(fit.intensity - intensity) < 4 * fit.intensity_err
    assert 0.6 < fit.chi2 / fit.dof < 1.5


def test_fit_reports_failure_instead_of_raising() -> None:
    edges = np.linspace(0.0, 0.5, 3)
    fit = fit_clustering(edges, np.ones(2), np.ones(2), 0.5)
    assert not fit.converged and math.isnan(fit.peak_height) and "usable bins" in fit.message


def test_fine_radial_bins_of_a_clustered_process_match_the_exact_g2() -> None:
    # P parents, m daughters each displaced N(0, s^2) per axis, in a square cell of area A.
    # Ordered same-cluster pairs have separations N(0, 2 s^2): for fixed P and m,
    # g2(r) = 1 - q + q A exp(-r^2 / 4 s^2) / (4 pi s^2),  q = P m (m-1) / (N (N-1)).
    rng = np.random.default_rng(6)
    n_par, m, s, side = 60, 5, 0.05, 30.0
    n = n_par * m
    frames = []
    for _ in range(12):
        parents = rng.random((n_par, 2)) * side
        pts = np.repeat(parents, m, axis=0) + s * rng.standard_normal((n, 2))
        frames.append(Frame(pts, side * np.eye(2)))
    params = CorrelationParams(
        h_max=1.0, radial_max=1.0, fit_h_max=0.3, lobe_r_min=0.5, lobe_r_max=1.0, n_bootstrap=0
    )
    corr = pair_correlation(frames, params, n_threads=2)
    q = n_par * m * (m - 1) / (n * (n - 1))
    lo, hi = corr.r_edges[:-1], corr.r_edges[1:]
    exact_avg = (
        1
        - q
        + q
        * side**2
        / (hi**2 - lo**2)
        * (np.exp(-(lo**2) / (4 * s * s)) - np.exp(-(hi**2) / (4 * s * s)))
        / np.pi
    )
    sel = hi <= 0.2
    z = (corr.g2_radial[sel] - exact_avg[sel]) / corr.g2_radial_err[sel]
    assert np.abs(z).max() < 5.0 and float(np.mean(z * z)) < 2.0
    assert corr.g2_radial[0] > 100.0  # a real peak at h = 0, resolved by the fine bins


def test_bootstrap_errors_agree_with_covariance_errors_for_independent_bins() -> None:
    rng = np.random.default_rng(7)
    edges = CorrelationParams().binning().r_edges
    truth = g2_model_annulus(edges[:-1], edges[1:], *PAPER)
    err = 0.02 * truth + 0.01
    data = truth + err * rng.standard_normal(truth.size)
    replicas = truth + err * rng.standard_normal((120, truth.size))
    fit = fit_clustering(edges, data, err, 0.5, resamples=replicas)
    for boot, cov in (
        (fit.peak_height_boot_err, fit.peak_height_err),
        (fit.xi_hwhm_boot_err, fit.xi_hwhm_err),
        (fit.intensity_boot_err, fit.intensity_err),
    ):
        assert 0.7 < boot / cov < 1.4
