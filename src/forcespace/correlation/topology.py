"""Which pairs of g2 are neighbours in the tiling: the origin of the clustering peak.

The vertices of a force tiling are not a gas: two voids that share a contact have
heights that differ by that contact's force (METHODS.md 1.2),

    h_right - h_left = R f_e,    so    |h_i - h_j| = |f_e|    for bonded voids,

and all voids around one grain are the corners of that grain's force polygon (its tile).
Where many contacts carry small forces, bonded voids sit close together in force space,
and the pair correlation at small |h| counts them. This module splits the pair counts of
the radial g2 (the ordered pairs per annulus of :class:`~.g2.PairCorrelation`) into

* ``bonded``: ordered pairs of voids that share an edge of the planar network;
* ``same_tile``: ordered pairs of voids that are corners of one tile (bonded pairs
  included: a tile's consecutive corners are bonded);

so that ``bonded / total`` is the fraction of the pairs at |h| that the tiling's topology
puts there. A pair potential of the vertices knows nothing of this topology; where the
fraction is large, g2 at that |h| measures the force distribution P(|f|), not an
interaction between independent vertices (docs/theory.md).

Distances are taken from the tiles' own polygons (``ForceTiling.tile_vertices``, one
unwrapped copy), so no periodic image enters. A pair of voids that appears on several
tiles is counted once, at its smallest distance.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np

from forcespace.errors import DataFormatError
from forcespace.results import Provenance, Result

EDGE_FORCE_QUANTILES = (0.1, 0.25, 0.5, 0.75, 0.9)


@dataclasses.dataclass(frozen=True)
class TopologicalPairs(Result):
    """Pair counts of the radial g2, split by the tiling's topology (module docstring).

    ``total``, ``bonded``, ``same_tile`` (n_r,): ordered pairs per annulus of ``r_edges``
    summed over the frames; ``edge_force_quantiles`` (5,): |f| of the network's edges at
    the quantiles ``EDGE_FORCE_QUANTILES`` [force_scale], the bond lengths in force space.
    """

    SCHEMA_VERSION: ClassVar[int] = 1

    r_edges: np.ndarray
    total: np.ndarray
    bonded: np.ndarray
    same_tile: np.ndarray
    n_frames: int
    edge_force_quantiles: np.ndarray
    provenance: Provenance = dataclasses.field(default_factory=Provenance)

    @property
    def bonded_fraction(self) -> np.ndarray:
        """bonded / total per annulus (NaN where no pair was counted)."""
        return _ratio(self.bonded, self.total)


def _ratio(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    b = np.asarray(b, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(b > 0, np.asarray(a, dtype=float) / b, np.nan)


def _unique_pairs(i: np.ndarray, j: np.ndarray, d: np.ndarray, n: int) -> np.ndarray:
    """Distances of the distinct unordered pairs (i != j), the smallest where repeated."""
    lo, hi = np.minimum(i, j), np.maximum(i, j)
    keep = lo != hi
    key = lo[keep].astype(np.int64) * n + hi[keep]
    d = d[keep]
    order = np.lexsort((d, key))
    key, d = key[order], d[order]
    first = np.ones(key.size, dtype=bool)
    first[1:] = key[1:] != key[:-1]
    return d[first]


def tile_pair_distances(tiling: Any) -> tuple[np.ndarray, np.ndarray]:
    """(bonded, same_tile) distances |h_i - h_j| of one tiling's distinct void pairs.

    ``tiling`` needs ``n_v``, ``tile_offsets``, ``tile_faces`` and ``tile_vertices``
    (a :class:`~forcespace.tiling.build.ForceTiling`).
    """
    offsets = np.asarray(tiling.tile_offsets, dtype=np.int64)
    faces = np.asarray(tiling.tile_faces, dtype=np.int64)
    verts = np.asarray(tiling.tile_vertices, dtype=float)
    n = int(tiling.n_v)
    sizes = np.diff(offsets)
    node = np.repeat(np.arange(sizes.size), sizes)
    idx = np.arange(faces.size)
    nxt = np.where(idx + 1 == offsets[node + 1], offsets[node], idx + 1)
    bond_d = np.linalg.norm(verts[nxt] - verts[idx], axis=1)
    bonded = _unique_pairs(faces[idx], faces[nxt], bond_d, n)
    si, sj, sd = [], [], []
    for size in np.unique(sizes):
        if size < 2:
            continue
        start = offsets[:-1][sizes == size]
        rows = start[:, None] + np.arange(size)[None, :]
        a, b = np.triu_indices(int(size), 1)
        si.append(faces[rows[:, a]].ravel())
        sj.append(faces[rows[:, b]].ravel())
        sd.append(np.linalg.norm(verts[rows[:, a]] - verts[rows[:, b]], axis=-1).ravel())
    if not si:
        return bonded, np.zeros(0)
    same = _unique_pairs(np.concatenate(si), np.concatenate(sj), np.concatenate(sd), n)
    return bonded, same


def topological_pairs(tilings: Sequence[Any], correlation: Any) -> TopologicalPairs:
    """Split ``correlation``'s radial pair counts by the topology of ``tilings``.

    ``tilings`` must be the frames ``correlation`` was measured on, in order (their
    N_v are checked against ``correlation.n_v``).
    """
    tilings = list(tilings)
    n_v = np.asarray(correlation.n_v)
    if len(tilings) != int(correlation.n_frames):
        raise DataFormatError(
            f"{len(tilings)} tilings for a pair correlation of {correlation.n_frames} frames"
        )
    found = np.array([int(t.n_v) for t in tilings])
    if not np.array_equal(found, n_v):
        raise DataFormatError("the tilings' N_v differ from the pair correlation's frames")
    edges = np.asarray(correlation.r_edges, dtype=float)
    bonded = np.zeros(edges.size - 1)
    same = np.zeros(edges.size - 1)
    forces = []
    for t in tilings:
        b, s = tile_pair_distances(t)
        bonded += 2 * np.histogram(b, edges)[0]
        same += 2 * np.histogram(s, edges)[0]
        forces.append(np.linalg.norm(np.asarray(t.edge_force, dtype=float), axis=1))
    f = np.concatenate(forces) if forces else np.zeros(0)
    quantiles = np.quantile(f, EDGE_FORCE_QUANTILES) if f.size else np.full(5, np.nan)
    return TopologicalPairs(
        r_edges=edges,
        total=np.asarray(correlation.radial_counts, dtype=float).sum(axis=0),
        bonded=bonded,
        same_tile=same,
        n_frames=len(tilings),
        edge_force_quantiles=np.asarray(quantiles, dtype=float),
        provenance=Provenance.make("topology", None),
    )
