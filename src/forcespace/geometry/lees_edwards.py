"""Lees-Edwards boundary conditions: the ONLY module that interprets the LE offset.

Convention (METHODS.md 00, decision 1): x is the flow direction, y the gradient
direction, simple shear U_inf = (shear_rate * y, 0). The image cell n2 cells up
moves with velocity (n2 * shear_rate * L_y, 0) relative to the primary cell, so
its offset along x grows as d(delta)/dt = shear_rate * L_y. The sheared cell is
the lattice a1 = (L_x, 0), a2 = (delta, L_y), delta stored in [0, L_x).

When the continuously advanced offset passes L_x it is reduced by w * L_x (w
"wraps"): the stored a2 becomes a2_cont - w a1. A fixed lattice vector
n1 a1 + n2 a2_cont = (n1 + w n2) a1 + n2 a2_new, so image shifts transform as
n1 -> n1 + w n2 (:func:`remap_image_shifts`; equivalently, the basis change
a2 -> a2 + a1 maps n1 -> n1 - n2).

>>> cell = sheared_box_cell(10.0, 10.0, 12.5)
>>> cell.a2.tolist()
[2.5, 10.0]
>>> le_offset_after(9.0, 0.1, 10.0, 2.0, 10.0)
1.0
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from forcespace.errors import ParameterError
from forcespace.geometry.box import PeriodicCell

__all__ = [
    "advance_offset",
    "image_velocity_shift",
    "le_offset_after",
    "remap_image_shifts",
    "sheared_box_cell",
    "wrap_positions_velocities",
]


def _check_box(lx: float, ly: float) -> None:
    if not (math.isfinite(lx) and lx > 0.0):
        raise ParameterError(f"L_x={lx} must be a positive finite length")
    if not (math.isfinite(ly) and ly > 0.0):
        raise ParameterError(f"L_y={ly} must be a positive finite length")


def sheared_box_cell(lx: float, ly: float, offset: float) -> PeriodicCell:
    """The Lees-Edwards cell a1 = (L_x, 0), a2 = (offset mod L_x, L_y) [a].

    >>> sheared_box_cell(4.0, 3.0, -1.0).matrix.tolist()
    [[4.0, 3.0], [0.0, 3.0]]
    """
    lx, ly, offset = float(lx), float(ly), float(offset)
    _check_box(lx, ly)
    if not math.isfinite(offset):
        raise ParameterError(f"le_offset={offset} must be finite")
    delta = offset % lx
    if delta >= lx:  # -tiny % lx can round to lx
        delta = 0.0
    return PeriodicCell(np.array([[lx, delta], [0.0, ly]]))


def advance_offset(
    offset: float, shear_rate: float, ly: float, dt: float, lx: float
) -> tuple[float, int]:
    """Advance the LE offset over dt: delta' = delta + shear_rate L_y dt, reduced mod L_x.

    Returns ``(new_offset, wraps)`` with new_offset in [0, L_x) and
    ``wraps = floor((delta + shear_rate L_y dt)/L_x)``, the number of L_x removed
    (negative for a negative shear rate); pass ``wraps`` to
    :func:`remap_image_shifts` to keep stored image shifts valid.
    """
    lx, ly = float(lx), float(ly)
    _check_box(lx, ly)
    cont = float(offset) + float(shear_rate) * ly * float(dt)
    if not math.isfinite(cont):
        raise ParameterError(f"advanced LE offset {cont} is not finite")
    wraps = math.floor(cont / lx)
    new = cont - wraps * lx
    if new >= lx:  # round-off at the boundary
        new -= lx
        wraps += 1
    elif new < 0.0:
        new += lx
        wraps -= 1
    return new, int(wraps)


def le_offset_after(offset: float, shear_rate: float, ly: float, dt: float, lx: float) -> float:
    """The LE offset after dt: (offset + shear_rate L_y dt) mod L_x, in [0, L_x)."""
    return advance_offset(offset, shear_rate, ly, dt, lx)[0]


def remap_image_shifts(shift: ArrayLike, wraps: int) -> np.ndarray:
    """Image shifts (..., 2) after the offset was reduced by ``wraps`` L_x.

    n1 -> n1 + wraps * n2, n2 unchanged, so that n1 a1 + n2 a2 is the same vector
    before (a2 = (delta_cont, L_y)) and after (a2 = (delta_cont - wraps L_x, L_y)).

    >>> remap_image_shifts([[0, 1], [2, -1]], 1).tolist()
    [[1, 1], [1, -1]]
    """
    n = np.array(shift, dtype=np.int64)
    if n.shape[-1:] != (2,):
        raise ParameterError(f"shift must have shape (..., 2), got {n.shape}")
    n[..., 0] += int(wraps) * n[..., 1]
    return n


def image_velocity_shift(shift: ArrayLike, shear_rate: float, ly: float) -> np.ndarray:
    """Velocity of image n = (n1, n2) relative to the original: (n2 shear_rate L_y, 0).

    The velocity of image j + n is v_j + image_velocity_shift(n, ...).
    """
    n = np.asarray(shift)
    out = np.zeros((*n.shape[:-1], 2), dtype=np.float64)
    out[..., 0] = n[..., 1] * float(shear_rate) * float(ly)
    return out


def wrap_positions_velocities(
    positions: ArrayLike,
    velocities: ArrayLike,
    cell: PeriodicCell,
    shear_rate: float,
    *,
    centred: bool = True,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Wrap positions into the LE cell and apply the velocity jump across y.

    A particle moved by ``-shift`` (``wrapped = x - shift @ M.T``) lands in an image
    n2 = -shift_2 cells away, whose velocity differs by -shift_2 shear_rate L_y.
    Returns ``(wrapped_positions, velocities, shift)``; ``centred`` as in
    :meth:`PeriodicCell.wrap_with_shift` (default: the snapshot convention).
    """
    wrapped, shift = cell.wrap_with_shift(positions, centred=centred)
    ly = float(cell.matrix[1, 1])
    v = np.asarray(velocities, dtype=np.float64) - image_velocity_shift(shift, shear_rate, ly)
    return wrapped, v, shift
