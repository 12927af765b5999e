"""The study-wide figures: each summary column against sigma or phi over every state
point (:data:`STATE_FIGURES`, drawn by :mod:`forcespace.plots.report`), the Monte Carlo
traces, and the theory against the simulation (:mod:`forcespace.plots.theory`).

Each stage's per-point and multi-panel figures are drawn by :mod:`forcespace.report.figures`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from forcespace.io.hdf5 import is_complete
from forcespace.report.comparison import theory_flags, theory_table
from forcespace.report.elements import ReportFigure, Table
from forcespace.report.figures import render_png, state_table
from forcespace.report.load import StudyResults
from forcespace.report.paper import PAPER_REFERENCE_LINES, PAPER_TEXT
from forcespace.report.summary import COLUMNS, StudySummary

__all__ = ["STATE_FIGURES", "no_value_note", "summary_figures"]


# (column, section, against) of the summary figures drawn with plot_state.
STATE_FIGURES: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("eta_r", "summarize", ("sigma",)),
    ("mu_sim", "summarize", ("sigma", "phi")),
    ("pressure", "summarize", ("sigma",)),
    ("n1", "summarize", ("sigma",)),
    ("frictional_fraction", "summarize", ("sigma",)),
    ("sigma_box", "tile", ("sigma",)),
    ("p_script", "tile", ("sigma", "phi")),
    ("n1_script", "tile", ("sigma", "phi")),
    ("rho_v", "tile", ("sigma", "phi")),
    ("n_v_per_particle", "tile", ("phi",)),
    ("mu_tiling", "tile", ("sigma",)),
    ("peak_height", "correlate", ("phi", "sigma")),
    ("xi_hwhm", "correlate", ("phi", "sigma")),
    ("intensity", "correlate", ("phi", "sigma")),
    ("theta_1", "correlate", ("phi", "sigma")),
    ("theta_2", "correlate", ("phi", "sigma")),
    ("mc_mu", "mc", ("sigma",)),
    ("mu_star_raw", "freeenergy", ("sigma",)),
    ("mu_star", "calibrate", ("sigma", "phi")),
)


def summary_figures(results: StudyResults, summary: StudySummary) -> list[ReportFigure]:
    from forcespace.plots import report as plots

    figures: list[ReportFigure] = []
    for column, section, againsts in STATE_FIGURES:
        if not results.has(section) or not summary.has(column):
            continue
        stage = next(c.stage for c in COLUMNS if c.name == column)
        tasks = [t for t in results.tasks if t.stage == stage]
        ref = PAPER_REFERENCE_LINES.get(column)
        for against in againsts:
            x_name = r"$\sigma_{xy}/\sigma_0$" if against == "sigma" else r"$\phi$"
            title = f"{summary.label(column)} against {x_name}"

            def draw(
                fig: Any, column: str = column, against: str = against, ref: Any = ref
            ) -> None:
                ax = fig.add_subplot()
                plots.plot_state(summary, column, ax, against=against, reference=ref)
                per = r"$\phi$" if against == "sigma" else r"$\sigma$"
                ax.set_title(f"all state points, one line per {per}", fontsize="medium")

            figures.append(
                ReportFigure(
                    id=f"summary_{column}_vs_{against}",
                    title=title,
                    caption=(
                        "Points with 1 standard error (over frames or blocks); a dashed "
                        "line is the paper's value where it states one for every point."
                        if ref is not None
                        else "Points with 1 standard error (over frames or blocks)."
                    )
                    + no_value_note(summary, column),
                    section=section,
                    png=render_png(draw),
                    stage=stage,
                    keys=tuple(t.key for t in tasks),
                    params=tasks[0].params.canonical_json(),
                    paper=PAPER_TEXT.get(column, ""),
                    table=state_table(summary, column),
                )
            )
    figures.extend(_mc_traces(results))
    figures.extend(_theory_figure(results, summary))
    return figures


def no_value_note(summary: StudySummary, column: str) -> str:
    """The caption's note on the state points a summary figure has no point for (a fit
    that did not converge, a quantity not defined there), so that a gap is not misread."""
    values = summary.column(column)[0]
    gaps = [
        f"({summary.phi[k]:g}, {summary.sigma[k]:g})"
        for k in range(summary.n_points)
        if not np.isfinite(values[k])
    ]
    if not gaps:
        return ""
    return (
        f" No value at $(\\phi, \\sigma/\\sigma_0)$ = {', '.join(gaps)} (NaN in the "
        "summary, e.g. a fit that did not converge)."
    )


def _theory_figure(results: StudyResults, summary: StudySummary) -> list[ReportFigure]:
    """mu* of both routes against the simulated mu; the f_p* each point's box implies."""
    from forcespace.plots import theory

    if not summary.has("mu_sim") or not (summary.has("mu_star") or summary.has("mu_star_paper")):
        return []
    tasks = [t for t in results.tasks if t.stage in ("summarize", "mc", "calibrate")]
    calibrate = [t for t in tasks if t.stage == "calibrate"]

    def draw(fig: Any) -> None:
        left, right = fig.subplots(1, 2)
        theory.plot_theory_vs_simulation(summary, ax=left)
        theory.plot_implied_f_p_star(summary, ax=right)
        left.set_title(r"$\mu^*$ of both routes against the simulated $\mu$", fontsize="medium")
        right.set_title(r"$f_p^*$ for which each point's box is the minimum", fontsize="medium")

    return [
        ReportFigure(
            id="summary_theory_vs_simulation",
            title=r"Theory against simulation: $\mu^*$ (both routes) against the simulated "
            r"$\mu$; the $f_p^*$ implied by each point's box",
            section="calibrate",
            png=render_png(draw, (10.4, 4.0)),
            stage="calibrate",
            keys=tuple(t.key for t in tasks),
            params=(calibrate or tasks)[0].params.canonical_json(),
            paper="The test the paper proposes: mu*(phi, sigma) from the vertex gas's free "
            "energy at one f_p* should match the simulated mu at every point (Fig. 3). A "
            "single f_p* can only do so if the f_p* implied by every point's own box is the "
            "same.",
            table=theory_table(summary, theory_flags(results, summary)),
        )
    ]


