"""Draw the report's figures: each stage's figures from the table :data:`FIGURES`.

A :class:`ReportFigure` is one PNG with everything the report states beside it:
its title, section, the stage and result keys it was drawn from, those results'
parameters (provenance), the paper's corresponding value, and a :class:`Table`
of the numbers behind it.

Stage figures are declared, not found: :data:`FIGURES` maps a stage of
:data:`forcespace.study.pipeline.PIPELINE` to its :class:`Figure` entries, each a plot
function of :mod:`forcespace.plots` and what it draws (which results, which part of
them). A per-point figure is drawn at every grid point (``points="all"``) or only at
the study's representative state points (``points="representative"``,
:func:`representative_points`: the grid points nearest the paper's examples (0.76,
10), (0.79, 5) and (0.80, 100)), which keeps a large study's report a few MB; an
``across_sigma`` figure gets the results along sigma at the largest phi, one panel
each. A figure whose results are not there yet
(a partial report) is listed in ``skipped``; a figure that fails raises: a broken
figure is a bug, not a line in the report.
"""

from __future__ import annotations

import dataclasses
import io
import math
import re
from collections.abc import Callable, Mapping, Sequence
from types import MappingProxyType
from typing import Any

import numpy as np

from forcespace.io.hdf5 import is_complete
from forcespace.paper import SIGMA_BOX
from forcespace.plots import correlation as _correlation
from forcespace.plots import freeenergy as _freeenergy
from forcespace.plots import montecarlo as _montecarlo
from forcespace.plots import potential as _potential
from forcespace.plots import rheology as _rheology
from forcespace.plots import suspension as _suspension
from forcespace.plots import tiling as _tiling
from forcespace.report.load import StudyResults
from forcespace.report.paper import PAPER_TEXT, paper_value
from forcespace.report.summary import COLUMNS, StudySummary
from forcespace.study.config import StatePoint

__all__ = [
    "FIGURES",
    "POINT_CHOICES",
    "Figure",
    "ReportFigure",
    "Table",
    "figure_points",
    "render_png",
    "representative_points",
    "sequence_points",
    "stage_figures",
]

PAPER_EXAMPLES: tuple[tuple[float, float], ...] = ((0.76, 10.0), (0.79, 5.0), (0.80, 100.0))
"""State points the paper shows in detail (radial fit; MC series; calibration point)."""

DPI = 200
"""Resolution of the report's PNGs: a 5.2 x 3.9 in figure is 1040 x 780 px (print quality;
the page shows it at half size, sharp on high-density screens)."""

POINT_CHOICES: tuple[str, ...] = ("all", "representative")
"""Where the per-point figures are drawn (:func:`figure_points`): at every grid point, or
only at the :func:`representative_points` (a 26-point study's report stays a few MB)."""

MAX_PNG_BYTES = 300_000
"""A PNG larger than this (a noisy colour map) is stored with a 256-colour palette."""


@dataclasses.dataclass(frozen=True)
class Table:
    """A small table: column names and rows of plain values.

    ``flagged`` holds the ``(row, column)`` indices of cells the report shows in red
    (a value not to be trusted: a flagged mu*, a g2 not reproduced, an unconverged run).
    """

    columns: tuple[str, ...]
    rows: tuple[tuple[Any, ...], ...]
    flagged: frozenset[tuple[int, int]] = frozenset()


@dataclasses.dataclass(frozen=True)
class ReportFigure:
    """One figure of the report (PNG bytes plus what the report says beside it)."""

    id: str  # file stem, unique in the report: figures/<id>.png
    title: str
    section: str  # a stage name, or "summary"
    png: bytes
    stage: str  # stage whose results it draws
    keys: tuple[str, ...]  # content keys of those results
    params: str  # canonical JSON of the stage parameters (first point)
    paper: str = ""
    table: Table | None = None
    caption: str = ""  # what the marks are, in the page's words ($...$ maths allowed)
    point: StatePoint | None = None  # the state point of a per-point figure (page groups)


