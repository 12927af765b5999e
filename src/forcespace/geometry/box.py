"""A 2D periodic cell given by two lattice vectors (any tilt).

The cell is the parallelogram spanned by the columns a1, a2 of a (2, 2) matrix M
(det M > 0). A point x has fractional coordinates s with x = M s, i.e. for arrays
of row vectors ``points = s @ M.T``. The same class serves the Lees-Edwards
sheared box (a1 = (L_x, 0), a2 = (delta, L_y); built only by
:func:`forcespace.geometry.lees_edwards.sheared_box_cell`) and the tilted
force-tiling box (columns Gamma_1, Gamma_2; METHODS.md 1.5).

Minimum images are exact for any tilt: the basis is first Lagrange-Gauss reduced
(b1 shortest, |b1 . b2| <= |b1|^2/2), then the rounded image and its 8 neighbours
in the reduced basis are compared. For a reduced basis the closest lattice point
to any point of a fundamental parallelogram is one of its 4 corners (both Delaunay
triangles are non-obtuse), and those corners lie in that 3 x 3 block.

>>> import numpy as np
>>> cell = PeriodicCell.from_vectors((10.0, 0.0), (37.0, 10.0))  # strongly tilted
>>> cell.reduced().a2.tolist()
[-3.0, 10.0]
>>> dr, shift = cell.minimum_image(np.array([9.0, 0.5]))
>>> dr.tolist(), shift.tolist()
([-1.0, 0.5], [-1, 0])
"""

from __future__ import annotations

import functools

import numpy as np
from numpy.typing import ArrayLike

from forcespace.errors import ParameterError

__all__ = ["PeriodicCell", "lagrange_gauss_reduce"]

# Fractional coordinates this close below 1 are snapped to 0 by wrap(), so that
# wrap(wrap(x)) == wrap(x) despite round-off in the fractional <-> Cartesian round trip.
_WRAP_SNAP = 1e-12


