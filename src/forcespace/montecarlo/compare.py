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


# ----------------------------------------------------------------- chi2 on coarse bins


@dataclasses.dataclass(frozen=True)
class ComparisonBins:
    """The bins on which a sampled g2 is tested against the data (METHODS.md 11.2).

    The data's Cartesian bins merged ``rebin`` x ``rebin``, kept where the centre lies
    in r_min <= |h| <= r_max, in the upper half-plane (g2(h) = g2(-h) holds exactly
    for ordered pairs, so each unordered pair of bins is tested once) and where the
    data hold at least ``min_counts`` ordered pairs. ``index`` (n_bins,) are the flat
    indices of the kept coarse bins, ``area`` the coarse bin area [force scale^2].
    """

    rebin: int
    n_coarse: int  # coarse bins per axis
    index: np.ndarray
    area: float
    r_min: float
    r_max: float


def _coarse(values: np.ndarray, rebin: int) -> np.ndarray:
    """Sum the last two axes (n, n) over rebin x rebin blocks -> (n/rebin, n/rebin)."""
    n = values.shape[-1]
    m = n // rebin
    shape = (*values.shape[:-2], m, rebin, m, rebin)
    return values[..., : m * rebin, : m * rebin].reshape(shape).sum(axis=(-3, -1))


def comparison_bins(
    target: Any, rebin: int = 2, r_min: float = 0.5, r_max: float = 10.0, min_counts: int = 20
) -> ComparisonBins:
    """The :class:`ComparisonBins` of a target PairCorrelation (needs ``counts``)."""
    edges = np.asarray(target.x_edges, dtype=float)
    counts = np.asarray(target.counts)
    if rebin < 1 or counts.shape[0] // rebin < 2:
        raise DataFormatError(f"rebin={rebin} leaves fewer than 2 comparison bins per axis")
    width = float(edges[1] - edges[0]) * rebin
    m = counts.shape[0] // rebin
    centres = edges[0] + width * (np.arange(m) + 0.5)
    hx, hy = np.meshgrid(centres, centres, indexing="ij")
    r = np.hypot(hx, hy)
    keep = (r >= r_min) & (r <= r_max) & (hy > 0) & (_coarse(counts, rebin) >= min_counts)
    if not keep.any():
        raise DataFormatError(f"no comparison bins with data in {r_min} <= |h| <= {r_max}")
    return ComparisonBins(
        int(rebin), int(m), np.flatnonzero(keep.ravel()), width * width, float(r_min), float(r_max)
    )


def data_g2_on_bins(target: Any, bins: ComparisonBins) -> tuple[np.ndarray, np.ndarray]:
    """(g2, error) of the data on the comparison bins (n_bins,).

    The fine bins merged are of equal area, so the coarse g2 is their mean; its error
    combines the fine bins' frame-to-frame standard errors (the large-sample value of
    a frame bootstrap) as independent.
    """
    q = bins.rebin
    g = _coarse(np.asarray(target.g2, dtype=float), q) / q**2
    err = np.sqrt(_coarse(np.asarray(target.g2_err, dtype=float) ** 2, q)) / q**2
    return g.ravel()[bins.index], err.ravel()[bins.index]


def frame_g2_on_bins(
    frame_counts: np.ndarray, n_v: np.ndarray, area: np.ndarray, bins: ComparisonBins
) -> np.ndarray:
    """Per-frame g2 (F, n_bins) from fine ordered-pair counts (F, nx, nx) of each frame.

    g2_f = counts_f A_f / (N_f (N_f - 1) |bin|) (seed Eq. 4 for one frame).
    """
    coarse = _coarse(np.asarray(frame_counts, dtype=float), bins.rebin)
    coarse = coarse.reshape(coarse.shape[0], -1)[:, bins.index]
    n = np.asarray(n_v, dtype=float)
    weight = np.asarray(area, dtype=float) / (n * (n - 1.0) * bins.area)
    return coarse * weight[:, None]


