"""Height frames for the correlation tests: ideal gases and planted pairs in tilted cells."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# A strongly tilted cell: a2 = a1-multiple + short vector; reduced basis (20, 0), (-7, 20).
TILTED = np.array([[20.0, 53.0], [0.0, 20.0]])
# The seed's tiling box at mu = 0.30, sigma = 15 (METHODS.md 1.5): area 2275.
SEED_BOX = np.array([[-15.0, 15.0 / 0.30], [-15.0 / 0.30, 15.0]])


@dataclass(frozen=True)
class Frame:
    """The minimal height frame: heights (N_v, 2) and lattice (2, 2), columns = periods."""

    heights: np.ndarray
    lattice: np.ndarray


def ideal_gas(rng: np.random.Generator, n: int, lattice: np.ndarray) -> Frame:
    """n uniform points in the cell spanned by the columns of ``lattice``."""
    return Frame(rng.random((n, 2)) @ lattice.T, lattice)


def planted(rng: np.random.Generator, n_pairs: int, lattice: np.ndarray, d0: np.ndarray) -> Frame:
    """n_pairs uniform points, each with a partner displaced by exactly ``d0``."""
    base = rng.random((n_pairs, 2)) @ lattice.T
    return Frame(np.concatenate([base, base + d0]), lattice)
