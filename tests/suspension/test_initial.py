"""Initial configurations: bidisperse radii, no overlaps, and redraws near jamming."""

from __future__ import annotations

import numpy as np
import pytest

from forcespace.errors import ConvergenceError
from forcespace.geometry.box import PeriodicCell
from forcespace.geometry.neighbors import neighbor_pairs
from forcespace.suspension.initial import random_configuration


def _min_gap(x: np.ndarray, radii: np.ndarray, side: float) -> float:
    cell = PeriodicCell(np.array([[side, 0.0], [0.0, side]]))
    nl = neighbor_pairs(x, cell, 4.0)
    r = np.hypot(nl.branch[:, 0], nl.branch[:, 1])
    return float(np.min(r - radii[nl.i] - radii[nl.j]))


def test_area_fraction_and_no_contacts() -> None:
    x, radii, side = random_configuration(200, 0.76, np.random.default_rng(3))
    assert np.sum(np.pi * radii**2) / side**2 == pytest.approx(0.76)
    assert _min_gap(x, radii, side) > 0.0


def test_a_stalled_draw_is_replaced_by_a_fresh_one() -> None:
    # seed 1 at N = 40, phi = 0.8: the first draw's descent stalls in a jammed minimum
    with pytest.raises(ConvergenceError, match="1 draws"):
        random_configuration(40, 0.8, np.random.default_rng(1), attempts=1)
    x, radii, side = random_configuration(40, 0.8, np.random.default_rng(1))
    assert _min_gap(x, radii, side) > 0.0
    again = random_configuration(40, 0.8, np.random.default_rng(1))
    np.testing.assert_array_equal(x, again[0])  # still a function of the seed
