"""The declared table of each stage's figures: :data:`FIGURES`, of :class:`Figure` entries.

Stage figures are declared, not found: :data:`FIGURES` maps a stage of
:data:`forcespace.study.pipeline.PIPELINE` to its :class:`Figure` entries, each a plot
function of :mod:`forcespace.plots` and what it draws (which results, which part of
them); :data:`HEADINGS` names each figure on the page.
:func:`forcespace.report.figures.stage_figures` draws them.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from types import MappingProxyType
from typing import Any

from forcespace.paper import SIGMA_BOX
from forcespace.plots import correlation as _correlation
from forcespace.plots import freeenergy as _freeenergy
from forcespace.plots import montecarlo as _montecarlo
from forcespace.plots import potential as _potential
from forcespace.plots import rheology as _rheology
from forcespace.plots import suspension as _suspension
from forcespace.plots import tiling as _tiling
from forcespace.report.elements import Table

__all__ = [
    "FIGURES",
    "FORCE_UNIT_NOTE",
    "HEADINGS",
    "TABLE_STAGE",
    "Figure",
    "force_unit_note",
]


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


TABLE_STAGE: dict[str, str] = {"simulate": "summarize", "potential": "correlate"}
"""Stage whose summary columns are tabled beside a stage's figures (default: itself)."""