def block_bootstrap_mean(
    series: np.ndarray, n_blocks: int = 10, n_resamples: int = 200, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """Mean over axis 0 of a correlated series (F, ...) and its block-bootstrap error.

    The F frames are cut into ``n_blocks`` consecutive blocks; the blocks (not the
    frames) are resampled with replacement, so correlations shorter than a block are
    kept (Kuensch 1989). With fewer than 2 frames per block the frames are the blocks.
    """
    from forcespace.stats import bootstrap

    x = np.asarray(series, dtype=float)
    n_blocks = int(min(n_blocks, x.shape[0]))
    if n_blocks < 2:
        raise DataFormatError(f"need at least 2 frames for an error, got {x.shape[0]}")
    size = x.shape[0] // n_blocks
    means = x[x.shape[0] - size * n_blocks :].reshape(n_blocks, size, *x.shape[1:]).mean(axis=1)
    _, err = bootstrap(lambda b: b.mean(axis=0), means, n_resamples, np.random.default_rng(seed))
    return x.mean(axis=0), np.asarray(err)


@dataclasses.dataclass(frozen=True)
class G2Chi2:
    """chi2 of a sampled g2 against the data's on the comparison bins.

    ``chi2_per_dof`` = sum z^2 / n_bins with z = (g_MC - g_data)/sqrt(e_MC^2 + e_data^2);
    ``transposed`` and ``mirrored`` are the same statistic against the data with h_x
    and h_y swapped and with h_y -> -h_y (a box-map error would match those better).
    """

    chi2_per_dof: float
    n_bins: int
    transposed: float
    mirrored: float
    g_sampled: np.ndarray
    g_sampled_err: np.ndarray
    g_data: np.ndarray
    g_data_err: np.ndarray


def g2_chi2(
    target: Any, bins: ComparisonBins, g_sampled: np.ndarray, g_sampled_err: np.ndarray
) -> G2Chi2:
    """The :class:`G2Chi2` of a sampled coarse g2 (n_bins,) with errors."""
    g_d, e_d = data_g2_on_bins(target, bins)
    var = g_sampled_err**2 + e_d**2
    ok = var > 0
    if not ok.any():
        raise DataFormatError("chi2: every comparison bin has zero error")

    def stat(g_ref: np.ndarray, e_ref: np.ndarray) -> float:
        v = g_sampled_err**2 + e_ref**2
        good = v > 0
        return float(np.mean((g_sampled[good] - g_ref[good]) ** 2 / v[good]))

    q = bins.rebin
    full_g = _coarse(np.asarray(target.g2, dtype=float), q) / q**2
    full_e = np.sqrt(_coarse(np.asarray(target.g2_err, dtype=float) ** 2, q)) / q**2
    swapped = (full_g.T.ravel()[bins.index], full_e.T.ravel()[bins.index])
    flipped = (full_g[:, ::-1].ravel()[bins.index], full_e[:, ::-1].ravel()[bins.index])
    return G2Chi2(
        chi2_per_dof=stat(g_d, e_d),
        n_bins=int(ok.sum()),
        transposed=stat(*swapped),
        mirrored=stat(*flipped),
        g_sampled=np.asarray(g_sampled, dtype=float),
        g_sampled_err=np.asarray(g_sampled_err, dtype=float),
        g_data=g_d,
        g_data_err=e_d,
    )


def sampled_g2_chi2(
    run: Any, target: Any, bins: ComparisonBins, n_blocks: int = 10, seed: int = 0
) -> tuple[G2Chi2, np.ndarray]:
    """The :class:`G2Chi2` of a Monte Carlo run's saved frames against ``target``.

    The frames (a fixed box: N_v and A of the run) are counted by the stage-3 kernel on
    the target's own bins; the run's error is the block bootstrap over its frames.
    Returns the comparison and the fine counts (F, nx, nx) of every frame.
    """
    from forcespace.correlation.histogram import count_frame, frame_arrays

    frames = run.frames()
    if len(frames) < 2:
        raise DataFormatError("a g2 chi2 needs a run with at least 2 saved frames")
    binning = target.params.binning()
    arrays = [frame_arrays(f, k) for k, f in enumerate(frames)]
    counts = np.stack([count_frame(h, m, binning, 1).counts for h, m in arrays])
    n_v = np.array([h.shape[0] for h, _ in arrays])
    area = np.array([abs(np.linalg.det(m)) for _, m in arrays])
    g_frames = frame_g2_on_bins(counts, n_v, area, bins)
    g_mc, e_mc = block_bootstrap_mean(g_frames, n_blocks, seed=seed)
    return g2_chi2(target, bins, g_mc, e_mc), counts