def point_title(point: StatePoint) -> str:
    """A panel's title naming its state point, e.g. ``$\\phi$ = 0.76, $\\sigma/\\sigma_0$ = 10``."""
    return rf"$\phi$ = {point.phi:g}, $\sigma/\sigma_0$ = {point.sigma:g}"


def data_axes(fig: Any) -> list[Any]:
    """The axes of ``fig`` that hold data (every visible axes but the colour bars)."""
    return [ax for ax in fig.axes if getattr(ax, "_colorbar", None) is None and ax.get_visible()]


def _label_panels(fig: Any, titles: Sequence[str]) -> None:
    """Give each data axes without a title the matching entry of ``titles`` (or the
    only one, as the figure's title when several panels share one point)."""
    axes = data_axes(fig)
    if len(titles) == len(axes):
        for ax, title in zip(axes, titles):
            ax.set_title(
                f"{title}; {ax.get_title()}" if ax.get_title() else title, fontsize="medium"
            )
    elif len(titles) == 1:
        for ax in axes:
            if not ax.get_title():
                ax.set_title(titles[0], fontsize="medium")
        if all(ax.get_title() != titles[0] for ax in axes):
            fig.suptitle(titles[0], fontsize="medium")


def render_png(
    draw: Callable[[Any], None], figsize: tuple[float, float] = (5.2, 3.9), dpi: float = DPI
) -> bytes:
    """Run ``draw(fig)`` on a new Agg figure and return it as PNG bytes (:data:`DPI`)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    draw(fig)
    return _png(fig, dpi)


def _png(fig: Any, dpi: float = DPI) -> bytes:
    """``fig`` as PNG bytes at :data:`DPI`; palette-quantized above :data:`MAX_PNG_BYTES`.

    Colour maps of noisy data compress badly at print resolution (a g2 map is about
    0.8 MB in RGBA); 256 colours are as many as a matplotlib colormap holds, so the
    quantized image loses nothing a reader sees (fewer, e.g. 64, lose the colour map's
    rare ends: g2 ~ 0 turned brown).
    """
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    png = buffer.getvalue()
    if len(png) <= MAX_PNG_BYTES:
        return png
    from PIL import Image

    image = Image.open(io.BytesIO(png)).convert("RGB").quantize(256)
    out = io.BytesIO()
    image.save(out, format="PNG", optimize=True)
    return out.getvalue() if out.tell() < len(png) else png


def representative_points(grid: Sequence[StatePoint]) -> tuple[StatePoint, ...]:
    """Grid points nearest the paper's examples (distance in phi and log10 sigma), unique."""
    out: list[StatePoint] = []
    for phi, sigma in PAPER_EXAMPLES:
        best = min(
            grid,
            key=lambda p: (
                ((p.phi - phi) / 0.01) ** 2 + (math.log10(p.sigma) - math.log10(sigma)) ** 2
            ),
        )
        if best not in out:
            out.append(best)
    return tuple(out)


def figure_points(grid: Sequence[StatePoint], points: str = "all") -> tuple[StatePoint, ...]:
    """The state points the per-point figures are drawn at (:data:`POINT_CHOICES`):
    ``"all"``, every grid point in order of phi then sigma; ``"representative"``, the
    :func:`representative_points`.

    >>> grid = [StatePoint(f, s) for f in (0.80, 0.76) for s in (100, 10)]
    >>> [p.label for p in figure_points(grid)]
    ['phi0.76_sigma10', 'phi0.76_sigma100', 'phi0.8_sigma10', 'phi0.8_sigma100']
    >>> len(figure_points(grid, "representative"))
    3
    """
    if points == "all":
        return tuple(sorted(grid, key=lambda p: (p.phi, p.sigma)))
    if points == "representative":
        return representative_points(grid)
    raise ValueError(f"points = {points!r}: expected one of {', '.join(POINT_CHOICES)}")


