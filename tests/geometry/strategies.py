"""Hypothesis strategies for periodic cells (shared by the geometry tests)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import strategies as st

from forcespace.geometry.box import PeriodicCell
from forcespace.geometry.lees_edwards import sheared_box_cell


@st.composite
def tilted_cells(draw: st.DrawFn, max_tilt: int = 6) -> PeriodicCell:
    """A random lattice (lengths 1-10, angle 20-160 deg, any rotation) in a badly tilted basis.

    The basis is multiplied by a random unimodular matrix with entries up to ``max_tilt``,
    so the minimum image in it is far from plain rounding.
    """
    l1 = draw(st.floats(1.0, 10.0))
    l2 = draw(st.floats(1.0, 10.0))
    angle = draw(st.floats(math.radians(20), math.radians(160)))
    rot = draw(st.floats(0.0, 2 * math.pi))
    base = np.array([[l1, l2 * math.cos(angle)], [0.0, l2 * math.sin(angle)]])
    c, s = math.cos(rot), math.sin(rot)
    base = np.array([[c, -s], [s, c]]) @ base
    k = draw(st.integers(-max_tilt, max_tilt))
    q = draw(st.integers(-2, 2))
    u = np.array([[1, k], [0, 1]]) @ np.array([[1, 0], [q, 1]])
    if draw(st.booleans()):
        u = u @ np.array([[0, -1], [1, 0]])
    return PeriodicCell(base @ u)


@st.composite
def le_cells(draw: st.DrawFn) -> PeriodicCell:
    """A Lees-Edwards cell with a random offset (given beyond [0, L_x) on purpose)."""
    lx = draw(st.floats(1.0, 10.0))
    ly = draw(st.floats(1.0, 10.0))
    offset = draw(st.floats(-3 * lx, 3 * lx))
    return sheared_box_cell(lx, ly, offset)


any_cell = st.one_of(tilted_cells(), le_cells())


def brute_force_min_image(cell: PeriodicCell, dr: np.ndarray, k: int = 30) -> np.ndarray:
    """Shortest |dr + n @ M.T| over n in a (2k+1)^2 block around plain rounding."""
    base = -np.rint(cell.fractional(dr))
    n = np.arange(-k, k + 1)
    grid = np.stack(np.meshgrid(n, n, indexing="ij"), axis=-1).reshape(-1, 2) + base
    cand = dr + grid @ cell.matrix.T
    return float(np.min(np.hypot(cand[:, 0], cand[:, 1])))
