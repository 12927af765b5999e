"""``build_report(root)``: one self-contained HTML report of a finished study.

Reads the results that :func:`forcespace.study.runner.plan_study` lists for the
study of ``root`` (nothing else), summarizes them per state point
(:mod:`forcespace.report.summary`), draws the stage plot modules' figures and the
summary figures (:mod:`forcespace.plots.report`), and writes

* ``<root>/report/index.html``: self-contained (PNGs as base64 data URIs), with the
  paper's value beside each figure, the numbers behind it, its provenance, the
  study file and the software versions;
* ``<root>/report/figures/<id>.png``: every figure, named in the page;
* ``<root>/report/summary.csv``: the per-point summary table.

By default a study with a missing or incomplete result is refused
(:class:`~forcespace.errors.DataFormatError` naming the first one); with
``allow_missing=True`` the report is drawn from what exists and lists the rest.
"""

from __future__ import annotations

import csv
import dataclasses
import importlib
import importlib.metadata
import io
import os
import platform
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from forcespace.errors import DataFormatError
from forcespace.io.hdf5 import is_complete
from forcespace.progress import ProgressCallback, report
from forcespace.report.figures import (
    ReportFigure,
    Table,
    finite,
    render_png,
    representative_points,
    stage_figures,
    state_table,
)
from forcespace.report.html import render_html
from forcespace.report.load import StudyResults, collect_summary, open_study
from forcespace.report.paper import PAPER_REFERENCE_LINES, PAPER_TEXT, paper_value
from forcespace.report.summary import COLUMNS, StudySummary

__all__ = ["SECTIONS", "build_report", "software_versions"]

SECTIONS: tuple[tuple[str, str, str], ...] = (
    (
        "simulate",
        "Stage 1: simulation",
        "Steady-state rheology of the sheared monolayer. With several replicas per state "
        "point ([grid] replicas), the trajectory figures show the first replica; the "
        "averages and tables pool all of them.",
    ),
    ("summarize", "Stage 1: simulated rheology across the grid", ""),
    ("tile", "Stage 2: force tilings", "Tiling box, tiling stresses and vertex density."),
    ("correlate", "Stage 3: pair correlation in force space", "g2(h), clustering and lobes."),
    ("potential", "Stage 4: effective potential", ""),
    ("mc", "Stage 5: Monte Carlo of the vertex gas", ""),
    ("freeenergy", "Stage 6: free energy and mu*", ""),
    ("calibrate", "Stage 6: calibrated mu* across the grid", ""),
    ("rheology", "Stage 7: viscosity and DST flow diagram", ""),
)
"""(section key, heading, intro) in page order."""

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


def software_versions() -> dict[str, str]:
    """Versions of Python, forcespace and its numerical stack, and the sparse solver."""
    out = {"Python": platform.python_version(), "platform": platform.platform()}
    for name in (
        "forcespace",
        "numpy",
        "scipy",
        "numba",
        "h5py",
        "dask",
        "distributed",
        "matplotlib",
        "mkl",
        "qdldl",
        "scikit-sparse",
        "freud-analysis",
    ):
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = "not installed"
    from forcespace.suspension.resistance import resolve_solver

    names = {"pardiso": "oneMKL PARDISO", "cholmod": "CHOLMOD (scikit-sparse)", "qdldl": "qdldl"}
    small, large = resolve_solver("auto", 200), resolve_solver("auto", 2000)
    out["sparse solver"] = (
        names[large] if small == large else f"{names[small]} (N < 1000), {names[large]}"
    )
    return out


