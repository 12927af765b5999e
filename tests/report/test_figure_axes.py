"""Axes that span the data (issue 17 item 4), on hand-made inputs: the radial g2 small
multiples share a logarithmic range over the data, eta(mu) is not stretched by the law's
divergence at mu_c, and the Wyart-Cates parameters the data do not determine are flagged."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
from matplotlib.figure import Figure

from forcespace.plots.correlation import plot_radial_fits
from forcespace.plots.rheology import plot_eta_vs_mu
from forcespace.report.build import (
    WC_AT_BOUND,
    WC_UNDETERMINED,
    wyart_cates_flags,
    wyart_cates_rows,
    wyart_cates_text,
)
from forcespace.rheology.wyart_cates import WyartCates


def _corr(peak: float) -> SimpleNamespace:
    r = np.linspace(0.005, 0.995, 100)
    g2 = 1.0 + peak * np.exp(-((r / 0.2) ** 2))
    fit = SimpleNamespace(fit_h_max=0.5, converged=True, c=peak, a=1.0, b=25.0, xi_hwhm=0.17)
    return SimpleNamespace(r_centres=r, g2_radial=g2, g2_radial_err=0.05 * g2, clustering=fit)


def test_radial_fits_share_one_log_range_over_the_data_and_a_legend_for_all() -> None:
    fig = Figure()
    axes = fig.subplots(1, 3)
    plot_radial_fits([_corr(2.0), _corr(30.0), _corr(300.0)], axes)
    assert {ax.get_yscale() for ax in axes} == {"log"}
    assert len({ax.get_ylim() for ax in axes}) == 1
    lo, hi = axes[0].get_ylim()
    assert 0.5 < lo < 1.0 and 301 * 1.05 < hi < 301 * 1.05 * 1.3
    labels = [t.get_text() for t in axes[0].get_legend().get_texts()]
    assert "SI fit form" in labels and r"$\xi$ (HWHM)" in labels  # no one panel's numbers
    assert axes[1].get_legend() is None and axes[2].get_legend() is None


def test_eta_against_mu_spans_the_simulated_viscosities_not_the_laws_divergence() -> None:
    eta = np.array([[30.0, 90.0, 180.0], [40.0, 120.0, 600.0]])
    fd = SimpleNamespace(
        phi=np.array([0.72, 0.76]),
        eta_sim=eta,
        eta_sim_err=0.1 * eta,
        mu_sim=np.array([[0.78, 0.69, 0.65], [0.59, 0.44, 0.40]]),
        mu_sim_err=np.full((2, 3), 0.02),
        mu_c_simulation=0.399,
        mu_c=0.36,
        sim_law_prefactor=5.8,
    )
    ax = plot_eta_vs_mu(fd, ax=Figure().add_subplot())
    lo, hi = ax.get_ylim()
    assert lo == np.float64(15.0) and hi == np.float64(1200.0)


def _flow(**errors: float) -> SimpleNamespace:
    return SimpleNamespace(
        wyart_cates=WyartCates(0.99, 0.78, 0.8, 5.8, 0.44),
        wyart_cates_errors={"phi_j0": 0.07, "phi_jmu": 0.008, "alpha_s": 0.17, **errors},
        wyart_cates_chi2=42.3,
    )


def test_wyart_cates_parameters_not_determined_by_the_data_are_flagged_red() -> None:
    flow = _flow(sigma_star=14.0, beta=449.0)
    assert wyart_cates_flags(flow) == {"sigma_star": WC_UNDETERMINED, "beta": WC_UNDETERMINED}
    rows, flagged = wyart_cates_rows(flow)
    assert flagged == (2, 3)
    assert rows[3] == (
        r"Wyart-Cates $\beta$",
        f"5.8 +- 4.5e+02 ({WC_UNDETERMINED})",
        "",
    )
    assert rows[0][1] == "0.99 +- 0.07"  # determined: no note
    assert f"$\\beta$ = 5.8 +- 4.5e+02 ({WC_UNDETERMINED})" in wyart_cates_text(flow)


def test_a_parameter_the_fit_reports_at_a_bound_is_flagged_so() -> None:
    flow = _flow(sigma_star=0.1, beta=math.nan)
    flow.wyart_cates_at_bound = ("phi_j0",)
    assert wyart_cates_flags(flow) == {"phi_j0": WC_AT_BOUND}  # a NaN error: not flagged
    rows, flagged = wyart_cates_rows(flow)
    assert flagged == (0,) and rows[0][1] == f"0.99 +- 0.07 ({WC_AT_BOUND})"
    assert wyart_cates_rows(SimpleNamespace(wyart_cates=None)) == ((), ())


def test_a_summary_figure_names_the_points_it_has_no_value_for() -> None:
    from forcespace.report.study_figures import no_value_note
    from forcespace.report.summary import StudySummary

    rows = [{"peak_height": (40.0 + k, 1.0)} for k in range(3)]
    rows[1]["peak_height"] = (math.nan, math.nan)  # a radial fit that did not converge
    summary = StudySummary.from_rows(
        np.array([0.72, 0.76, 0.76]), np.array([10.0, 1.0, 10.0]), rows, {}
    )
    note = no_value_note(summary, "peak_height")
    assert "No value at" in note and "= (0.76, 1) (NaN" in note
    rows[1]["peak_height"] = (41.0, 1.0)
    full = StudySummary.from_rows(
        np.array([0.72, 0.76, 0.76]), np.array([10.0, 1.0, 10.0]), rows, {}
    )
    assert no_value_note(full, "peak_height") == ""


def test_summary_values_spanning_decades_get_a_log_axis() -> None:
    from forcespace.plots.report import plot_state
    from forcespace.report.summary import StudySummary

    phi, sigma = np.array([0.72, 0.72, 0.76, 0.76]), np.array([1.0, 10.0, 1.0, 10.0])
    rows = [{"eta_r": (v, 0.1 * v), "sigma_box": (15.0 + k, 0.1)}
            for k, v in enumerate((28.0, 90.0, 42.0, 530.0))]  # fmt: skip
    summary = StudySummary.from_rows(phi, sigma, rows, {})
    assert plot_state(summary, "eta_r", Figure().add_subplot()).get_yscale() == "log"
    assert plot_state(summary, "sigma_box", Figure().add_subplot()).get_yscale() == "linear"
    ax = plot_state(summary, "eta_r", Figure().add_subplot(), log_y=False)
    assert ax.get_yscale() == "linear"


def test_a_monte_carlo_run_whose_box_never_moved_shows_where_it_sat() -> None:
    from forcespace.plots.montecarlo import plot_mu_histogram

    ax = plot_mu_histogram(SimpleNamespace(mu=[0.41] * 4), ax=Figure().add_subplot())
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels[0] == r"sampled: all 4 records at $\mu$ = 0.41"
    assert not ax.patches  # no zero-width histogram
    ax = plot_mu_histogram(SimpleNamespace(mu=[0.40, 0.41, 0.43]), ax=Figure().add_subplot())
    assert ax.patches and ax.get_legend().get_texts()[0].get_text() == "sampled (3 records)"
