"""Lobe angles theta_1, theta_2 of the four-lobed ("butterfly") g2 pattern.

Definition used by forcespace (the seed SI defines the angles only in a figure,
"Rotation of Pair Correlation Patterns"; its lobes are the regions where g2 > 1):

1. Angular profile. For ordered pairs g2(h) = g2(-h), so directions are folded to
   theta = atan2(h_y, h_x) mod pi in [0, pi). On the annulus r_in <= |h| < r_out
   (intermediate force scales, away from the clustering peak at |h| < ~0.1 and
   from the noisy far field) the frame-averaged profile is
   G(theta_k) = < c_k A / (N_v (N_v - 1) dtheta (r_out^2 - r_in^2)) >_frames, the
   mean of g2 over the two opposite sectors of bin k.
2. Smoothing. G is least-squares fitted by a Fourier series in 2 theta with
   harmonics m = 1..M (full-circle modes 2, 4, ..., 2M; M = 4 by default), using
   the exact bin averages of each basis function.
3. Angles. The lobes are the local maxima of the smoothed profile on [0, pi).
   theta_1 < theta_2 are the positions of the two highest maxima, in degrees,
   measured counter-clockwise from the +h_x axis (flow direction). Each lobe is a
   pair of opposite lobes (theta and theta + 180 deg) of the 2D map, so the two
   angles describe all four. If the profile has a single maximum, theta_2 = NaN.
4. Errors. Frames are resampled with replacement (bootstrap, ``n_bootstrap``
   resamples from the given seed); for each resample the angles are recomputed and
   matched to the nearest full-sample angle modulo 180 deg; the error is the RMS
   of those deviations.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from forcespace.correlation.normalize import frame_average
from forcespace.results import Result

__all__ = ["LobeAngles", "lobe_angles", "profile_maxima"]

_GRID = 3600


@dataclasses.dataclass(frozen=True)
class LobeAngles(Result):
    """The two lobe directions of g2 with bootstrap errors (definition: module docstring)."""

    theta_1: float  # [deg] in [0, 180)
    theta_2: float  # [deg] in (theta_1, 180), NaN if there is one lobe only
    theta_1_err: float  # [deg]
    theta_2_err: float  # [deg]
    theta_edges: np.ndarray  # (n_theta + 1,) [rad] on [0, pi]
    profile: np.ndarray  # (n_theta,) angular mean of g2 on the annulus
    profile_err: np.ndarray  # (n_theta,)
    smooth_coefficients: np.ndarray  # (2 M + 1,) constant, then (cos 2m, sin 2m) pairs
    r_in: float  # [force scale]
    r_out: float  # [force scale]
    harmonics: int  # M
    n_bootstrap: int

    SCHEMA_VERSION = 1

    def smooth_profile(self, theta: np.ndarray) -> np.ndarray:
        """The Fourier-smoothed profile at angles ``theta`` [rad]."""
        return _evaluate(self.smooth_coefficients, np.asarray(theta, dtype=float))


def _evaluate(coef: np.ndarray, theta: np.ndarray) -> np.ndarray:
    out = np.full(theta.shape, coef[0])
    for m in range(1, (coef.size - 1) // 2 + 1):
        out += coef[2 * m - 1] * np.cos(2 * m * theta) + coef[2 * m] * np.sin(2 * m * theta)
    return out


def _design(edges: np.ndarray, harmonics: int) -> np.ndarray:
    """Bin averages of 1, cos(2 m t), sin(2 m t) over each bin [edges_k, edges_k+1)."""
    lo, hi = edges[:-1], edges[1:]
    width = hi - lo
    cols = [np.ones_like(lo)]
    for m in range(1, harmonics + 1):
        k = 2.0 * m
        cols.append((np.sin(k * hi) - np.sin(k * lo)) / (k * width))
        cols.append((np.cos(k * lo) - np.cos(k * hi)) / (k * width))
    return np.column_stack(cols)


def _smooth(profile: np.ndarray, edges: np.ndarray, harmonics: int) -> np.ndarray:
    coef, *_ = np.linalg.lstsq(_design(edges, harmonics), profile, rcond=None)
    return coef


def profile_maxima(coef: np.ndarray) -> np.ndarray:
    """Positions [deg] of the two highest local maxima of a smoothed profile, sorted.

    The profile is evaluated on a grid of 0.05 deg (periodic in 180 deg) and each
    maximum refined by a parabola through its three grid points. Returns a (2,)
    array, the second entry NaN when there is a single maximum.

    >>> c = np.array([1.0, 0.1, 0.0, 0.3, 0.0])  # 1 + 0.1 cos(2 t) + 0.3 cos(4 t)
    >>> profile_maxima(c).round(3).tolist()
    [0.0, 90.0]
    """
    grid = np.arange(_GRID) * (np.pi / _GRID)
    values = _evaluate(coef, grid)
    left, right = np.roll(values, 1), np.roll(values, -1)
    idx = np.nonzero((values > left) & (values >= right))[0]
    if idx.size == 0:
        return np.array([np.nan, np.nan])
    order = idx[np.argsort(values[idx])[::-1]][:2]
    step = 180.0 / _GRID
    angles = []
    for k in order:
        y0, y1, y2 = values[k - 1], values[k], values[(k + 1) % _GRID]
        denom = y0 - 2 * y1 + y2
        shift = 0.5 * (y0 - y2) / denom if denom != 0 else 0.0
        angles.append(((k + shift) * step) % 180.0)
    angles.sort()
    if len(angles) == 1:
        angles.append(np.nan)
    return np.array(angles)


def _circular_dev(x: np.ndarray, ref: float) -> np.ndarray:
    return (x - ref + 90.0) % 180.0 - 90.0


def lobe_angles(
    angular_counts: np.ndarray,
    weights: np.ndarray,
    theta_edges: np.ndarray,
    r_in: float,
    r_out: float,
    harmonics: int,
    n_bootstrap: int,
    seed: int,
) -> LobeAngles:
    """Lobe angles from per-frame folded angular counts (definition: module docstring).

    ``angular_counts`` (F, n_theta) int ordered-pair counts on the annulus,
    ``weights`` (F,) the per-frame A/(N_v(N_v-1)), ``theta_edges`` (n_theta+1,) [rad].
    """
    counts = np.asarray(angular_counts)
    weights = np.asarray(weights, dtype=float)
    measure = np.diff(theta_edges) * (r_out * r_out - r_in * r_in)
    profile, err = frame_average(counts, weights, measure)
    coef = _smooth(profile, theta_edges, harmonics)
    theta = profile_maxima(coef)
    errs = np.array([np.nan, np.nan])
    n_frames = counts.shape[0]
    if n_bootstrap > 0 and n_frames >= 2 and np.isfinite(theta[0]):
        rng = np.random.default_rng(seed)
        per_frame = counts * weights[:, None] / measure[None, :]
        design = _design(theta_edges, harmonics)
        pinv = np.linalg.pinv(design)
        devs = np.empty((n_bootstrap, 2))
        for b in range(n_bootstrap):
            pick = rng.integers(0, n_frames, n_frames)
            boot = profile_maxima(pinv @ per_frame[pick].mean(axis=0))
            for k in range(2):
                if not np.isfinite(theta[k]):
                    devs[b, k] = np.nan
                    continue
                d = _circular_dev(boot[np.isfinite(boot)], theta[k])
                devs[b, k] = d[np.argmin(np.abs(d))] if d.size else np.nan
        for k in range(2):
            ok = np.isfinite(devs[:, k])
            if ok.any():
                errs[k] = float(np.sqrt(np.mean(devs[ok, k] ** 2)))
    return LobeAngles(
        theta_1=float(theta[0]),
        theta_2=float(theta[1]),
        theta_1_err=float(errs[0]),
        theta_2_err=float(errs[1]),
        theta_edges=np.asarray(theta_edges, dtype=float),
        profile=profile,
        profile_err=err,
        smooth_coefficients=coef,
        r_in=float(r_in),
        r_out=float(r_out),
        harmonics=int(harmonics),
        n_bootstrap=int(n_bootstrap),
    )
