"""The report's theory-against-simulation parts on hand-made summaries."""

from __future__ import annotations

import math

import numpy as np

from forcespace.plots.theory import plot_implied_f_p_star, plot_theory_vs_simulation
from forcespace.report.build import comparison_table, theory_table, trend, trend_table
from forcespace.report.figures import Table
from forcespace.report.html import render_html
from forcespace.report.summary import StudySummary

NAN = math.nan


def _summary() -> StudySummary:
    """Two phi by three sigma; mu_sim falls with sigma, the corrected theory rises."""
    phi = np.array([0.76, 0.76, 0.76, 0.80, 0.80, 0.80])
    sigma = np.array([100.0, 1.0, 10.0, 1.0, 10.0, 100.0])  # not sorted: order by sigma
    mu_sim = [0.30, 0.50, 0.40, 0.60, 0.45, 0.35]
    mu_star = [0.40, 0.20, 0.30, 0.50, 0.55, 0.40]  # phi 0.76 rises; 0.80 falls, not every step
    mu_paper = [0.30, NAN, 0.40, 0.70, 0.50, 0.30]
    chi2 = [1.0, 3.5, NAN, 0.5, 2.0, 1.5]
    converged = [1.0, 0.0, 1.0, 1.0, 1.0, 1.0]
    rows = [
        {
            "mu_sim": (mu_sim[k], 0.01),
            "mu_star": (mu_star[k], 0.02),
            "mu_star_paper": (mu_paper[k], NAN),
            "mc_g2_chi2": (chi2[k], NAN),
            "mc_converged": (converged[k], NAN),
            "f_p_star_implied": (6e-4 + 1e-5 * k, 1e-6),
        }
        for k in range(6)
    ]
    return StudySummary.from_rows(phi, sigma, rows, {"f_p_star": 6.5e-4})


def test_trend_sign_steps_and_nan() -> None:
    x = np.array([100.0, 1.0, 10.0])
    assert trend(x, np.array([0.1, 0.3, 0.2])) == "falls (every step)"
    assert trend(x, np.array([0.4, 0.1, 0.5])) == "rises (1 of 2 steps)"
    assert trend(x, np.array([0.2, 0.2, NAN])) == "flat (steps n/a)"
    assert trend(x, np.array([NAN, 0.2, 0.3])) == "n/a"
    assert trend(np.array([1.0]), np.array([0.3])) == "n/a"


def test_trend_table_per_phi_and_per_sigma_with_disagreements_flagged() -> None:
    table = trend_table(_summary())
    assert table.columns[:2] == ("derivative", "at")
    by = {(row[0], row[1]): row[2:] for row in table.rows}
    assert by[("d mu / d sigma", "phi = 0.76")] == (
        "falls (every step)",
        "rises (every step)",
        "n/a",  # the paper route is NaN at sigma = 1
    )
    assert by[("d mu / d sigma", "phi = 0.8")] == (
        "falls (every step)",
        "falls (1 of 2 steps)",
        "falls (every step)",
    )
    assert by[("d mu / d phi", "sigma = 1")] == ("rises (every step)", "rises (every step)", "n/a")
    assert len(table.rows) == 2 + 3
    row = next(i for i, r in enumerate(table.rows) if r[1] == "phi = 0.76")
    assert (row, 3) in table.flagged  # the corrected route rises where the simulation falls
    assert (row, 4) not in table.flagged  # n/a is not a disagreement
    row = next(i for i, r in enumerate(table.rows) if r[1] == "phi = 0.8")
    assert not {(row, 3), (row, 4)} & table.flagged


def test_theory_table_values_errors_and_red_cells() -> None:
    flags = [("", ""), ("", "no minimum"), ("n_eff low", ""), ("", ""), ("", ""), ("", "")]
    table = theory_table(_summary(), flags)
    assert table.columns[0:3] == ("phi", "sigma", "mu sim")
    assert table.rows[0][2] == "0.3 +- 0.01" and table.rows[0][5] == "0.3"
    assert table.rows[1][5] == "n/a" and table.rows[2][7] == "n/a"
    assert table.rows[1][8] == "no" and table.rows[0][8] == "yes"
    assert table.rows[0][9] == "0.0006 +- 1e-06"
    assert {(1, 5), (1, 6), (2, 3), (2, 4), (1, 7), (1, 8)} <= table.flagged
    assert (4, 7) not in table.flagged  # chi2 = 2 is reproduced
    assert not any(k == 0 for k, _ in table.flagged)
    cells = render_html(
        title="t",
        overview=Table(("a",), ()),
        sections=(),
        skipped=(),
        results_table=Table(("a",), ()),
        study_text="",
        versions={},
        tables=[("Theory against simulation, point by point", "", table)],
    )
    assert cells.count('<td class="flag">') == len(table.flagged)
    assert "Theory against simulation, point by point" in cells


def test_comparison_table_has_paper_route_trend_and_g2_count() -> None:
    rows = {row[0]: row[1] for row in comparison_table(_summary()).rows}
    # phi 0.76 falls from sigma 10 to 100 (no value at 1); 0.80 falls at every step
    assert rows["paper-route mu* against sigma"] == (
        "falls monotonically in 2 of 2 phi rows; phi = 0.76 has values at 2 of 3 stresses"
    )
    # mu* of the corrected route: 0.76 rises at every step, 0.80 rises from 1 to 10
    assert rows["theory mu* against sigma"] == (
        "falls monotonically in 0 of 2 phi rows; rises between sigma = 1 and 100 at phi = "
        "0.76; rises between sigma = 1 and 10 at phi = 0.8"
    )
    assert rows["g2 reproduced (chi2/bin <= 2)"] == "4 of 5 points"


def test_theory_plots_draw_both_routes_the_diagonal_and_the_calibrated_line() -> None:
    from matplotlib.figure import Figure

    fig = Figure()
    left, right = fig.subplots(1, 2)
    plot_theory_vs_simulation(_summary(), ax=left)
    assert len(left.containers) == 2  # one errorbar set per route
    lo, hi = left.get_xlim()
    assert left.get_ylim() == (lo, hi) and lo < 0.2 and 0.7 < hi < 0.8
    assert any(np.allclose(line.get_xdata(), line.get_ydata()) for line in left.get_lines())
    assert left.get_xlabel() and left.get_ylabel() and left.get_legend() is not None
    plot_implied_f_p_star(_summary(), ax=right)
    assert len(right.containers) == 2  # one line per phi
    assert any(np.allclose(line.get_ydata(), 6.5e-4) for line in right.get_lines())
    assert right.get_xscale() == "log"
    empty = StudySummary.from_rows(np.array([0.8]), np.array([10.0]), [{}], {})
    plot_theory_vs_simulation(empty, ax=Figure().add_subplot())
    plot_implied_f_p_star(empty, ax=Figure().add_subplot())
