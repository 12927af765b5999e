"""Effective pair potential from the force-space pair correlation (seed Eq. 5; METHODS.md 5.1).

    V2(h) = -ln[g2(h) / g2bar(|h|)],
    V(h)  = F_c(|h|) [V2(h) + exp((h_HC/|h|)^2) - 1],  F_c = 1/(1 + exp(3(|h| - h_CO))),

with h_HC = 0.02 and h_CO = 10 (seed SI). The regularization (decision 9) is, in
order:

1. symmetrize g2(h) <- [g2(h) + g2(-h)]/2 (exact for ordered pairs; needs edges
   symmetric about 0) and add the counts of h and -h;
2. optionally smooth g2 with a Gaussian kernel of ``smoothing_bins`` bins;
3. g2bar(r) is the mean of g2 over the Cartesian bins whose centres lie in the
   annulus [k dr, (k+1) dr) (dr = ``radial_bin_width``, default one bin): the radial
   mean of the same histogram;
4. V2 = -ln(g2/g2bar); in bins with fewer than ``min_counts`` (symmetrized) pairs
   V2 is clipped to [-v2_clip, v2_clip], and empty bins get +v2_clip;
5. renormalize V2 <- V2 + ln <exp(-V2)>_annulus, so that the annular mean of
   exp(-V2) is exactly 1 (then B2 of V2 alone vanishes, METHODS.md 5.2).

The table nodes are the bin centres (extended by zeros beyond the histogram, where
the anisotropy is taken to vanish), so T = F_c V2 at the nodes; the hard core is
added analytically by the kernel (:mod:`forcespace.potential.table`).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from forcespace import paper
from forcespace.errors import DataFormatError
from forcespace.params import Params, require_positive, require_range
from forcespace.potential.model import EffectivePotential, cutoff_radius, tabulate
from forcespace.results import Provenance

__all__ = ["EffectivePotential", "PotentialParams", "effective_potential", "regularized_v2"]


@dataclasses.dataclass(frozen=True)
class PotentialParams(Params):
    """Parameters of the g2 -> V inversion (METHODS.md 5.1, decision 9)."""

    STAGE = "potential"

    h_hc: float = paper.H_HC  # hard-core scale [force units of the heights]
    h_co: float = paper.H_CO  # Fermi cut-off centre [force units]
    fermi_steepness: float = (
        paper.FERMI_STEEPNESS
    )  # k in F_c = 1/(1 + exp(k (|h| - h_CO))) [1/force units]
    fermi_tolerance: float = 1e-4  # V is cut to 0 where F_c < this (cutoff = h_CO + tail)
    hard_core: bool = True  # add the analytic hard core V_HC
    smoothing_bins: float = 1.0  # Gaussian smoothing width of g2 [bins]; 0 = none
    radial_bin_width: float = 0.0  # annulus width for g2bar [force units]; 0 = one bin
    min_counts: int = 20  # bins with fewer symmetrized pair counts are "low-count"
    v2_clip: float = 5.0  # |V2| clip in low-count bins [dimensionless, beta = 1]

    def validate(self) -> None:
        require_positive("h_hc", self.h_hc)
        require_positive("h_co", self.h_co)
        require_positive("fermi_steepness", self.fermi_steepness)
        require_range("fermi_tolerance", self.fermi_tolerance, 0.0, 0.5, lo_open=True)
        require_range("smoothing_bins", self.smoothing_bins, 0.0, None)
        require_range("radial_bin_width", self.radial_bin_width, 0.0, None)
        require_range("min_counts", self.min_counts, 0, None)
        require_positive("v2_clip", self.v2_clip)

    @property
    def cutoff(self) -> float:
        """r_c = h_CO + ln(1/tol - 1)/k: beyond it V = 0 [force units]."""
        return cutoff_radius(self.h_co, self.fermi_steepness, self.fermi_tolerance)


def _uniform_spacing(edges: np.ndarray, name: str) -> float:
    edges = np.asarray(edges, dtype=float)
    if edges.ndim != 1 or edges.size < 3:
        raise DataFormatError(f"pair correlation {name} must have at least 3 edges")
    widths = np.diff(edges)
    step = float(widths.mean())
    if step <= 0 or np.max(np.abs(widths - step)) > 1e-6 * step:
        raise DataFormatError(f"pair correlation {name} must be uniformly spaced")
    if abs(edges[0] + edges[-1]) > 1e-6 * step:
        raise DataFormatError(f"pair correlation {name} must be symmetric about 0")
    return step


def annulus_index(x_edges: np.ndarray, y_edges: np.ndarray, width: float) -> np.ndarray:
    """Annulus k = floor(|h_centre|/width) of every bin (nx, ny) int."""
    xc = 0.5 * (x_edges[1:] + x_edges[:-1])
    yc = 0.5 * (y_edges[1:] + y_edges[:-1])
    r = np.hypot(*np.meshgrid(xc, yc, indexing="ij"))
    return np.floor(r / width).astype(np.int64)


def annular_mean(values: np.ndarray, index: np.ndarray) -> np.ndarray:
    """The mean of ``values`` over each bin's annulus, broadcast back to (nx, ny)."""
    sums = np.bincount(index.ravel(), weights=values.ravel())
    n = np.bincount(index.ravel())
    return (sums / np.maximum(n, 1))[index]