def _summary_figures(results: StudyResults, summary: StudySummary) -> list[ReportFigure]:
    from forcespace.plots import report as plots

    figures: list[ReportFigure] = []
    for column, section, againsts in STATE_FIGURES:
        if not results.has(section) or not summary.has(column):
            continue
        stage = next(c.stage for c in COLUMNS if c.name == column)
        tasks = [t for t in results.tasks if t.stage == stage]
        ref = PAPER_REFERENCE_LINES.get(column)
        for against in againsts:

            def draw(
                fig: Any, column: str = column, against: str = against, ref: Any = ref
            ) -> None:
                plots.plot_state(summary, column, fig.add_subplot(), against=against, reference=ref)

            figures.append(
                ReportFigure(
                    id=f"summary_{column}_vs_{against}",
                    title=f"{summary.label(column)} against {against}".replace("$", ""),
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
    figures.extend(_g2_comparisons(results))
    return figures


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
            title="Monte Carlo convergence: U/N_v along each run",
            section="mc",
            png=render_png(lambda fig: plots.plot_mc_traces(runs, labels, fig.add_subplot())),
            stage="mc",
            keys=tuple(t.key for t in tasks),
            params=tasks[0].params.canonical_json(),
            paper=PAPER_TEXT["mc_traces"],
            table=Table(("phi", "sigma", "records", "vertex acceptance", "box acceptance"), rows),
        )
    ]


def _rheology_tables(results: StudyResults, summary: StudySummary) -> dict[str, Table]:
    """Tables behind the stage-7 figures of :mod:`forcespace.plots.rheology`, by plot name."""
    if not results.has("rheology") or not is_complete(results.task("rheology").path):
        return {}
    flow = results.load("rheology")
    grid_rows = []
    for a, phi in enumerate(flow.phi):
        for b, sigma in enumerate(flow.sigma):
            grid_rows.append(
                (
                    phi,
                    sigma,
                    flow.mu_star[a, b],
                    flow.eta[a, b],
                    None if flow.eta_sim is None else flow.eta_sim[a, b],
                    None if flow.mu_sim is None else flow.mu_sim[a, b],
                    bool(flow.jammed[a, b]),
                )
            )
    grid_table = Table(
        ("phi", "sigma", "mu*", "eta theory", "eta_r sim", "mu sim", "jammed"), tuple(grid_rows)
    )
    sim_roots = flow.dst_roots_sim
    dst_rows = tuple(
        (
            phi,
            flow.max_slope[a],
            *(flow.dst_roots[a][:2]),
            *(sim_roots[a][:2] if sim_roots is not None else (None, None)),
        )
        for a, phi in enumerate(flow.phi)
    )
    dst_table = Table(
        ("phi", "max S", "theory root 1", "theory root 2", "sim root 1", "sim root 2"), dst_rows
    )
    scalars = Table(
        ("quantity", "value", "paper"),
        (
            ("mu_c", flow.mu_c, "mu*(0.80, 100); 0.285 = lowest simulated mu"),
            ("phi_DST (theory)", flow.phi_dst, "0.785"),
            ("phi_DST (simulation)", flow.phi_dst_sim, ""),
            ("f_p*", summary.scalars.get("f_p_star", float("nan")), "6.5e-4"),
            ("K (eta prefactor)", flow.eta_prefactor, ""),
        ),
    )
    return {
        "viscosity": grid_table,
        "eta_vs_mu": grid_table,
        "mu_star": grid_table,
        "flow_curves": grid_table,
        "mu_comparison": scalars,
        "flow_diagram": dst_table,
        "dst_condition": dst_table,
    }


def _g2_comparisons(results: StudyResults) -> list[ReportFigure]:
    """Seed Fig. 2c: g2 of the Monte Carlo vertex gas against the data's, per example point."""
    from forcespace.correlation.g2 import pair_correlation

    try:
        from forcespace.plots.montecarlo import plot_g2_comparison
    except ImportError:
        return []
    figures = []
    for point in representative_points(results.grid):
        corr_task, mc_task = results.task("correlate", point), results.task("mc", point)
        if not (is_complete(corr_task.path) and is_complete(mc_task.path)):
            continue
        target = results.load("correlate", point)
        sampled = pair_correlation(results.load("mc", point).frames(), target.params)

        def draw(fig: Any, target: Any = target, sampled: Any = sampled) -> None:
            plot_g2_comparison(target, sampled, axes=fig.subplots(1, 3))

        figures.append(
            ReportFigure(
                id=f"mc_g2_comparison_{point.label}",
                title=f"g2 of the Monte Carlo vertex gas against the data ({point.label})",
                section="mc",
                png=render_png(draw, (11.0, 3.6)),
                stage="mc",
                keys=(corr_task.key, mc_task.key),
                params=mc_task.params.canonical_json(),
                paper=PAPER_TEXT["g2_comparison"],
                table=Table(
                    ("quantity", "data", "Monte Carlo"),
                    (
                        ("frames", target.n_frames, sampled.n_frames),
                        ("mean N_v", target.mean_n_v, sampled.mean_n_v),
                        ("mean area", target.mean_area, sampled.mean_area),
                    ),
                ),
            )
        )
    return figures


