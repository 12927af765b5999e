"""forcespace.geometry: the 2D periodic cell, Lees-Edwards offsets and neighbour lists.

* :mod:`.box`: :class:`PeriodicCell` (wrap, minimum image, lattice reduction);
* :mod:`.lees_edwards`: the sheared box, the only place the LE offset is interpreted;
* :mod:`.neighbors`: :func:`neighbor_pairs`, a numba cell list with image shifts
  (imported on first use, so that importing the cell does not load numba).
"""

from __future__ import annotations

import importlib
from typing import Any

from forcespace.geometry.box import PeriodicCell
from forcespace.geometry.lees_edwards import sheared_box_cell

__all__ = ["NeighborList", "PeriodicCell", "neighbor_pairs", "sheared_box_cell"]


def __getattr__(name: str) -> Any:
    if name in ("NeighborList", "neighbor_pairs"):
        return getattr(importlib.import_module("forcespace.geometry.neighbors"), name)
    raise AttributeError(f"module 'forcespace.geometry' has no attribute {name!r}")