def regularized_v2(
    x_edges: np.ndarray,
    y_edges: np.ndarray,
    g2: np.ndarray,
    counts: np.ndarray,
    params: PotentialParams,
) -> tuple[np.ndarray, np.ndarray]:
    """Steps 1-5 of the module docstring: (V2, symmetrized g2), both (nx, ny)."""
    from scipy.ndimage import gaussian_filter

    dx = _uniform_spacing(x_edges, "x_edges")
    dy = _uniform_spacing(y_edges, "y_edges")
    g2 = np.asarray(g2, dtype=float)
    counts = np.asarray(counts)
    shape = (len(x_edges) - 1, len(y_edges) - 1)
    if g2.shape != shape or counts.shape != shape:
        raise DataFormatError(f"pair correlation g2 and counts must have shape {shape}")
    g_sym = 0.5 * (g2 + g2[::-1, ::-1])
    n_sym = counts + counts[::-1, ::-1]
    g = g_sym
    if params.smoothing_bins > 0:
        g = gaussian_filter(g_sym, params.smoothing_bins, mode="nearest")
    index = annulus_index(x_edges, y_edges, params.radial_bin_width or min(dx, dy))
    gbar = annular_mean(g, index)
    with np.errstate(divide="ignore", invalid="ignore"):
        v2 = -np.log(g / gbar)
    v2 = np.where(np.isfinite(v2), v2, params.v2_clip)
    v2 = np.where(gbar > 0, v2, 0.0)
    low = n_sym < params.min_counts
    v2 = np.where(low, np.clip(v2, -params.v2_clip, params.v2_clip), v2)
    v2 = v2 + np.log(annular_mean(np.exp(-v2), index))
    return v2, g_sym


def potential_from_v2(
    x_edges: np.ndarray,
    y_edges: np.ndarray,
    v2: np.ndarray,
    params: PotentialParams,
    **fields: Any,
) -> EffectivePotential:
    """Tabulate V = F_c (V2 + V_HC) with nodes at the bin centres (zero V2 outside)."""
    dx = _uniform_spacing(x_edges, "x_edges")
    dy = _uniform_spacing(y_edges, "y_edges")
    if abs(dx - dy) > 1e-9 * dx:
        raise DataFormatError("pair correlation bins must be square (equal x and y widths)")
    xc = 0.5 * (x_edges[1:] + x_edges[:-1])
    yc = 0.5 * (y_edges[1:] + y_edges[:-1])
    origin = float(xc[0])

    def smooth(hx: np.ndarray, hy: np.ndarray) -> np.ndarray:
        ix = np.rint((hx - xc[0]) / dx).astype(np.int64)
        iy = np.rint((hy - yc[0]) / dy).astype(np.int64)
        inside = (ix >= 0) & (ix < len(xc)) & (iy >= 0) & (iy < len(yc))
        out = np.zeros(hx.shape)
        out[inside] = v2[ix[inside], iy[inside]]
        return out

    return tabulate(
        smooth,
        params.cutoff,
        dx,
        h_co=params.h_co,
        steepness=params.fermi_steepness,
        h_hc=params.h_hc,
        hard_core=params.hard_core,
        origin=origin,
        x_edges=np.asarray(x_edges, dtype=float),
        y_edges=np.asarray(y_edges, dtype=float),
        v2=v2,
        params=params,
        **fields,
    )


def effective_potential(
    pair_correlation: Any, params: PotentialParams | None = None
) -> EffectivePotential:
    """The seed's effective potential (Eq. 5 + SI hard core and Fermi cut-off) from g2.

    ``pair_correlation`` is a :class:`forcespace.correlation.PairCorrelation` (or any
    object with ``x_edges``, ``y_edges``, ``g2`` and ``counts``); see the module
    docstring for the regularization.

    >>> import numpy as np
    >>> from types import SimpleNamespace
    >>> edges = np.linspace(-12.0, 12.0, 121)
    >>> pc = SimpleNamespace(x_edges=edges, y_edges=edges, g2=np.ones((120, 120)),
    ...                      counts=np.full((120, 120), 1000))
    >>> v = effective_potential(pc)
    >>> round(float(v.evaluate([3.0, 1.0])), 4)  # ideal-gas g2: only the hard core
    0.0
    """
    params = PotentialParams() if params is None else params
    x_edges = np.asarray(pair_correlation.x_edges, dtype=float)
    y_edges = np.asarray(pair_correlation.y_edges, dtype=float)
    v2, g_sym = regularized_v2(
        x_edges, y_edges, pair_correlation.g2, pair_correlation.counts, params
    )
    upstream = ()
    prov = getattr(pair_correlation, "provenance", None)
    if prov is not None and getattr(prov, "params", None):
        upstream = (str(prov.stage) + ":" + str(prov.created),)
    return potential_from_v2(
        x_edges,
        y_edges,
        v2,
        params,
        kind="data",
        target_g2=g_sym,
        provenance=Provenance.make("potential", params, upstream),
    )