def _nanmean(x: Any) -> float:
    x = np.asarray(x, dtype=float)
    return float(np.mean(x[np.isfinite(x)])) if np.any(np.isfinite(x)) else float("nan")


def _trend(summary: StudySummary, column: str) -> str:
    """How many phi rows of ``column`` fall from the lowest to the highest sigma."""
    values = summary.column(column)[0]
    falls = total = 0
    for phi in np.unique(summary.phi):
        idx = np.flatnonzero(summary.phi == phi)
        idx = idx[np.argsort(summary.sigma[idx])]
        if idx.size >= 2 and np.all(np.isfinite(values[idx[[0, -1]]])):
            total += 1
            falls += int(values[idx[-1]] < values[idx[0]])
    return f"falls in {falls} of {total} phi rows"


def comparison_table(summary: StudySummary) -> Table:
    """The study's headline numbers beside the paper's (METHODS.md section 8)."""
    p_script = summary.column("p_script")[0]
    n1_script = summary.column("n1_script")[0]
    with np.errstate(invalid="ignore", divide="ignore"):
        n1_ratio = _nanmean(np.abs(n1_script) / p_script)
    sc = summary.scalars
    rows: list[tuple[Any, ...]] = [
        (
            "sigma_box = mean Gamma_yy",
            _nanmean(summary.column("sigma_box")[0]),
            15.0,
            "set by the force scale (decision 7)",
        ),
        ("|N1-script| / P-script", n1_ratio, "~0", "mean over state points"),
        (
            "N_v / N",
            _nanmean(summary.column("n_v_per_particle")[0]),
            "~1.5",
            "N_v ~ 3000 at N = 2000; LF_DEM frames 1.33-1.48",
        ),
        ("f_p*", sc.get("f_p_star", float("nan")), 6.5e-4, "calibrated or fixed (decision 13)"),
        ("mu_c (theory)", sc.get("mu_c", float("nan")), "mu*(0.80, 100)", ""),
        (
            "lowest simulated mu",
            float(np.nanmin(summary.column("mu_sim")[0]))
            if summary.has("mu_sim")
            else float("nan"),
            0.285,
            "the paper's mu_c for eta(mu)",
        ),
        (
            "phi_DST (theory)",
            sc.get("phi_dst", float("nan")),
            0.785,
            "two DST roots for 0.785 <= phi <= 0.8",
        ),
        ("simulated mu against sigma", _trend(summary, "mu_sim"), "falls", "Fig. 3"),
        ("theory mu* against sigma", _trend(summary, "mu_star"), "falls", "Fig. 3"),
    ]
    hit = np.flatnonzero(np.isclose(summary.phi, 0.76) & np.isclose(summary.sigma, 10.0))
    if hit.size:
        k = int(hit[0])
        for name, label in (
            ("fit_c", "C"),
            ("fit_a", "a"),
            ("fit_b", "b"),
            ("peak_height", "H"),
            ("xi_hwhm", "xi (HWHM)"),
            ("intensity", "I"),
        ):
            ref = paper_value(name, 0.76, 10.0)
            rows.append(
                (
                    f"radial fit at (0.76, 10): {label}",
                    summary.column(name)[0][k],
                    ref,
                    "SI; H, xi, I derived in METHODS.md 8",
                )
            )
    return Table(("quantity", "this study", "paper", "note"), tuple(rows))


