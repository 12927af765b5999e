"""The one place where pair counts become g2: per-frame normalisation and frame averages.

Seed Eq. 4 (METHODS.md 00, decision 8): for frame f with N_v vertices and tiling
area A, a bin of measure |B| (an area in force space) holding c ordered pairs has

    g2_f(B) = c * A / (N_v (N_v - 1) |B|),

and the reported g2 is the plain mean over frames, with the standard error of
that mean from the frame-to-frame scatter,

    g2 = (1/F) sum_f g2_f,    err = sqrt( sum_f (g2_f - g2)^2 / (F (F - 1)) ).

With a single frame the error falls back to the Poisson estimate sqrt(c) w/|B|.
Frames are treated as independent; correlated frames make ``err`` too small.
"""

from __future__ import annotations

import numpy as np

__all__ = ["frame_average", "mean_and_error", "pair_weight"]


def pair_weight(n_v: np.ndarray | int, area: np.ndarray | float) -> np.ndarray:
    """w = A / (N_v (N_v - 1)), the per-frame factor of seed Eq. 4.

    >>> float(pair_weight(3, 12.0))
    2.0
    """
    n = np.asarray(n_v, dtype=float)
    return np.asarray(area, dtype=float) / (n * (n - 1.0))


def mean_and_error(
    total: np.ndarray, total_sq: np.ndarray, n_frames: int, poisson: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Mean and standard error over frames from the running sums of g2_f and g2_f^2.

    ``poisson`` is the single-frame fallback error (used only when n_frames == 1).
    """
    mean = total / n_frames
    if n_frames < 2:
        return mean, np.asarray(poisson, dtype=float)
    var = np.maximum(total_sq / n_frames - mean * mean, 0.0) * n_frames / (n_frames - 1)
    return mean, np.sqrt(var / n_frames)


def frame_average(
    counts: np.ndarray, weights: np.ndarray, measure: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Frame-averaged g2 and its error from per-frame counts.

    ``counts`` (F, K) int ordered-pair counts per frame, ``weights`` (F,) the
    :func:`pair_weight` of each frame, ``measure`` (K,) the bin areas |B|.
    Returns ``(g2, err)``, each (K,).

    >>> c = np.array([[2, 4], [4, 4]])
    >>> g, e = frame_average(c, np.array([0.5, 0.5]), np.array([1.0, 2.0]))
    >>> g.tolist(), e.tolist()
    ([1.5, 1.0], [0.5, 0.0])
    """
    counts = np.asarray(counts, dtype=float)
    per_frame = counts * np.asarray(weights, dtype=float)[:, None] / np.asarray(measure)[None, :]
    n_frames = per_frame.shape[0]
    poisson = np.sqrt(counts.sum(axis=0)) * float(np.mean(weights)) / np.asarray(measure)
    return mean_and_error(
        per_frame.sum(axis=0), (per_frame * per_frame).sum(axis=0), n_frames, poisson
    )