def _mc_traces(results: StudyResults) -> list[ReportFigure]:
    from forcespace.plots import report as plots

    tasks = [t for t in results.tasks if t.stage == "mc" and is_complete(t.path)]
    if not tasks:
        return []
    runs = [results.load("mc", t.point) for t in tasks]
    labels = [t.point.label if t.point else t.stage for t in tasks]
    rows = tuple(
        (
            t.point.phi,
            t.point.sigma,
            len(r.sweep),
            float(r.vertex_acceptance),
            float(r.box_acceptance),
        )
        for t, r in zip(tasks, runs)
        if t.point is not None
    )
    return [
        ReportFigure(
            id="summary_mc_traces",
            title="Monte Carlo convergence: $U/N_v$ along each run",
            section="mc",
            png=render_png(_titled(lambda ax: plots.plot_mc_traces(runs, labels, ax), _TRACES)),
            stage="mc",
            keys=tuple(t.key for t in tasks),
            params=tasks[0].params.canonical_json(),
            paper=PAPER_TEXT["mc_traces"],
            table=Table(("phi", "sigma", "records", "vertex acceptance", "box acceptance"), rows),
        )
    ]


_TRACES = "every Monte Carlo run, one line per state point"


def _titled(plot: Any, title: str) -> Any:
    """A ``draw(fig)`` for :func:`render_png`: ``plot(ax)`` on one axes titled ``title``."""

    def draw(fig: Any) -> None:
        ax = fig.add_subplot()
        plot(ax)
        ax.set_title(title, fontsize="medium")

    return draw
