"""PeriodicCell: wrap, fractional coordinates, reduction and minimum image (any tilt)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from forcespace.errors import ParameterError
from forcespace.geometry.box import PeriodicCell, lagrange_gauss_reduce

from .strategies import any_cell, brute_force_min_image

SETTINGS = settings(max_examples=60, deadline=None)
points = st.lists(
    st.tuples(st.floats(-100, 100), st.floats(-100, 100)), min_size=1, max_size=8
).map(np.array)


def test_rejects_bad_matrices() -> None:
    with pytest.raises(ParameterError, match="det > 0"):
        PeriodicCell([[0.0, 1.0], [1.0, 0.0]])  # left-handed
    with pytest.raises(ParameterError, match="det > 0"):
        PeriodicCell([[1.0, 2.0], [1.0, 2.0]])  # degenerate
    with pytest.raises(ParameterError, match="shape"):
        PeriodicCell(np.eye(3))
    with pytest.raises(ParameterError, match="finite"):
        PeriodicCell([[np.nan, 0.0], [0.0, 1.0]])


def test_matrix_is_read_only_and_vectors_are_columns() -> None:
    cell = PeriodicCell.from_vectors((3.0, 0.0), (1.0, 2.0))
    assert cell.a1.tolist() == [3.0, 0.0] and cell.a2.tolist() == [1.0, 2.0]
    assert cell.area == pytest.approx(6.0)
    with pytest.raises(ValueError):
        cell.matrix[0, 0] = 1.0


def test_rectangle_geometry() -> None:
    cell = PeriodicCell.from_vectors((4.0, 0.0), (0.0, 3.0))
    np.testing.assert_allclose(cell.plane_distances, [4.0, 3.0])
    assert cell.shortest_vector_length == pytest.approx(3.0)
    assert cell.inscribed_radius == pytest.approx(1.5)
    dr, shift = cell.minimum_image(np.array([[3.5, -2.0], [0.1, 0.2]]))
    np.testing.assert_allclose(dr, [[-0.5, 1.0], [0.1, 0.2]])
    assert shift.tolist() == [[-1, 1], [0, 0]]


@SETTINGS
@given(any_cell, points)
def test_fractional_round_trip(cell: PeriodicCell, x: np.ndarray) -> None:
    np.testing.assert_allclose(cell.cartesian(cell.fractional(x)), x, atol=1e-9)


@SETTINGS
@given(any_cell, points, st.booleans())
def test_wrap_is_idempotent_and_in_cell(cell: PeriodicCell, x: np.ndarray, centred: bool) -> None:
    wrapped, shift = cell.wrap_with_shift(x, centred=centred)
    lo = -0.5 if centred else 0.0
    s = cell.fractional(wrapped)
    assert np.all(s >= lo - 1e-9) and np.all(s < lo + 1.0 + 1e-9)
    # wrapped = x - shift @ M.T: the wrap moves by a lattice vector only
    np.testing.assert_allclose(wrapped, x - shift @ cell.matrix.T, atol=1e-9)
    assert shift.dtype == np.int64
    # idempotent (a point within round-off of the upper face may come back at the lower one)
    again, shift2 = cell.wrap_with_shift(wrapped, centred=centred)
    np.testing.assert_allclose(again, wrapped, atol=1e-9)
    assert np.all(shift2 == 0)


@SETTINGS
@given(any_cell)
def test_reduction_is_a_reduced_basis_of_the_same_lattice(cell: PeriodicCell) -> None:
    red = cell.reduced()
    u = cell.unimodular
    assert u.dtype == np.int64 and round(np.linalg.det(u)) == 1
    np.testing.assert_allclose(red.matrix, cell.matrix @ u, atol=1e-9)
    b1, b2 = red.a1, red.a2
    assert b1 @ b1 <= b2 @ b2 * (1 + 1e-12)
    assert abs(b1 @ b2) <= 0.5 * (b1 @ b1) * (1 + 1e-12)
    assert red.area == pytest.approx(cell.area, rel=1e-12)


@SETTINGS
@given(any_cell)
def test_shortest_vector_is_brute_force_shortest(cell: PeriodicCell) -> None:
    n = np.arange(-30, 31)
    grid = np.stack(np.meshgrid(n, n, indexing="ij"), axis=-1).reshape(-1, 2)
    grid = grid[np.any(grid != 0, axis=1)]
    lengths = np.linalg.norm(grid @ cell.matrix.T, axis=1)
    assert cell.shortest_vector_length == pytest.approx(lengths.min(), rel=1e-12)
    # the inscribed circle of the reduced cell is never wider than half the shortest vector
    assert cell.inscribed_radius <= cell.shortest_vector_length / 2 * (1 + 1e-12)


@SETTINGS
@given(any_cell, points)
def test_minimum_image_equals_brute_force(cell: PeriodicCell, dr: np.ndarray) -> None:
    dr_min, shift = cell.minimum_image(dr)
    assert shift.dtype == np.int64 and shift.shape == dr.shape
    np.testing.assert_allclose(dr_min, dr + shift @ cell.matrix.T, atol=1e-9)
    for k in range(dr.shape[0]):
        best = brute_force_min_image(cell, dr[k])
        assert math.hypot(*dr_min[k]) == pytest.approx(best, rel=1e-9, abs=1e-9)


@SETTINGS
@given(any_cell, st.floats(0.0, 0.49), st.floats(0.0, 2 * math.pi))
def test_short_vectors_are_their_own_minimum_image(
    cell: PeriodicCell, frac: float, angle: float
) -> None:
    r = frac * cell.shortest_vector_length
    dr = np.array([r * math.cos(angle), r * math.sin(angle)])
    dr_min, shift = cell.minimum_image(dr)
    assert shift.tolist() == [0, 0]
    np.testing.assert_allclose(dr_min, dr)


def test_minimum_image_keeps_leading_shape() -> None:
    cell = PeriodicCell.from_vectors((2.0, 0.0), (7.3, 2.0))
    dr = np.random.default_rng(0).uniform(-5, 5, size=(3, 4, 2))
    dr_min, shift = cell.minimum_image(dr)
    assert dr_min.shape == (3, 4, 2) and shift.shape == (3, 4, 2)


def test_lagrange_gauss_keeps_orientation_when_swapping() -> None:
    reduced, u = lagrange_gauss_reduce([[5.0, 0.0], [0.0, 1.0]])
    assert np.array_equal(reduced, [[5.0, 0.0], [0.0, 1.0]] @ u)
    assert np.linalg.det(reduced) > 0
    np.testing.assert_allclose(np.abs(reduced), [[0.0, 5.0], [1.0, 0.0]])