@dataclasses.dataclass(frozen=True)
class Figure:
    """One figure of a stage, as :data:`FIGURES` declares it.

    ``plot`` is a plot function of :mod:`forcespace.plots`, called as
    ``plot(*select(*results), ax=ax)`` on one axes, or with ``axes=`` a row of
    ``panels`` axes; ``results`` are the results of ``sources`` (default: the figure's
    own stage) at the point drawn. ``select`` (default: the results themselves) picks
    the part a plot draws, e.g. a trajectory's last snapshot. ``across_sigma`` draws
    one panel per sigma at the largest phi: ``plot(results_along_sigma, axes=...)``;
    ``across_phi`` one panel per phi at the largest sigma that every phi row holds (the
    paper's Fig. 2a), the same call;
    ``every_point`` one panel per grid point (rows phi, columns sigma), the same call.
    ``needs(result)``, if given, returns why the figure does not apply to a result
    (``""`` if it does), e.g. a free-energy curve run without the mechanical route.
    ``title`` and ``table(*arguments)`` replace the default title (:data:`HEADINGS`) and
    the point's summary table; ``caption`` says what the marks are.
    """

    plot: Callable[..., Any]
    sources: tuple[str, ...] = ()
    select: Callable[..., tuple[Any, ...]] | None = None
    panels: int = 0
    across_sigma: bool = False
    across_phi: bool = False
    every_point: bool = False
    needs: Callable[[Any], str] | None = None
    title: str = ""
    table: Callable[..., Table] | None = None
    size: tuple[float, float] = (5.2, 3.9)
    caption: str = ""

    @property
    def name(self) -> str:
        """The plot function's name without ``plot_`` (figure ids and the paper's text)."""
        return self.plot.__name__.removeprefix("plot_")


def _last_snapshot(trajectory: Any) -> tuple[Any]:
    return (trajectory.snapshots[-1],)


def _last_tiling(series: Any) -> tuple[Any]:
    return (series.tilings[-1],)


def _target_and_sampled(target: Any, run: Any) -> tuple[Any, Any]:
    """The data's g2 and the Monte Carlo vertex gas's, on the data's bins."""
    from forcespace.correlation.g2 import pair_correlation

    return target, pair_correlation(run.frames(), target.params)


def _g2_comparison_table(target: Any, sampled: Any) -> Table:
    return Table(
        ("quantity", "data", "Monte Carlo"),
        (
            ("frames", target.n_frames, sampled.n_frames),
            ("mean N_v", target.mean_n_v, sampled.mean_n_v),
            ("mean area", target.mean_area, sampled.mean_area),
        ),
    )


def _mechanical_samples(curve: Any) -> str:
    return "" if curve.mechanical is not None else "the curve has no mechanical-route samples"


FORCE_UNIT_NOTE = (
    r"$h$ and $\Gamma$ are in the tiling's force unit $F_s$: the state point's pair forces "
    r"divided by one constant, chosen so that the mean $\Gamma_{yy}$ of its frames is 15 "
    "(TilingParams.scale = 'sigma_box', the paper's value; forcespace.tiling.build)."
)
"""What the force unit F_s on the force-space axes is (the tile and correlate sections),
for the default tiling; :func:`force_unit_note` says it for a study's own."""


def force_unit_note(params: Any) -> str:
    """:data:`FORCE_UNIT_NOTE` for a study's tiling parameters (``TilingParams``).

    >>> from types import SimpleNamespace
    >>> force_unit_note(SimpleNamespace(scale="fixed", force_scale=2.0))[-61:]
    'divided by the fixed force_scale = 2 F0 (TilingParams.scale).'
    """
    scale = getattr(params, "scale", "sigma_box")
    head = r"$h$ and $\Gamma$ are in the tiling's force unit $F_s$: the state point's pair forces "
    if scale == "sigma_box" and getattr(params, "sigma_box", SIGMA_BOX) == SIGMA_BOX:
        return FORCE_UNIT_NOTE
    if scale == "sigma_box":
        return (
            head + r"divided by one constant, chosen so that the mean $\Gamma_{yy}$ of its "
            f"frames is {params.sigma_box:g} (TilingParams.scale = 'sigma_box'; the paper's is 15)."
        )
    if scale == "imposed_stress":
        return head + "divided by the imposed shear stress (TilingParams.scale = 'imposed_stress')."
    return (
        head + f"divided by the fixed force_scale = {params.force_scale:g} F0 (TilingParams.scale)."
    )


