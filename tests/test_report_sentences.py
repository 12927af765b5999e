"""The report's summary sentences say what the numbers say (issue 17 item 6).

A trend along sigma is counted step by step, not end to end; phi_DST at the grid's
lowest phi is a bound, not a value; the Wyart-Cates fit is stated with its errors;
captions' maths is rendered.
"""

from __future__ import annotations

import math

import numpy as np

from forcespace.report.build import comparison_table, phi_dst_text, sigma_trend, wyart_cates_text
from forcespace.report.mathtext import math_html, math_text
from forcespace.report.summary import StudySummary

NAN = math.nan


def _mu_rows(rows: dict[float, list[float]], err: float = 0.001) -> StudySummary:
    sigma = [1.0, 10.0, 100.0]
    phi = np.repeat(list(rows), len(sigma))
    values = [v for row in rows.values() for v in row]
    return StudySummary.from_rows(
        phi,
        np.tile(sigma, len(rows)),
        [{"mu_sim": (v, err)} for v in values],
        {"phi_dst": 0.76},
    )


def test_a_row_that_falls_end_to_end_but_rises_in_between_is_not_counted_as_falling() -> None:
    # every row ends below where it starts; two rise between sigma 10 and 100
    s = _mu_rows({0.76: [0.50, 0.40, 0.30], 0.78: [0.50, 0.30, 0.40], 0.80: [0.45, 0.25, 0.30]})
    text = sigma_trend(s, "mu_sim")
    assert text.startswith("falls monotonically in 1 of 3 phi rows")
    assert "rises between sigma = 10 and 100 at phi = 0.78" in text
    assert "rises between sigma = 10 and 100 at phi = 0.8" in text
    assert "3 of 3" not in text


def test_a_rise_within_its_errors_says_so_and_a_missing_value_is_named() -> None:
    s = _mu_rows({0.76: [0.50, 0.40, 0.401], 0.78: [0.5, NAN, 0.3]}, err=0.01)
    text = sigma_trend(s, "mu_sim")
    assert "rises between sigma = 10 and 100 at phi = 0.76 (within 1 s.e.)" in text
    assert "phi = 0.78 has values at 2 of 3 stresses" in text
    assert text.startswith("falls monotonically in 1 of 2 phi rows")
    empty = _mu_rows({0.76: [NAN, NAN, 0.3]})
    assert sigma_trend(empty, "mu_sim") == "n/a (no phi row with two values)"
    one_short = _mu_rows({0.76: [NAN, NAN, 0.3], 0.78: [0.5, 0.4, 0.3]})
    assert sigma_trend(one_short, "mu_sim") == (
        "falls monotonically in 1 of 1 phi rows; phi = 0.76 not counted (1 of 3 values)"
    )


def test_phi_dst_at_the_lowest_phi_of_the_grid_is_a_bound() -> None:
    assert phi_dst_text(0.72, [0.72, 0.74, 0.76]).startswith("<= 0.72")
    assert phi_dst_text(0.745, [0.72, 0.74, 0.76], 0.003) == "0.745 +- 0.003"
    assert phi_dst_text(NAN, [0.72, 0.76]).startswith("none on the grid")
    # the lowest row with a mu* curve is 0.74 (0.72 had too few): a bound, its error dropped
    assert phi_dst_text(0.74, [0.72, 0.74, 0.76], 1e-16).startswith("<= 0.74 (")
    s = _mu_rows({0.76: [0.5, 0.4, 0.3], 0.78: [0.5, 0.4, 0.3]})
    rows = {row[0]: row[1] for row in comparison_table(s).rows}
    assert rows["phi_DST (theory)"] == "<= 0.76 (DST already at the grid's lowest phi)"


def test_the_wyart_cates_fit_is_stated_with_every_parameter_and_its_error() -> None:
    from forcespace.rheology.wyart_cates import WyartCates, fit_wyart_cates

    truth = WyartCates(phi_j0=0.84, phi_jmu=0.80, sigma_star=5.0, beta=1.0, alpha_s=1.5)
    phi = np.array([0.74, 0.76, 0.78])
    sigma = np.array([1.0, 3.0, 10.0, 30.0, 100.0])
    rng = np.random.default_rng(3)
    eta = truth.eta_r(phi[:, None], sigma[None, :]) * np.exp(0.02 * rng.normal(size=(3, 5)))
    fit = fit_wyart_cates(phi, sigma, eta, 0.02 * eta)

    class Flow:
        wyart_cates = fit.model
        wyart_cates_errors = fit.errors
        wyart_cates_chi2 = fit.chi2_per_dof

    html = math_html(wyart_cates_text(Flow))
    for label in ("φ<sub>J</sub><sup>0</sup>", "φ<sub>J</sub><sup>μ</sup>", "σ<sup>*</sup>/σ"):
        assert label in html, html
    assert html.count("+-") == 5, html  # every parameter with its standard error
    assert "χ<sup>2</sup>/dof" in html


def test_captions_maths_becomes_unicode_with_sub_and_superscripts() -> None:
    assert math_html(r"$\eta_r$") == "η<sub>r</sub>"
    assert math_html(r"$\mathcal{N}_1$ & $\mathcal{P}$") == "𝒩<sub>1</sub> &amp; 𝒫"
    assert (
        math_html(r"$f_p^*$ [$F_s^{-2}$]")
        == "f<sub>p</sub><sup>*</sup> [F<sub>s</sub><sup>−2</sup>]"
    )
    assert math_html(r"$\unknown{x}$") == "unknownx"  # never a raw backslash
    assert math_html("a < b, 5$") == "a &lt; b, 5$"  # an unpaired $ is text
    assert "\\" not in math_text(r"$\langle\mu\rangle$ at $\sigma_{xy}$")
