"""The g2 of the sampled vertex gas against the target g2 (seed Fig. 2c; METHODS.md 5.5).

The sampled g2 is computed by the stage-3 code exactly as for the data
(:func:`forcespace.correlation.pair_correlation` on the saved MC configurations).
:func:`compare_g2` gives, over the bins with r_min <= |h| <= r_max,

    difference = g_MC - g_target,    z = difference / sqrt(err_MC^2 + err_target^2),
    distance   = sqrt(mean(difference^2)),    chi2_per_bin = mean(z^2),

and the same distance against the target mirrored about the h_x axis,
g_target(h_x, -h_y): a correctly oriented box map (METHODS.md 0.3) gives
``distance < mirrored_distance`` when g2 is anisotropic.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import numpy as np

from forcespace.errors import DataFormatError
from forcespace.results import Provenance, Result


@dataclasses.dataclass(frozen=True)
class G2Comparison(Result):
    """Sampled against target g2 on the common Cartesian bins (see module docstring)."""

    SCHEMA_VERSION: ClassVar[int] = 1

    x_edges: np.ndarray
    y_edges: np.ndarray
    difference: np.ndarray  # (nx, ny) g_MC - g_target (NaN outside the annulus)
    z: np.ndarray  # (nx, ny) difference / combined error
    distance: float  # rms difference over the annulus
    chi2_per_bin: float
    mirrored_distance: float  # rms difference against g_target(h_x, -h_y)
    r_min: float
    r_max: float
    provenance: Provenance = dataclasses.field(default_factory=Provenance)


def sampled_pair_correlation(run: Any, params: Any = None) -> Any:
    """The stage-3 g2 of a :class:`~forcespace.montecarlo.sample.MonteCarloRun`'s saved frames."""
    from forcespace.correlation import g2 as stage3

    frames = run.frames()
    if not frames:
        raise DataFormatError("the Monte Carlo run saved no configurations (n_saved_frames=0)")
    return stage3.pair_correlation(frames, params)


def _symmetrized(pc: Any) -> tuple[np.ndarray, np.ndarray]:
    g = np.asarray(pc.g2, dtype=float)
    err = np.asarray(getattr(pc, "g2_err", np.zeros_like(g)), dtype=float)
    return 0.5 * (g + g[::-1, ::-1]), 0.5 * np.sqrt(err**2 + err[::-1, ::-1] ** 2)


def compare_g2(target: Any, sampled: Any, r_min: float = 0.5, r_max: float = 10.0) -> G2Comparison:
    """Compare two pair correlations on the same bins (both symmetrized in h -> -h)."""
    xe, ye = np.asarray(target.x_edges, float), np.asarray(target.y_edges, float)
    if not (np.allclose(xe, sampled.x_edges) and np.allclose(ye, sampled.y_edges)):
        raise DataFormatError("target and sampled g2 must use the same bin edges")
    g_t, e_t = _symmetrized(target)
    g_s, e_s = _symmetrized(sampled)
    xc, yc = 0.5 * (xe[1:] + xe[:-1]), 0.5 * (ye[1:] + ye[:-1])
    r = np.hypot(*np.meshgrid(xc, yc, indexing="ij"))
    mask = (r >= r_min) & (r <= r_max)
    if not mask.any():
        raise DataFormatError(f"no bins with {r_min} <= |h| <= {r_max}")
    diff = np.where(mask, g_s - g_t, np.nan)
    err = np.sqrt(e_t**2 + e_s**2)
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.where(mask & (err > 0), diff / err, np.nan)
    mirrored = g_s - g_t[:, ::-1]
    return G2Comparison(
        x_edges=xe,
        y_edges=ye,
        difference=diff,
        z=z,
        distance=float(np.sqrt(np.nanmean(diff[mask] ** 2))),
        chi2_per_bin=float(np.nanmean(z[mask] ** 2)) if np.isfinite(z[mask]).any() else np.nan,
        mirrored_distance=float(np.sqrt(np.mean(mirrored[mask] ** 2))),
        r_min=float(r_min),
        r_max=float(r_max),
        provenance=Provenance.make("g2_comparison"),
    )