_FREE_ENERGY_PAPER = (
    Figure(_freeenergy.plot_convergence),
    Figure(_freeenergy.plot_epsilon),
    Figure(_freeenergy.plot_free_energy),
    Figure(_freeenergy.plot_nv_scaling),
)

FIGURES: Mapping[str, tuple[Figure, ...]] = MappingProxyType(
    {
        "simulate": (
            Figure(_suspension.plot_rheology),
            # wider: the square box and its legend beside it
            Figure(_suspension.plot_snapshot, select=_last_snapshot, size=(6.4, 3.9)),
        ),
        "tile": (
            Figure(_tiling.plot_force_network, sources=("simulate",), select=_last_snapshot),
            Figure(_tiling.plot_tiling, select=_last_tiling),
        ),
        "correlate": (
            Figure(_correlation.plot_g2_map),
            Figure(_correlation.plot_g2_maps, across_sigma=True),
            Figure(
                _correlation.plot_g2_maps,
                across_phi=True,
                title=r"$g_2(\vec h)$ across $\phi$ (seed Fig. 2a)",
            ),
            Figure(
                _correlation.plot_g2_maps,
                every_point=True,
                title=r"$g_2(\vec h)$ in force space (seed Fig. 2a)",
                caption="One colour scale for all panels, centred on $g_2$ = 1 (red: more "
                "vertex pairs than an ideal gas, blue: fewer). " + FORCE_UNIT_NOTE,
            ),
            Figure(
                _correlation.plot_radial_fits,
                every_point=True,
                caption="Points: the radial $g_2(h)$ with 1 standard error; line: the SI's fit "
                "form $1 + C(e^{1/(a + b h^2)} - 1)$ where the fit converged (its parameters in "
                "the summary tables); dotted: $\\xi$ (HWHM). One logarithmic y range for all "
                "panels.",
            ),
            Figure(_correlation.plot_lobe_profile),
            Figure(_correlation.plot_radial_fit),
        ),
        "potential": (
            Figure(_potential.plot_potential),
            Figure(_potential.plot_potential_cuts),
        ),
        "mc": (
            Figure(_montecarlo.plot_mu_histogram),
            Figure(_montecarlo.plot_mu_trajectory),
            Figure(
                _montecarlo.plot_g2_comparison,
                sources=("correlate", "mc"),
                select=_target_and_sampled,
                panels=3,
                table=_g2_comparison_table,
                size=(11.0, 3.6),
            ),
        ),
        "freeenergy": (
            Figure(_freeenergy.plot_free_energy),
            Figure(_freeenergy.plot_mechanical, needs=_mechanical_samples),
        ),
        # the paper's estimator runs only here (compute_paper_route forces it)
        "paper_route": _FREE_ENERGY_PAPER,
        "rheology": (
            Figure(_rheology.plot_dst_condition),
            Figure(_rheology.plot_eta_vs_mu),
            Figure(_rheology.plot_flow_curves),
            Figure(_rheology.plot_flow_diagram),
            Figure(_rheology.plot_mu_comparison),
            Figure(_rheology.plot_mu_star),
            Figure(_rheology.plot_viscosity),
        ),
    }
)
"""Stage -> its figures, in the order the report shows them (a test checks that every
key is a stage of :data:`forcespace.study.pipeline.PIPELINE` and draws every figure)."""


