"""The report's parts on hand-made inputs: state-point choice, paper values, tables, plots."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from forcespace.plots.report import plot_state
from forcespace.report.figures import render_png, representative_points, state_table
from forcespace.report.html import format_value
from forcespace.report.paper import paper_value
from forcespace.report.summary import StudySummary, summarize_point
from forcespace.study.config import StatePoint


def _summary() -> StudySummary:
    phi = np.array([0.76, 0.76, 0.80, 0.80])
    sigma = np.array([10.0, 100.0, 10.0, 100.0])
    rows = [{"peak_height": (40.0 + k, 1.0), "sigma_box": (15.0, 0.01)} for k in range(4)]
    rows[3]["peak_height"] = (math.nan, math.nan)  # a failed fit
    return StudySummary.from_rows(phi, sigma, rows, {"f_p_star": 6.5e-4})


def test_representative_points_are_the_papers_examples_when_in_the_grid() -> None:
    grid = [StatePoint(p, s) for p in (0.76, 0.79, 0.80) for s in (1, 5, 10, 100)]
    reps = representative_points(grid)
    assert reps == (StatePoint(0.76, 10), StatePoint(0.79, 5), StatePoint(0.80, 100))
    small = [StatePoint(0.72, 1), StatePoint(0.76, 100)]
    assert set(representative_points(small)) <= set(small)


def test_state_table_gives_the_papers_value_only_where_it_has_one() -> None:
    table = state_table(_summary(), "peak_height")
    assert table.columns == ("phi", "sigma", "peak_height", "error", "paper")
    assert table.rows[0][-1] == 45.352  # (0.76, 10): the SI fit
    assert all(row[-1] == "" for row in table.rows[1:])
    assert paper_value("peak_height", 0.760000000001, 10.0) == 45.352


def test_summary_columns_and_missing_values() -> None:
    s = _summary()
    values, errors = s.column("peak_height")
    assert np.isnan(values[3]) and values[0] == 40.0 and errors[1] == 1.0
    assert s.has("peak_height") and not s.has("eta_r")
    assert np.all(np.isnan(s.column("no_such_column")[0]))
    assert summarize_point("potential", object()) == {}
    assert format_value(float("nan")) == "" and format_value(0.123456789) == "0.123457"
    assert format_value("<b>") == "&lt;b&gt;"


def test_plot_state_draws_one_line_per_group_and_the_reference() -> None:
    from matplotlib.figure import Figure

    ax = Figure().add_subplot()
    plot_state(_summary(), "sigma_box", ax, against="sigma", reference=15.0)
    assert len(ax.containers) == 2  # one errorbar line per phi
    assert any(np.allclose(line.get_ydata(), 15.0) for line in ax.get_lines())
    assert ax.get_xscale() == "log"
    png = render_png(
        lambda fig: plot_state(_summary(), "peak_height", fig.add_subplot(), against="phi")
    )
    assert png.startswith(b"\x89PNG")


def test_tiny_report_has_the_theory_tables_and_figure(tiny_root: Path) -> None:
    page = (tiny_root / "report" / "index.html").read_text(encoding="utf-8")
    assert "Theory against simulation, point by point" in page
    assert "Theory against simulation: trends" in page
    assert "mu* paper route" in page and "f_p* implied" in page and "d mu / d phi" in page
    assert "g2 reproduced (chi2/bin &lt;= 2)" in page
    assert "paper-route mu* against sigma" in page
    figure = tiny_root / "report" / "figures" / "summary_theory_vs_simulation.png"
    assert figure.read_bytes().startswith(b"\x89PNG")
    assert 'data-file="figures/summary_theory_vs_simulation.png"' in page
