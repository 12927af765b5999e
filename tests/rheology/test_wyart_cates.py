"""Wyart-Cates / Singh model: limits, closed-form DST against finite differences, fits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from forcespace.rheology.dst import crossings
from forcespace.rheology.wyart_cates import WyartCates, fit_frictional_fraction, fit_wyart_cates

WC = WyartCates(phi_j0=0.84, phi_jmu=0.795, sigma_star=2.0, beta=1.2, alpha_s=1.5)


def test_limits() -> None:
    phi = 0.7
    assert float(WC.eta_r(phi, 1e-8)) == pytest.approx(1.5 * (1 - phi / 0.84) ** -2, rel=1e-12)
    assert float(WC.eta_r(phi, 1e9)) == pytest.approx(1.5 * (1 - phi / 0.795) ** -2, rel=1e-6)
    assert np.isinf(WC.eta_r(0.82, 1e6))  # above phi_J^mu at high stress: jammed
    assert np.isinf(WC.sigma_sj(0.795))
    # sigma_SJ -> 0 as phi -> phi_J^0 (logarithmically slowly) and decreases with phi
    assert float(WC.sigma_sj(0.84 - 1e-12)) < 0.1 * WC.sigma_star
    assert np.all(np.diff(WC.sigma_sj(np.linspace(0.796, 0.8399, 50))) < 0)
    assert np.isnan(WC.sigma_sj(0.7))
    # on the shear-jamming line phi = phi_J(sigma_SJ)
    for phi_sj in (0.80, 0.82, 0.835):
        assert float(WC.phi_j(WC.sigma_sj(phi_sj))) == pytest.approx(phi_sj, rel=1e-12)


def test_closed_form_slope_is_the_derivative() -> None:
    ln_s = np.linspace(-4, 5, 50)
    h = 1e-5
    for phi in (0.6, 0.78):
        fd = (np.log(WC.eta_r(phi, np.exp(ln_s + h))) - np.log(WC.eta_r(phi, np.exp(ln_s - h)))) / (
            2 * h
        )
        np.testing.assert_allclose(WC.slope(phi, np.exp(ln_s)), fd, rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("phi", [0.783, 0.785, 0.79])
def test_closed_form_roots_equal_zeros_of_dgammadot_dsigma(phi: float) -> None:
    roots = WC.dst_roots(phi, (1e-3, 1e4))
    sigma = np.exp(np.linspace(math.log(1e-3), math.log(1e4), 20001))
    gdot = sigma / WC.eta_r(phi, sigma)
    deriv = np.gradient(gdot, sigma)
    fd = np.exp(crossings(np.log(sigma), deriv))
    assert roots.size == 2 and fd.size == 2
    np.testing.assert_allclose(roots, fd, rtol=2e-3)


def test_phi_dst_is_the_onset() -> None:
    phi_dst = WC.phi_dst((1e-3, 1e4))
    assert 0.6 < phi_dst < WC.phi_jmu
    assert WC.dst_roots(phi_dst + 2e-4, (1e-3, 1e4)).size == 2
    assert WC.dst_roots(phi_dst - 2e-4, (1e-3, 1e4)).size == 0


def _synthetic(rel_noise: float, seed: int = 0) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    phi = np.array([0.70, 0.74, 0.76, 0.78, 0.79])
    sigma = np.logspace(-1, 2, 10)
    eta = WC.eta_r(phi[:, None], sigma[None, :])
    eta_obs = eta * np.exp(rel_noise * rng.standard_normal(eta.shape))
    frac = WC.frictional_fraction(sigma)[None, :] * np.ones((phi.size, 1))
    frac_obs = frac + 0.01 * rng.standard_normal(frac.shape)
    return phi, sigma, eta_obs, eta_obs * rel_noise, frac_obs


def test_fit_recovers_parameters_from_noisy_viscosities() -> None:
    phi, sigma, eta, err, _frac = _synthetic(0.02)
    fit = fit_wyart_cates(phi, sigma, eta, err)
    for name in ("phi_j0", "phi_jmu", "sigma_star", "beta", "alpha_s"):
        true, got, sd = getattr(WC, name), getattr(fit.model, name), fit.errors[name]
        assert abs(got - true) < 5 * sd + 1e-6, (name, got, true, sd)
    assert 0.3 < fit.chi2_per_dof < 2.0
    assert fit.at_bound == ()


def test_a_parameter_the_data_cannot_fix_is_reported_at_its_bound() -> None:
    """Viscosities of one phi far from jamming that do not thicken (eta_r = 30 at every
    sigma): phi_J0 and phi_J^mu run to the top of their range (0.99), and the fit says
    so instead of offering 0.99 as a measurement."""
    phi = np.array([0.60, 0.62])
    sigma = np.logspace(0, 2, 5)
    eta = np.full((2, 5), 30.0) * np.array([[1.0], [1.05]])
    fit = fit_wyart_cates(phi, sigma, eta, 0.02 * eta)
    assert "phi_j0" in fit.at_bound
    assert fit.model.phi_j0 == pytest.approx(0.99, abs=1e-6)
    assert set(fit.at_bound) <= {"phi_j0", "phi_jmu", "sigma_star", "beta", "alpha_s"}


def test_fit_with_frictional_fraction() -> None:
    phi, sigma, eta, err, frac = _synthetic(0.02, seed=1)
    s_star, beta, ds, db = fit_frictional_fraction(
        np.broadcast_to(sigma, frac.shape), frac, np.full(frac.shape, 0.01)
    )
    assert abs(s_star - 2.0) < 5 * ds and abs(beta - 1.2) < 5 * db
    fit = fit_wyart_cates(phi, sigma, eta, err, frac, np.full(frac.shape, 0.01))
    assert fit.model.sigma_star == pytest.approx(s_star)
    assert abs(fit.model.phi_jmu - WC.phi_jmu) < 5 * fit.errors["phi_jmu"] + 1e-6


def test_crossings_refine_with_a_function_and_fall_back_where_it_does_not_bracket() -> None:
    x = np.linspace(0.0, 2.0, 11)
    g = x - 1.05
    refined = crossings(x, g, lambda t: t - 1.05)
    assert refined == pytest.approx([1.05], abs=1e-12)
    # the function is NaN at the bracket's end (as a viscosity law at mu = mu_c exactly):
    # the samples' linear interpolation stands, no exception
    nan_end = crossings(x, g, lambda t: math.nan if t >= 1.2 - 1e-12 else t - 1.05)
    assert nan_end == pytest.approx([1.05], abs=1e-12)
    # a function whose bracket has no sign change (round-off): the same fallback
    assert crossings(x, g, lambda t: abs(t - 1.05) + 1.0) == pytest.approx([1.05], abs=1e-12)