HEADINGS: Mapping[str, str] = MappingProxyType(
    {
        "rheology": r"Viscosity $\eta_r$ against strain",
        "snapshot": "Particles and pair forces (last snapshot)",
        "force_network": "Force network (last snapshot; seed Fig. 1a)",
        "tiling": "Force tiling (last frame; seed Fig. 1b)",
        "g2_map": r"$g_2(\vec h)$ in force space (seed Fig. 2a)",
        "g2_maps": r"$g_2(\vec h)$ across $\sigma$ (seed Fig. 2a)",
        "lobe_profile": r"Angular profile of $g_2$ and the lobe angles",
        "radial_fit": r"Radial $g_2(h)$ and the clustering fit (SI)",
        "radial_fits": r"Radial $g_2(h)$ and the clustering fit (SI)",
        "potential": r"Effective potential $\beta V(\vec h)$ (seed Fig. 2b)",
        "potential_cuts": r"$\beta V$ along rays of $\vec h$",
        "mu_histogram": r"Distribution of the Monte Carlo box parameter $\mu$",
        "mu_trajectory": r"Monte Carlo trace of $\mu$",
        "free_energy": r"Free energy $f(\mu)$ and its minimum $\mu^*$ (seed Fig. 3 inset)",
        "mechanical": r"Mechanical route to $\mu^*$",
        "convergence": r"Convergence of $\epsilon$ with the Monte Carlo length (SI)",
        "epsilon": r"$\epsilon(\mu, N_v)$ (seed Fig. 3)",
        "nv_scaling": r"$N_v^3$ scaling of $\epsilon$ (SI)",
        "dst_condition": r"DST condition (seed Eq. 8; Fig. 4 inset)",
        "eta_vs_mu": r"Viscosity against $\mu$ (SI)",
        "flow_curves": r"Flow curves $\dot\gamma(\sigma)$",
        "flow_diagram": r"DST flow diagram in $(\phi, \sigma)$",
        "mu_comparison": r"$\mu^*$ (theory) against $\mu$ (simulation)",
        "mu_star": r"$\mu^*(\phi, \sigma)$ (seed Fig. 4)",
        "viscosity": r"Viscosity against shear stress (SI flow curves)",
        "g2_comparison": r"$g_2$ of the Monte Carlo vertex gas against the data (seed Fig. 2c)",
    }
)
"""A figure's heading by plot name (the page's title and, for a study-wide figure
without one, the panel's title)."""


def _title(name: str) -> str:
    return HEADINGS.get(name, name.removeprefix("plot_").replace("_", " "))


TABLE_STAGE: dict[str, str] = {"simulate": "summarize", "potential": "correlate"}
"""Stage whose summary columns are tabled beside a stage's figures (default: itself)."""


def _point_table(summary: StudySummary, stage: str, k: int) -> Table | None:
    rows = []
    source = TABLE_STAGE.get(stage, stage)
    for col in COLUMNS:
        if col.stage != source:
            continue
        values, errors = summary.column(col.name)
        ref = paper_value(col.name, float(summary.phi[k]), float(summary.sigma[k]))
        rows.append((col.name, values[k], errors[k], col.unit, "" if ref is None else ref))
    if not rows:
        return None
    return Table(("quantity", "value", "error", "unit", "paper"), tuple(rows))


def _render(
    figure: Figure, arguments: tuple[Any, ...], n_panels: int, titles: Sequence[str]
) -> bytes:
    """The figure drawn with every panel titled: ``titles`` one per panel, or one for all."""

    def draw(fig: Any) -> None:
        if n_panels:
            figure.plot(*arguments, axes=fig.subplots(1, n_panels, squeeze=False)[0])
        else:
            figure.plot(*arguments, ax=fig.add_subplot())
        _label_panels(fig, titles)

    return render_png(draw, figure.size)


