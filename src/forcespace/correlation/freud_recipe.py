"""freud's PMFTXY on a tiling frame, binned in the lab frame of the heights (METHODS.md 7.3).

freud is a test and benchmark dependency only (the stage's own kernel is
:mod:`forcespace.correlation.histogram`). Its 2D triclinic box must have its first
vector along +x, so positions and basis are rotated by R(-alpha), alpha the angle of
the reduced first lattice vector, and ``query_orientations = -alpha`` rotates each
pair vector back: the histogram is then in the original h frame. Counts are ordered
pairs; freud's PCF times N/(N - 1) is the seed's g2 (Eq. 4).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from forcespace.geometry.box import PeriodicCell


def compute_pmftxy(pmft: Any, heights: np.ndarray, lattice: np.ndarray) -> Any:
    """Run ``pmft`` (a ``freud.pmft.PMFTXY``) on one frame; returns ``pmft``.

    ``heights`` (N, 2), ``lattice`` (2, 2) with the periods as columns.
    """
    import freud

    basis = PeriodicCell(lattice).reduced().matrix
    alpha = float(np.arctan2(basis[1, 0], basis[0, 0]))
    c, s = np.cos(-alpha), np.sin(-alpha)
    rot = np.array([[c, -s], [s, c]])
    m3 = np.zeros((3, 3))
    m3[:2, :2] = rot @ basis
    box = freud.box.Box.from_matrix(m3)
    pts = np.zeros((heights.shape[0], 3))
    pts[:, :2] = heights @ rot.T
    pmft.compute((box, box.wrap(pts)), query_orientations=np.full(heights.shape[0], -alpha))
    return pmft


def pmftxy_counts(heights: np.ndarray, lattice: np.ndarray, h_max: float, nbins: int) -> np.ndarray:
    """freud's (nbins, nbins) ordered-pair bin counts over [-h_max, h_max]^2 of one frame."""
    import freud

    pmft = compute_pmftxy(freud.pmft.PMFTXY(h_max, h_max, nbins), heights, lattice)
    return np.asarray(pmft.bin_counts, dtype=np.int64)
