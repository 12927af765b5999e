"""neighbor_pairs: equal to an O(N^2) search over images, for any tilt and any cutoff."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from forcespace.errors import ParameterError
from forcespace.geometry.box import PeriodicCell
from forcespace.geometry.lees_edwards import sheared_box_cell
from forcespace.geometry.neighbors import NeighborList, brute_force_pairs, neighbor_pairs

from .strategies import any_cell


def _keys(nl: NeighborList, tie: float = 1e-9) -> list[tuple[int, int, int, int]]:
    """(i, j, n1, n2) of every pair, leaving out round-off ties |branch| ~ r_cut."""
    clear = np.abs(nl.distance - nl.r_cut) > tie * nl.r_cut
    return [
        (int(a), int(b), int(c), int(d))
        for a, b, (c, d) in zip(nl.i[clear], nl.j[clear], nl.shift[clear])
    ]


def _check_branches(nl: NeighborList, x: np.ndarray, cell: PeriodicCell, r_cut: float) -> None:
    np.testing.assert_allclose(nl.branch, x[nl.j] + nl.shift @ cell.matrix.T - x[nl.i], atol=1e-9)
    assert np.all(nl.distance < r_cut * (1 + 1e-12))
    assert np.all(nl.i <= nl.j)


@settings(max_examples=60, deadline=None)
@given(
    any_cell,
    st.integers(1, 30),
    st.floats(0.05, 1.6),
    st.booleans(),
    st.integers(0, 2**32 - 1),
)
def test_cell_list_equals_brute_force(
    cell: PeriodicCell, n: int, rel_cut: float, include_self: bool, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    # unwrapped points (several cells away) in the given, possibly very tilted, basis
    x = cell.cartesian(rng.uniform(-2.0, 3.0, size=(n, 2)))
    r_cut = rel_cut * cell.shortest_vector_length  # up to well beyond half the cell
    fast = neighbor_pairs(x, cell, r_cut, include_self=include_self)
    ref = brute_force_pairs(x, cell, r_cut, include_self=include_self)
    assert _keys(fast) == _keys(ref)
    _check_branches(fast, x, cell, r_cut)
    assert len(set(_keys(fast, tie=-1.0))) == len(fast)  # each (pair, image) once


@settings(max_examples=40, deadline=None)
@given(any_cell, st.integers(2, 25), st.floats(0.05, 0.49), st.integers(0, 2**32 - 1))
def test_short_cutoff_gives_minimum_image_pairs(
    cell: PeriodicCell, n: int, rel_cut: float, seed: int
) -> None:
    # independent oracle: below half the shortest lattice vector each pair has at
    # most one image within r_cut, the minimum image
    rng = np.random.default_rng(seed)
    x = cell.cartesian(rng.uniform(0.0, 1.0, size=(n, 2)))
    r_cut = rel_cut * cell.shortest_vector_length
    ii, jj = np.triu_indices(n, k=1)
    dr, shift = cell.minimum_image(x[jj] - x[ii])
    keep = np.hypot(dr[:, 0], dr[:, 1]) < r_cut
    expected = sorted(
        (int(a), int(b), int(c), int(d)) for a, b, (c, d) in zip(ii[keep], jj[keep], shift[keep])
    )
    assert _keys(neighbor_pairs(x, cell, r_cut)) == expected


def test_square_lattice_coordination() -> None:
    side = 6
    g = np.arange(side, dtype=float)
    x = np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2) + 0.5
    cell = PeriodicCell.from_vectors((side, 0.0), (0.0, side))
    nl = neighbor_pairs(x, cell, 1.01)
    assert len(nl) == 2 * side * side  # 4 neighbours each, each pair once
    np.testing.assert_allclose(nl.distance, 1.0)
    nl2 = neighbor_pairs(x, cell, 1.5)  # + diagonals
    assert len(nl2) == 4 * side * side


def test_single_particle_self_images() -> None:
    cell = PeriodicCell.from_vectors((1.0, 0.0), (0.0, 1.0))
    x = np.array([[0.3, 0.6]])
    assert len(neighbor_pairs(x, cell, 1.5)) == 0
    nl = neighbor_pairs(x, cell, 1.5, include_self=True)
    # 8 images within 1.5 (4 axial, 4 diagonal), one of each +/- pair
    assert len(nl) == 4
    shifts = {tuple(s) for s in nl.shift.tolist()}
    assert not any((-a, -b) in shifts for a, b in shifts)


def test_cutoff_beyond_the_box_gives_every_image_once() -> None:
    # two particles in a 1 x 1 square, r_cut = 2.5: count images of j by hand
    cell = PeriodicCell.from_vectors((1.0, 0.0), (0.0, 1.0))
    x = np.array([[0.1, 0.1], [0.6, 0.4]])
    r_cut = 2.5
    n = np.arange(-5, 6)
    grid = np.stack(np.meshgrid(n, n, indexing="ij"), axis=-1).reshape(-1, 2)
    d = x[1] + grid - x[0]
    expected = int(np.sum(np.hypot(d[:, 0], d[:, 1]) < r_cut))
    nl = neighbor_pairs(x, cell, r_cut)
    assert len(nl) == expected > 9


def test_lees_edwards_pairs_across_the_shifted_boundary() -> None:
    cell = sheared_box_cell(10.0, 10.0, 3.0)
    x = np.array([[0.0, 4.8], [-2.9, -4.9]])  # j's image one cell up: + (3, 10) = (0.1, 5.1)
    nl = neighbor_pairs(x, cell, 0.5)
    assert nl.shift.tolist() == [[0, 1]]
    np.testing.assert_allclose(nl.branch, [[0.1, 0.3]], atol=1e-12)


def test_larger_system_matches_brute_force() -> None:
    rng = np.random.default_rng(7)
    cell = sheared_box_cell(20.0, 18.0, 13.7)
    x = cell.cartesian(rng.uniform(-0.5, 0.5, size=(400, 2)))
    for r_cut in (1.7, 6.0, 12.0):
        assert _keys(neighbor_pairs(x, cell, r_cut)) == _keys(brute_force_pairs(x, cell, r_cut))


def test_empty_and_invalid_inputs() -> None:
    cell = PeriodicCell.from_vectors((2.0, 0.0), (0.0, 2.0))
    nl = neighbor_pairs(np.zeros((0, 2)), cell, 1.0)
    assert len(nl) == 0 and nl.shift.shape == (0, 2)
    with pytest.raises(ParameterError, match="r_cut"):
        neighbor_pairs(np.zeros((2, 2)), cell, -1.0)
    with pytest.raises(ParameterError, match="positions"):
        neighbor_pairs(np.zeros((2, 3)), cell, 1.0)
    with pytest.raises(ParameterError, match="cell"):
        neighbor_pairs(np.zeros((2, 2)), np.eye(2), 1.0)  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        nl.i[...] = 1