def stage_figures(
    results: StudyResults,
    summary: StudySummary,
    table: Mapping[str, Sequence[Figure]] = FIGURES,
    points: str = "representative",
) -> tuple[list[ReportFigure], list[str]]:
    """The figures of ``table`` (default :data:`FIGURES`) for the study's stages, the
    per-point ones at :func:`figure_points` ``(grid, points)`` (``build_report`` passes
    its own choice, by default ``"all"``).

    Also returns ``skipped``: a line for each figure not drawn because its results are
    missing (a partial report) or it does not apply (:attr:`Figure.needs`).
    """
    figures: list[ReportFigure] = []
    skipped: list[str] = []
    reps = figure_points(results.grid, points)
    for stage, entries in table.items():
        if not results.has(stage):
            continue
        points: Sequence[StatePoint | None] = reps if results.is_point_stage(stage) else (None,)
        for figure in entries:
            if figure.across_sigma or figure.across_phi:
                outcome = [_sequence_figure(results, stage, figure)]
            elif figure.every_point:
                outcome = [_grid_figure(results, stage, figure)]
            else:
                outcome = [_point_figure(results, summary, stage, figure, p) for p in points]
            for item in outcome:
                if isinstance(item, str):
                    skipped.append(item)
                else:
                    figures.append(item)
    return figures, skipped


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text).strip("_")


def _point_figure(
    results: StudyResults,
    summary: StudySummary,
    stage: str,
    figure: Figure,
    point: StatePoint | None,
) -> ReportFigure | str:
    """``figure`` of ``stage`` at ``point``; or why it is not drawn (results missing, needs)."""
    where = "" if point is None else f" at {point.label}"
    sources = figure.sources or (stage,)
    tasks = [results.task(source, point) for source in sources]
    absent = [t.label for t in tasks if not is_complete(t.path)]
    if absent:
        return f"{stage}.plot_{figure.name}{where}: result missing ({', '.join(absent)})"
    loaded = tuple(results.load(source, point) for source in sources)
    if figure.needs is not None:
        reason = figure.needs(loaded[0])
        if reason:
            return f"{stage}.plot_{figure.name}{where}: not drawn ({reason})"
    arguments = loaded if figure.select is None else figure.select(*loaded)
    heading = figure.title or _title(figure.name)
    png = _render(
        figure, arguments, figure.panels, (heading if point is None else point_title(point),)
    )
    if figure.table is not None:
        table = figure.table(*arguments)
    else:
        table = None if point is None else _point_table(summary, stage, results.grid.index(point))
    title = heading if point is None else f"{heading}, at {point_title(point)}"
    return ReportFigure(
        id=_slug(f"{stage}_{figure.name}{'' if point is None else f'_{point.label}'}"),
        title=title,
        section=stage,
        png=png,
        stage=stage,
        keys=tuple(t.key for t in tasks),
        params=results.task(stage, point).params.canonical_json(),
        paper=PAPER_TEXT.get(figure.name, ""),
        table=table,
        caption=figure.caption,
        point=point,
    )


ACROSS_PHI_PANELS = 3
"""Panels of the ``across_phi`` figure: the paper's Fig. 2a shows three phi."""


