"""The tabulated effective pair potential of the vertex gas (METHODS.md 5.1).

:class:`EffectivePotential` holds the regular Cartesian table T of the smooth part
and the parameters of the analytic short-range part; see
:mod:`forcespace.potential.table` for the evaluated formula

    V(h) = T(h) + c_HC [exp(h_HC^2/|h|^2) - 1]   (|h| < r_c),   V = 0 beyond r_c.

:func:`tabulate` builds one from any smooth function V_s(hx, hy) of node coordinates,
so that V = F_c (V_s + V_HC) with the seed's Fermi cut-off
F_c(r) = 1/(1 + exp(k (r - h_CO))), k = 3 (seed SI), or without a Fermi factor.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np

from forcespace import paper
from forcespace.errors import ParameterError
from forcespace.params import Params
from forcespace.potential.table import TableArgs, evaluate_many, gradient_many
from forcespace.results import Provenance, Result


def fermi_cutoff(
    r: np.ndarray, h_co: float, steepness: float = paper.FERMI_STEEPNESS
) -> np.ndarray:
    """F_c(r) = 1/(1 + exp(k (r - h_CO))) (seed SI), evaluated without overflow."""
    z = np.clip(steepness * (np.asarray(r, dtype=float) - h_co), -700.0, 700.0)
    return 1.0 / (1.0 + np.exp(z))


def cutoff_radius(
    h_co: float, steepness: float = paper.FERMI_STEEPNESS, tolerance: float = 1e-4
) -> float:
    """The radius where F_c falls to ``tolerance``: h_CO + ln(1/tol - 1)/k [force units]."""
    return h_co + math.log(1.0 / tolerance - 1.0) / steepness


def hard_core_energy(r: np.ndarray, h_hc: float) -> np.ndarray:
    """V_HC(r) = exp((h_HC/r)^2) - 1 (seed SI); +inf at r = 0."""
    r = np.asarray(r, dtype=float)
    with np.errstate(divide="ignore", over="ignore"):
        return np.expm1(np.where(r > 0, (h_hc / np.where(r > 0, r, 1.0)) ** 2, np.inf))


@dataclasses.dataclass(frozen=True)
class EffectivePotential(Result):
    """An anisotropic pair potential V(h) between tiling vertices, tabulated.

    Fields (force-space lengths in the units of the heights):

    * ``x0, y0`` the first table node; ``spacing_x, spacing_y`` the node spacing;
      ``table`` (nx, ny) the smooth part T at the nodes (nodes x0 + i spacing_x).
    * ``cutoff`` r_c: V = 0 for |h| >= r_c (h_CO plus the Fermi tail).
    * ``h_hc``, ``hc_amplitude``: the analytic hard core c_HC (exp((h_HC/|h|)^2) - 1).
    * ``disk_diameter``: an optional hard disk (V = inf inside), 0 for none.
    * ``h_co``: the Fermi cut-off centre (NaN when no Fermi factor was applied).
    * ``kind``: "data" (from g2), "ibi" (refined), "zero", "hard_core", "gaussian",
      "hard_disk" or "custom".
    * ``v2`` (nbx, nby): the regularized V2 on the g2 histogram bins with edges
      ``x_edges``, ``y_edges``; ``target_g2``: the symmetrized g2 it came from (both
      empty for analytic potentials).
    """

    SCHEMA_VERSION: ClassVar[int] = 1

    x0: float
    y0: float
    spacing_x: float
    spacing_y: float
    table: np.ndarray
    cutoff: float
    h_hc: float = paper.H_HC
    hc_amplitude: float = 0.0
    disk_diameter: float = 0.0
    h_co: float = math.nan
    kind: str = "custom"
    x_edges: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    y_edges: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    v2: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 0)))
    target_g2: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 0)))
    params: Params | None = None
    provenance: Provenance = dataclasses.field(default_factory=Provenance)

    def __post_init__(self) -> None:
        table = np.ascontiguousarray(self.table, dtype=np.float64)
        object.__setattr__(self, "table", table)
        super().__post_init__()
        nx, ny = self.table.shape
        if nx < 2 or ny < 2:
            raise ParameterError("table must have at least 2 x 2 nodes")
        # the table must cover |h| < cutoff with a node to spare on each side
        lo_x, lo_y = self.x0, self.y0
        hi_x = self.x0 + (nx - 1) * self.spacing_x
        hi_y = self.y0 + (ny - 1) * self.spacing_y
        rc = self.cutoff
        if rc > 0 and (lo_x > -rc or lo_y > -rc or hi_x <= rc or hi_y <= rc):
            raise ParameterError(f"table does not cover the cut-off disk of radius {rc}")

    def kernel_args(self) -> TableArgs:
        """The table as the njit kernels ``pair_energy(dx, dy, args)`` read it."""
        return TableArgs(
            float(self.x0),
            float(self.y0),
            1.0 / self.spacing_x,
            1.0 / self.spacing_y,
            self.table,
            float(self.cutoff) ** 2,
            float(self.h_hc) ** 2,
            float(self.hc_amplitude),
            float(self.disk_diameter) ** 2,
        )

    def evaluate(self, dh: np.ndarray) -> np.ndarray:
        """V(dh) for separations ``dh`` (..., 2) -> (...)."""
        dh = np.asarray(dh, dtype=np.float64)
        flat = np.ascontiguousarray(dh.reshape(-1, 2))
        return evaluate_many(flat, self.kernel_args()).reshape(dh.shape[:-1])

    def gradient(self, dh: np.ndarray) -> np.ndarray:
        """dV/dh for separations ``dh`` (..., 2) -> (..., 2)."""
        dh = np.asarray(dh, dtype=np.float64)
        flat = np.ascontiguousarray(dh.reshape(-1, 2))
        return gradient_many(flat, self.kernel_args()).reshape(dh.shape)


def node_grid(spacing: float, cutoff: float, origin: float = 0.0) -> np.ndarray:
    """Nodes origin + k spacing covering [-cutoff - spacing, cutoff + spacing]."""
    k_lo = math.floor((-cutoff - spacing - origin) / spacing) - 1
    k_hi = math.ceil((cutoff + spacing - origin) / spacing) + 1
    return origin + spacing * np.arange(k_lo, k_hi + 1)


def tabulate(
    smooth: Callable[[np.ndarray, np.ndarray], np.ndarray],
    cutoff: float,
    spacing: float,
    *,
    h_co: float = math.nan,
    steepness: float = paper.FERMI_STEEPNESS,
    h_hc: float = paper.H_HC,
    hard_core: bool = False,
    disk_diameter: float = 0.0,
    origin: float = 0.0,
    kind: str = "custom",
    **fields: Any,
) -> EffectivePotential:
    """Tabulate V = F_c (V_s + V_HC) (or V_s + V_HC without a Fermi factor).

    ``smooth(hx, hy)`` gives V_s on node arrays; ``h_co`` (finite) switches the Fermi
    factor on; ``hard_core`` adds V_HC with scale ``h_hc`` analytically. Nodes lie on
    ``origin + k spacing`` in both directions.
    """
    if cutoff < 0 or spacing <= 0:
        raise ParameterError(f"cutoff={cutoff} must be >= 0 and spacing={spacing} > 0")
    nodes = node_grid(spacing, max(cutoff, spacing), origin)
    hx, hy = np.meshgrid(nodes, nodes, indexing="ij")
    r = np.hypot(hx, hy)
    values = np.asarray(smooth(hx, hy), dtype=float)
    if math.isfinite(h_co):
        fc = fermi_cutoff(r, h_co, steepness)
        values = fc * values
        if hard_core:
            # T = F_c V_HC - V_HC where (F_c - 1) is not negligible; 0 near the origin
            far = r > 0.5 * h_co
            hc = np.zeros_like(r)
            hc[far] = (fc[far] - 1.0) * hard_core_energy(r[far], h_hc)
            values = values + hc
    values = np.where(r < cutoff + 2 * spacing, values, 0.0)
    return EffectivePotential(
        x0=float(nodes[0]),
        y0=float(nodes[0]),
        spacing_x=float(spacing),
        spacing_y=float(spacing),
        table=values,
        cutoff=float(cutoff),
        h_hc=float(h_hc),
        hc_amplitude=1.0 if hard_core else 0.0,
        disk_diameter=float(disk_diameter),
        h_co=float(h_co),
        kind=kind,
        **fields,
    )