def lagrange_gauss_reduce(matrix: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Lagrange-Gauss reduction of a 2D lattice basis.

    Returns ``(reduced, unimodular)`` with ``reduced = matrix @ unimodular``
    (columns b1, b2), ``|b1| <= |b2|``, ``|b1 . b2| <= |b1|^2 / 2`` and
    ``det(unimodular) = +1`` (the reduced basis is right-handed like the input).

    Algorithm (Lagrange 1773, Gauss 1801): repeat b2 <- b2 - round(b1.b2/|b1|^2) b1
    and swap while |b2| < |b1|; flips of b2 keep the orientation.

    >>> r, u = lagrange_gauss_reduce([[1.0, 5.0], [0.0, 1.0]])
    >>> r.tolist(), u.tolist()
    ([[1.0, 0.0], [0.0, 1.0]], [[1, -5], [0, 1]])
    """
    m = np.asarray(matrix, dtype=np.float64)
    b1, b2 = m[:, 0].copy(), m[:, 1].copy()
    u1, u2 = np.array([1, 0], dtype=np.int64), np.array([0, 1], dtype=np.int64)
    for _ in range(10_000):
        if b1 @ b1 > b2 @ b2:
            # swap with a sign flip to keep det > 0: (b1, b2) -> (b2, -b1)
            b1, b2 = b2, -b1
            u1, u2 = u2, -u1
        ratio = float(b1 @ b2) / float(b1 @ b1)
        if abs(ratio) <= 0.5 + 1e-12:  # reduced; also ends the +-1/2 tie cycle (|b1| = |b2|)
            break
        k = round(ratio)
        b2 = b2 - k * b1
        u2 = u2 - k * u1
    else:  # pragma: no cover - cannot happen for a non-degenerate basis
        raise ParameterError("lattice reduction did not terminate (degenerate cell?)")
    unimodular = np.column_stack([u1, u2])
    reduced = m @ unimodular  # recompute from integers: no accumulated round-off
    return reduced, unimodular


class PeriodicCell:
    """A 2D periodic cell with lattice vectors a1, a2 (the COLUMNS of ``matrix``).

    Parameters
    ----------
    matrix
        (2, 2) float, columns a1, a2 [any length unit]; det > 0 required.

    ``cell.area`` = det(matrix) = |a1 x a2|. Points are (..., 2) arrays of row vectors.
    """

    def __init__(self, matrix: ArrayLike) -> None:
        m = np.array(matrix, dtype=np.float64)
        if m.shape != (2, 2):
            raise ParameterError(f"cell matrix must have shape (2, 2), got {m.shape}")
        if not np.all(np.isfinite(m)):
            raise ParameterError(f"cell matrix must be finite, got {m.tolist()}")
        det = float(np.linalg.det(m))
        scale = float(np.linalg.norm(m[:, 0]) * np.linalg.norm(m[:, 1]))
        if not det > 1e-12 * scale or scale == 0.0:
            raise ParameterError(
                f"cell matrix must have det > 0 (right-handed, non-degenerate), "
                f"got det={det} for columns a1={m[:, 0].tolist()}, a2={m[:, 1].tolist()}"
            )
        m.flags.writeable = False
        inv = np.linalg.inv(m)
        inv.flags.writeable = False
        self._matrix = m
        self._inverse = inv

    @classmethod
    def from_vectors(cls, a1: ArrayLike, a2: ArrayLike) -> PeriodicCell:
        """Cell with lattice vectors a1, a2 (each of shape (2,))."""
        return cls(np.column_stack([np.asarray(a1, float), np.asarray(a2, float)]))

    # ----------------------------------------------------------------- basics
    @property
    def matrix(self) -> np.ndarray:
        """(2, 2) read-only, columns a1, a2."""
        return self._matrix

    @property
    def a1(self) -> np.ndarray:
        """(2,) first lattice vector."""
        return self._matrix[:, 0]

    @property
    def a2(self) -> np.ndarray:
        """(2,) second lattice vector."""
        return self._matrix[:, 1]

    @property
    def area(self) -> float:
        """det(matrix) = |a1 x a2| > 0."""
        m = self._matrix
        return float(m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0])

    def __repr__(self) -> str:
        return f"PeriodicCell(a1={self.a1.tolist()}, a2={self.a2.tolist()})"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, PeriodicCell):
            return NotImplemented
        return bool(np.array_equal(self._matrix, other._matrix))

    def __hash__(self) -> int:
        return hash(self._matrix.tobytes())

    # ------------------------------------------------------------ coordinates
    def fractional(self, points: ArrayLike) -> np.ndarray:
        """Fractional coordinates s of points (..., 2): points = s @ matrix.T."""
        return np.asarray(points, dtype=np.float64) @ self._inverse.T

    def cartesian(self, s: ArrayLike) -> np.ndarray:
        """Cartesian points (..., 2) of fractional coordinates s: s @ matrix.T."""
        return np.asarray(s, dtype=np.float64) @ self._matrix.T

    def wrap_with_shift(
        self, points: ArrayLike, *, centred: bool = False
    ) -> tuple[np.ndarray, np.ndarray]:
        """Wrap points (..., 2) into the cell; return ``(wrapped, shift)``.

        ``wrapped = points - shift @ matrix.T`` (to round-off) with ``shift`` int64
        (..., 2). The fractional coordinates of ``wrapped`` lie in [0, 1), or in
        [-1/2, 1/2) with ``centred=True`` (the snapshot convention).
        """
        s = self.fractional(points)
        origin = 0.5 if centred else 0.0
        t = s + origin
        shift = np.floor(t)
        frac = t - shift
        snap = frac >= 1.0 - _WRAP_SNAP
        frac = np.where(snap, 0.0, frac)
        shift = shift + snap
        wrapped = self.cartesian(frac - origin)
        return wrapped, shift.astype(np.int64)

    def wrap(self, points: ArrayLike, *, centred: bool = False) -> np.ndarray:
        """Points (..., 2) wrapped to fractional coordinates in [0, 1) ([-1/2, 1/2) if centred)."""
        return self.wrap_with_shift(points, centred=centred)[0]

    # -------------------------------------------------------------- reduction
    @functools.cached_property
    def _reduction(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        reduced, unimodular = lagrange_gauss_reduce(self._matrix)
        return reduced, unimodular, np.linalg.inv(reduced)

    @property
    def unimodular(self) -> np.ndarray:
        """(2, 2) int64 U with ``reduced().matrix = matrix @ U`` (det U = 1).

        An image shift n_red in the reduced basis is ``n_red @ U.T`` in this basis.
        """
        return self._reduction[1]

    def reduced(self) -> PeriodicCell:
        """The Lagrange-Gauss reduced, right-handed basis of the same lattice."""
        return PeriodicCell(self._reduction[0])

    def minimum_image(self, dr: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Shortest periodic image of separation vectors dr (..., 2).

        Returns ``(dr_min, shift)`` with ``dr_min = dr + shift @ matrix.T`` the
        shortest image (exact for any tilt; ties broken by a fixed candidate order)
        and ``shift`` int64 (..., 2) in THIS cell's basis.
        """
        dr = np.asarray(dr, dtype=np.float64)
        reduced, unimodular, inv_reduced = self._reduction
        base = -np.rint(dr @ inv_reduced.T)  # (..., 2) reduced-basis shift
        start = dr + base @ reduced.T
        offsets = np.array([(k1, k2) for k1 in (0, -1, 1) for k2 in (0, -1, 1)], dtype=np.float64)
        cand = start[..., None, :] + offsets @ reduced.T  # (..., 9, 2)
        best = np.argmin(np.einsum("...ki,...ki->...k", cand, cand), axis=-1)
        dr_min = np.take_along_axis(cand, best[..., None, None], axis=-2)[..., 0, :]
        n_red = (base + offsets[best]).astype(np.int64)
        return dr_min, n_red @ unimodular.T

    @property
    def shortest_vector_length(self) -> float:
        """|b1|, the length of the shortest non-zero lattice vector."""
        return float(np.linalg.norm(self._reduction[0][:, 0]))

    @property
    def plane_distances(self) -> np.ndarray:
        """(2,) spacings of the lattice lines of this basis: (area/|a2|, area/|a1|).

        Entry k is the distance between neighbouring lines of constant s_k.
        """
        m = self._matrix
        return self.area / np.array([np.linalg.norm(m[:, 1]), np.linalg.norm(m[:, 0])])

    @property
    def inscribed_radius(self) -> float:
        """Half the smallest plane spacing of the reduced cell, area / (2 |b2|)."""
        return float(np.min(self.reduced().plane_distances)) / 2.0