def sequence_points(grid: Sequence[StatePoint], along: str) -> tuple[list[StatePoint], str]:
    """The points of an ``across_sigma`` (``along = "sigma"``: every sigma at the largest
    phi) or ``across_phi`` figure (the phi rows at the largest sigma that every phi row
    holds, else the largest sigma), in order, and the fixed coordinate as text.

    Across phi, a grid of more than :data:`ACROSS_PHI_PANELS` phi rows gives three, as
    the paper's Fig. 2a: the lowest, the middle one (the lower of two) and the highest,
    and the text says so.

    >>> grid = [StatePoint(f, s) for f in (0.76, 0.79) for s in (1, 20, 100)][:-1]
    >>> points, fixed = sequence_points(grid, "phi")
    >>> [p.label for p in points], fixed.endswith("= 20")
    (['phi0.76_sigma20', 'phi0.79_sigma20'], True)
    >>> grid = [StatePoint(f, 10) for f in (0.76, 0.77, 0.78, 0.79)]
    >>> points, fixed = sequence_points(grid, "phi")
    >>> [p.phi for p in points]
    [0.76, 0.77, 0.79]
    >>> print(fixed.split("; ")[1])
    3 of the 4 $\\phi$ rows: the lowest, the middle and the highest
    """
    if along == "sigma":
        phi = max(p.phi for p in grid)
        points = sorted((p for p in grid if p.phi == phi), key=lambda p: p.sigma)
        return points, f"$\\phi$ = {phi:g} (the grid's largest)"
    rows = {p.phi for p in grid}
    shared = [s for s in {p.sigma for p in grid} if {p.phi for p in grid if p.sigma == s} == rows]
    sigma = max(shared) if shared else max(p.sigma for p in grid)
    points = sorted((p for p in grid if p.sigma == sigma), key=lambda p: p.phi)
    fixed = f"$\\sigma/\\sigma_0$ = {sigma:g}"
    if len(points) > ACROSS_PHI_PANELS:
        n = len(points)
        points = [points[0], points[(n - 1) // 2], points[-1]]
        fixed += f"; 3 of the {n} $\\phi$ rows: the lowest, the middle and the highest"
    return points, fixed


SEQUENCE_PANEL = (3.6, 3.4)
"""Size of one panel of an across-sigma or across-phi figure [in]."""

SEQUENCE_COLUMNS = 4
"""Most panels in a row of an across-sigma or across-phi figure: a workstation study's
seven stresses wrap onto two rows (one row of seven was 5160 px wide)."""


def sequence_layout(n_panels: int) -> tuple[int, int]:
    """(rows, columns) of an across-sigma or across-phi figure of ``n_panels`` panels:
    one row up to :data:`SEQUENCE_COLUMNS`, else the fewest rows of at most that many.

    >>> [sequence_layout(n) for n in (2, 4, 5, 7, 9)]
    [(1, 2), (1, 4), (2, 3), (2, 4), (3, 3)]
    """
    rows = math.ceil(n_panels / SEQUENCE_COLUMNS)
    return rows, math.ceil(n_panels / rows)


def _sequence_figure(results: StudyResults, stage: str, figure: Figure) -> ReportFigure | str:
    """A multi-panel plot across sigma at the largest phi, or across phi at one sigma."""
    along = "sigma" if figure.across_sigma else "phi"
    points, fixed = sequence_points(results.grid, along)
    tasks = [results.task(stage, p) for p in points]
    absent = [t.label for t in tasks if not is_complete(t.path)]
    if absent:
        return f"{stage}.plot_{figure.name}_across_{along}: result missing ({', '.join(absent)})"
    loaded = [results.load(stage, p) for p in points]
    rows, cols = sequence_layout(len(loaded))
    width, height = SEQUENCE_PANEL[0] * cols + 0.6, SEQUENCE_PANEL[1] * rows

    def draw(fig: Any) -> None:
        grid = fig.subplots(rows, cols, squeeze=False).ravel()
        for ax in grid[len(loaded) :]:
            ax.set_visible(False)
        figure.plot(loaded, axes=list(grid[: len(loaded)]))
        _label_panels(fig, [point_title(p) for p in points])

    png = render_png(draw, (width, height), dpi=min(DPI, GRID_MAX_PX / width))
    keys = tuple(t.key for t in tasks)
    table = Table(
        ("panel", "phi", "sigma", "result key"),
        tuple((i + 1, p.phi, p.sigma, k) for i, (p, k) in enumerate(zip(points, keys))),
    )
    varied = (
        r"$\sigma/\sigma_0$ = " + ", ".join(f"{p.sigma:g}" for p in points)
        if along == "sigma"
        else r"$\phi$ = " + ", ".join(f"{p.phi:g}" for p in points)
    )
    fixed_id = f"phi{points[0].phi:g}" if along == "sigma" else f"sigma{points[0].sigma:g}"
    return ReportFigure(
        id=_slug(f"{stage}_{figure.name}_{fixed_id}"),
        title=f"{figure.title or _title(figure.name)}, at {fixed}, {varied}",
        caption=figure.caption
        or "One colour scale for all panels, centred on $g_2$ = 1 (red: more vertex pairs "
        "than an ideal gas, blue: fewer); the clustering peak at $h$ = 0 saturates it. "
        + FORCE_UNIT_NOTE,
        section=stage,
        png=png,
        stage=stage,
        keys=keys,
        params=tasks[0].params.canonical_json(),
        paper="Paper (Fig. 2a): g2 maps at several (phi, sigma); the lobes rotate and the "
        "anisotropy grows as sigma and phi increase."
        if stage == "correlate"
        else "",
        table=table,
    )


GRID_PANEL = (2.7, 2.3)
"""Size of one panel of an every-point figure [in]."""

GRID_MAX_PX = 2000
"""Widest every-point figure [px]: a wide grid is drawn at a lower dpi (7 columns of sigma:
about 100 dpi, still 285 dpi printed at a page's width of 7 in), so that 28 noisy g2 maps
stay near 400 kB."""


def _grid_figure(results: StudyResults, stage: str, figure: Figure) -> ReportFigure | str:
    """Small multiples: ``figure`` at every grid point, rows phi (ascending), columns sigma."""
    phis = sorted({p.phi for p in results.grid})
    sigmas = sorted({p.sigma for p in results.grid})
    points = sorted(results.grid, key=lambda p: (p.phi, p.sigma))
    tasks = [results.task(stage, p) for p in points]
    absent = [t.label for t in tasks if not is_complete(t.path)]
    if absent:
        return f"{stage}.plot_{figure.name}: result missing ({', '.join(absent)})"
    loaded = [results.load(stage, p) for p in points]
    cells = {(phis.index(p.phi), sigmas.index(p.sigma)) for p in points}
    width = GRID_PANEL[0] * len(sigmas) + 0.8
    height = GRID_PANEL[1] * len(phis) + 0.4

    def draw(fig: Any) -> None:
        grid = fig.subplots(len(phis), len(sigmas), squeeze=False)
        for (i, j), ax in np.ndenumerate(grid):
            ax.set_visible((i, j) in cells)
        figure.plot(loaded, axes=[ax for ax in grid.ravel() if ax.get_visible()])
        _label_panels(fig, [point_title(p) for p in points])

    png = render_png(draw, (width, height), dpi=min(DPI, GRID_MAX_PX / width))
    keys = tuple(t.key for t in tasks)
    return ReportFigure(
        id=_slug(f"{stage}_{figure.name}_every_point"),
        title=f"{figure.title or _title(figure.name)}, at every state point "
        r"(rows: $\phi$, columns: $\sigma/\sigma_0$)",
        section=stage,
        png=png,
        stage=stage,
        keys=keys,
        params=tasks[0].params.canonical_json(),
        paper=PAPER_TEXT.get(figure.name, PAPER_TEXT.get(figure.name.removesuffix("s"), "")),
        table=Table(
            ("panel", "phi", "sigma", "result key"),
            tuple((i + 1, p.phi, p.sigma, k) for i, (p, k) in enumerate(zip(points, keys))),
        ),
        caption=figure.caption,
    )


def state_table(summary: StudySummary, column: str) -> Table:
    """phi, sigma, value, error and the paper's value (where it gives one) of a column."""
    values, errors = summary.column(column)
    rows = []
    for k in range(summary.n_points):
        ref = paper_value(column, float(summary.phi[k]), float(summary.sigma[k]))
        rows.append(
            (summary.phi[k], summary.sigma[k], values[k], errors[k], "" if ref is None else ref)
        )
    return Table(("phi", "sigma", column, "error", "paper"), tuple(rows))


def finite(values: np.ndarray) -> bool:
    """True if any entry is finite."""
    return bool(np.any(np.isfinite(np.asarray(values, dtype=float))))
