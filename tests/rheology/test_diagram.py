"""flow_diagram: the DST condition on mu* reproduces a known model's exact DST roots."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from forcespace.errors import ParameterError
from forcespace.rheology.diagram import FlowDiagram, RheologyParams, flow_diagram
from forcespace.rheology.wyart_cates import WyartCates

WC = WyartCates(phi_j0=0.84, phi_jmu=0.795, sigma_star=2.0, beta=1.2, alpha_s=1.5)
MU_C, K = 0.28, 0.5
PHI = np.array([0.74, 0.77, 0.783, 0.786, 0.79])
SIGMA = np.logspace(-2, 3, 41)


def mu_from_eta(eta: np.ndarray) -> np.ndarray:
    """Invert eta = K mu (mu - mu_c)^-2 on its branch mu > mu_c."""
    b = 2 * eta * MU_C + K
    return (b + np.sqrt(b**2 - 4 * eta**2 * MU_C**2)) / (2 * eta)


@pytest.fixture(scope="module")
def diagram() -> FlowDiagram:
    eta = WC.eta_r(PHI[:, None], SIGMA[None, :])
    mu = mu_from_eta(eta)
    frac = np.broadcast_to(WC.frictional_fraction(SIGMA), eta.shape)
    return flow_diagram(
        PHI,
        SIGMA,
        mu,
        np.full(mu.shape, 1e-3),
        RheologyParams(mu_c=MU_C),
        eta_sim=eta,
        eta_sim_err=0.02 * eta,
        mu_sim=mu,
        frictional_fraction=frac,
        frictional_fraction_err=np.full(eta.shape, 0.01),
    )


def test_theory_roots_match_exact_roots(diagram: FlowDiagram) -> None:
    assert diagram.eta_prefactor == pytest.approx(K, rel=1e-10)
    np.testing.assert_allclose(diagram.eta, WC.eta_r(PHI[:, None], SIGMA[None, :]), rtol=1e-10)
    for a, phi in enumerate(PHI):
        exact = WC.dst_roots(phi, (SIGMA[0], SIGMA[-1]))
        got = diagram.dst_roots[a][np.isfinite(diagram.dst_roots[a])]
        assert got.size == exact.size, (phi, got, exact)
        np.testing.assert_allclose(got, exact, rtol=0.04)  # PCHIP, 8 points per decade
        sim = diagram.dst_roots_sim[a][np.isfinite(diagram.dst_roots_sim[a])]
        np.testing.assert_allclose(sim, exact, rtol=0.03)
        wc = diagram.dst_roots_wc[a][np.isfinite(diagram.dst_roots_wc[a])]
        np.testing.assert_allclose(wc, exact, rtol=1e-3)
    for phi_dst in (diagram.phi_dst, diagram.phi_dst_sim, diagram.phi_dst_wc):
        assert phi_dst == pytest.approx(WC.phi_dst((SIGMA[0], SIGMA[-1])), abs=3e-3)


def test_region_flow_curves_and_seed_condition(diagram: FlowDiagram) -> None:
    # inside the DST region the flow curve decreases, outside it increases
    for a in range(PHI.size):
        g = diagram.gamma_dot_fine[a]
        dg = np.diff(g)
        region = diagram.dst_region_fine[a]
        inner = region[:-1] & region[1:]
        outer = ~region[:-1] & ~region[1:]
        assert np.all(dg[inner] < 0) and np.all(dg[outer] > 0)
        # seed Eq. 8: LHS > RHS exactly where the slope exceeds 1
        lhs, rhs = diagram.dst_lhs_fine[a], diagram.dst_rhs_fine[a]
        np.testing.assert_array_equal(lhs > rhs, region)
    assert not diagram.jammed.any()


def test_wyart_cates_fit_recovered(diagram: FlowDiagram) -> None:
    wc = diagram.wyart_cates
    assert wc is not None and diagram.wyart_cates_errors is not None
    assert wc.sigma_star == pytest.approx(2.0, rel=1e-3)
    assert wc.phi_jmu == pytest.approx(0.795, abs=1e-4)
    sj = diagram.sigma_sj_wc
    assert np.all(np.isnan(sj[diagram.phi_line < wc.phi_jmu]))


def test_save_load_roundtrip(diagram: FlowDiagram, tmp_path: Path) -> None:
    path = diagram.save(tmp_path / "fd.h5")
    back = FlowDiagram.load(path)
    np.testing.assert_array_equal(back.dst_roots, diagram.dst_roots)
    assert back.params == diagram.params
    assert back.wyart_cates == diagram.wyart_cates
    assert back.phi_dst == diagram.phi_dst


def test_mu_c_default_and_errors() -> None:
    phi = np.array([0.78, 0.80])
    sigma = np.array([10.0, 100.0])
    mu = np.array([[0.35, 0.33], [0.31, 0.29]])
    fd = flow_diagram(phi, sigma, mu)
    assert fd.mu_c == 0.29 and fd.jammed[1, 1] and np.isinf(fd.eta[1, 1])
    with pytest.raises(ParameterError, match="mu_c"):
        flow_diagram(np.array([0.7, 0.75]), sigma, mu)
    with pytest.raises(ParameterError, match="eta_sim"):
        flow_diagram(phi, sigma, mu, eta_sim=np.ones((3, 2)))
    with pytest.raises(ParameterError, match="sigma"):
        flow_diagram(phi, sigma[::-1], mu)
    with pytest.raises(ParameterError, match="law"):
        RheologyParams(law="cubic")  # type: ignore[arg-type]


def test_boyer_law_option() -> None:
    phi = np.array([0.78, 0.80])
    sigma = np.array([1.0, 10.0, 100.0])
    mu = np.array([[0.37, 0.35, 0.33], [0.34, 0.31, 0.29]])
    fd = flow_diagram(phi, sigma, mu, params=RheologyParams(law="boyer"))
    assert np.all(np.diff(fd.eta[0]) > 0)
    assert np.isinf(fd.eta[1, 2])


def test_bootstrap_errors_scale_with_mu_errors() -> None:
    sigma = np.logspace(-2, 3, 16)
    eta = WC.eta_r(PHI[:, None], sigma[None, :])
    mu = mu_from_eta(eta)
    runs = [
        flow_diagram(PHI, sigma, mu, np.full(mu.shape, e), RheologyParams(mu_c=MU_C))
        for e in (2e-5, 1e-5)
    ]
    full, half = runs
    # (near mu_c the roots are hypersensitive: with errors of 2e-4 only about half of the
    # draws keep two roots at phi >= 0.786, which dst_roots_stability reports)
    has = np.isfinite(full.dst_roots)
    assert has.sum() >= 4
    assert np.all(full.dst_roots_err[has] > 0)
    assert np.all(np.isnan(full.dst_roots_err[~has]))
    assert 0 < full.phi_dst_err < 0.01
    assert np.all(full.dst_roots_stability[PHI > 0.785] > 0.8)
    # halving the errors of mu* about halves the errors of the roots (linear propagation)
    ratio = full.dst_roots_err[has] / half.dst_roots_err[has]
    assert np.all((ratio > 1.4) & (ratio < 2.8)), ratio


def test_mu_c_missing_at_its_point_errors_or_takes_the_lowest_mu_star() -> None:
    phi, sigma = np.array([0.76, 0.8]), np.array([10.0, 100.0])
    mu = np.array([[0.45, 0.40], [0.38, np.nan]])  # no theory mu* at (0.80, 100)
    with pytest.raises(ParameterError, match="mu_c_missing"):
        flow_diagram(phi, sigma, mu)
    fd = flow_diagram(phi, sigma, mu, params=RheologyParams(mu_c_missing="lowest"))
    assert fd.mu_c == 0.38 and "lowest" in fd.mu_c_source
    assert flow_diagram(phi, sigma, np.nan_to_num(mu, nan=0.3)).mu_c_source.startswith("mu*(")


def test_unknown_mu_star_is_not_jammed() -> None:
    """A NaN mu* (the theory found no minimum) gives NaN viscosity, not a jammed state."""
    phi, sigma = np.array([0.72, 0.74, 0.76]), np.array([1.0, 10.0, 100.0])
    mu = np.array([[np.nan, np.nan, np.nan], [0.68, 0.66, np.nan], [np.nan, 0.47, np.nan]])
    fd = flow_diagram(phi, sigma, mu, params=RheologyParams(mu_c_missing="lowest"))
    assert np.isnan(fd.eta[0]).all() and np.isfinite(fd.eta[1, :2]).all()
    assert np.isnan(fd.phi_dst)  # one usable row, below the DST slope: no threshold


def test_simulated_phi_dst_is_from_the_adjacent_slopes() -> None:
    """Three stresses with secant slopes 0.32 and 0.83 (the demo's phi = 0.72 row) are not
    DST, although PCHIP's end derivative there is 1.1; the next row's 1.68 is."""
    phi, sigma = np.array([0.72, 0.78]), np.array([1.0, 2.0, 5.0])
    eta = np.array([[25.69, 32.13, 68.50], [58.25, 81.90, 382.8]])
    mu = np.full(eta.shape, 0.5)
    diagram = flow_diagram(
        phi, sigma, mu, np.full(mu.shape, 1e-3), RheologyParams(mu_c=0.3),
        eta_sim=eta, eta_sim_err=0.05 * eta, mu_sim=mu,
    )  # fmt: skip
    assert np.nanmax(diagram.slope_sim_fine[0]) > 1.0  # the smooth curve's overshoot
    s = np.log(eta[:, 1:] / eta[:, :-1]) / np.log(sigma[1:] / sigma[:-1])
    g0, g1 = s[0].max() - 1.0, s[1].max() - 1.0
    assert diagram.phi_dst_sim == pytest.approx(0.72 - 0.06 * g0 / (g1 - g0), rel=1e-12)
