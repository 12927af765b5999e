"""Lees-Edwards cell: offset convention, advancing, shift remapping, velocity jump."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from forcespace.errors import ParameterError
from forcespace.geometry.box import PeriodicCell
from forcespace.geometry.lees_edwards import (
    advance_offset,
    image_velocity_shift,
    le_offset_after,
    remap_image_shifts,
    sheared_box_cell,
    wrap_positions_velocities,
)

SETTINGS = settings(max_examples=60, deadline=None)


def test_cell_vectors_and_offset_modulo() -> None:
    cell = sheared_box_cell(10.0, 5.0, 23.0)
    assert cell.a1.tolist() == [10.0, 0.0]
    assert cell.a2 == pytest.approx([3.0, 5.0])
    assert sheared_box_cell(10.0, 5.0, -2.0).a2 == pytest.approx([8.0, 5.0])
    assert sheared_box_cell(10.0, 5.0, -1e-300).a2[0] < 10.0


@pytest.mark.parametrize(("lx", "ly", "off"), [(0.0, 1.0, 0.0), (1.0, -1.0, 0.0), (1, 1, np.inf)])
def test_rejects_bad_boxes(lx: float, ly: float, off: float) -> None:
    with pytest.raises(ParameterError):
        sheared_box_cell(lx, ly, off)


@SETTINGS
@given(
    st.floats(0.0, 10.0, exclude_max=True),
    st.floats(-3.0, 3.0),
    st.floats(0.0, 50.0),
    st.integers(-5, 5),
    st.integers(-5, 5),
)
def test_offset_wrap_preserves_lattice_vectors(
    offset: float, rate: float, dt: float, n1: int, n2: int
) -> None:
    lx, ly = 10.0, 7.0
    new, wraps = advance_offset(offset, rate, ly, dt, lx)
    assert 0.0 <= new < lx
    cont = offset + rate * ly * dt
    assert new + wraps * lx == pytest.approx(cont, abs=1e-9)
    assert le_offset_after(offset, rate, ly, dt, lx) == new
    # the same physical image vector before (continuous a2) and after (stored a2)
    before = PeriodicCell([[lx, cont], [0.0, ly]])
    after = sheared_box_cell(lx, ly, new)
    n = np.array([n1, n2])
    m = remap_image_shifts(n, wraps)
    np.testing.assert_allclose(m @ after.matrix.T, n @ before.matrix.T, atol=1e-9)


def test_basis_change_a2_plus_a1_maps_n1_to_n1_minus_n2() -> None:
    # the statement: a2 -> a2 + a1 (one wrap the other way) gives n1 -> n1 - n2
    assert remap_image_shifts([[3, 2]], -1).tolist() == [[1, 2]]


def test_offset_rate_matches_affine_flow_of_the_image_above() -> None:
    # a point at the top image of the origin, x = a2, convected by u = (rate*y, 0)
    rate, ly, dt = 0.3, 4.0, 0.25
    x_image = np.array([1.0, ly])
    moved = x_image[0] + rate * x_image[1] * dt
    assert le_offset_after(1.0, rate, ly, dt, 100.0) == pytest.approx(moved)
    np.testing.assert_allclose(image_velocity_shift(np.array([0, 1]), rate, ly), [rate * ly, 0])
    np.testing.assert_allclose(
        image_velocity_shift(np.array([[5, -2]]), rate, ly), [[-2 * rate * ly, 0]]
    )


def test_crossing_the_top_keeps_the_affine_velocity_field_continuous() -> None:
    lx, ly, rate = 8.0, 6.0, 0.7
    cell = sheared_box_cell(lx, ly, 2.5)
    x = np.array([[1.0, 3.2], [0.0, -3.5], [0.5, 0.0]])  # above, below, inside (centred cell)
    v = np.column_stack([rate * x[:, 1], np.zeros(3)])  # purely affine
    xw, vw, shift = wrap_positions_velocities(x, v, cell, rate)
    assert shift[:, 1].tolist() == [1, -1, 0]
    assert np.all(np.abs(xw[:, 1]) <= ly / 2)
    np.testing.assert_allclose(vw[:, 0], rate * xw[:, 1])
    np.testing.assert_allclose(xw[0], x[0] - cell.a2)


def test_remap_rejects_bad_shape() -> None:
    with pytest.raises(ParameterError, match="shape"):
        remap_image_shifts([1, 2, 3], 1)