def _summary_csv(summary: StudySummary) -> str:
    out = io.StringIO()
    writer = csv.writer(out)
    names = [c.name for c in COLUMNS]
    writer.writerow(["phi", "sigma", *[x for n in names for x in (n, f"{n}_err")]])
    for k in range(summary.n_points):
        row: list[Any] = [summary.phi[k], summary.sigma[k]]
        for n in names:
            v, e = summary.column(n)
            row.extend([repr(float(v[k])), repr(float(e[k]))])
        writer.writerow(row)
    return out.getvalue()


def _write_text(path: Path, text: str | bytes) -> None:
    """Write atomically (temporary name, then rename)."""
    data = text.encode("utf-8") if isinstance(text, str) else text
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def build_report(
    root: str | Path,
    study_path: str | Path | None = None,
    *,
    allow_missing: bool = False,
    progress: ProgressCallback | None = None,
) -> Path:
    """Build ``<root>/report/index.html`` from the study's results; return its path."""
    import matplotlib

    matplotlib.use("Agg")
    results = open_study(root, study_path)
    missing = results.missing()
    if missing and not allow_missing:
        first = missing[0]
        raise DataFormatError(
            f"{first.path}: no complete result for {first.label} ({len(missing)} of "
            f"{len(results.tasks)} results missing); run the study first, or allow a "
            "partial report (--partial)"
        )
    report(progress, 0, 3, "summary")
    summary = collect_summary(results)
    report(progress, 1, 3, "stage figures")
    figures, skipped = stage_figures(results, summary)
    tables = _rheology_tables(results, summary)
    figures = [
        dataclasses.replace(f, table=tables.get(f.id.removeprefix("rheology_"), f.table))
        if f.stage == "rheology"
        else f
        for f in figures
    ]
    report(progress, 2, 3, "summary figures")
    figures.extend(_summary_figures(results, summary))
    out = results.root / "report"
    (out / "figures").mkdir(parents=True, exist_ok=True)
    seen: set[str] = set()
    unique = []
    for fig in figures:
        if fig.id in seen:
            continue
        seen.add(fig.id)
        unique.append(fig)
        _write_text(out / "figures" / f"{fig.id}.png", fig.png)
    _write_text(out / "summary.csv", _summary_csv(summary))
    sections = [
        (heading, intro, [f for f in unique if f.section == key])
        for key, heading, intro in SECTIONS
    ]
    study = results.study
    overview = Table(
        ("item", "value"),
        (
            ("study", study.name),
            ("study file", str(results.study_file)),
            (
                "state points",
                f"{len(study.grid)}: phi in {sorted({p.phi for p in study.grid})}, "
                f"sigma in {sorted({p.sigma for p in study.grid})}",
            ),
            ("results", f"{len(results.tasks) - len(missing)} of {len(results.tasks)} complete"),
            *((k, v) for k, v in summary.scalars.items()),
        ),
    )
    results_table = Table(
        ("stage", "point", "key", "file", "complete"),
        tuple(
            (
                t.stage,
                t.point.label if t.point else "(study)",
                t.key,
                str(t.path.relative_to(results.root)),
                t not in missing,
            )
            for t in results.tasks
        ),
    )
    page = render_html(
        title=f"forcespace report: {study.name}",
        overview=overview,
        sections=sections,
        skipped=skipped + [f"{t.label}: result missing ({t.path})" for t in missing],
        results_table=results_table,
        study_text=results.study_file.read_text(encoding="utf-8"),
        versions=software_versions(),
        comparison=comparison_table(summary),
    )
    index = out / "index.html"
    _write_text(index, page)
    report(progress, 3, 3, f"{len(unique)} figures")
    return index


def finite_columns(summary: StudySummary) -> list[str]:
    """Names of the summary columns with at least one finite value."""
    return [c.name for c in COLUMNS if finite(summary.column(c.name)[0])]
