"""Faces (voids) of a periodic planar network: rotation system and face tracing.

METHODS.md 1.4. Each edge e = (i -> j, r_e, n_e) gives two half-edges,
h = 2e (i -> j, r_e, n_e) and its twin 2e + 1 (j -> i, -r_e, -n_e). Around each
vertex the outgoing half-edges are sorted counter-clockwise by atan2(r_y, r_x)
(the rotation system). The face successor is

    next(h) = the outgoing half-edge at head(h) immediately clockwise after twin(h),

so that following ``next`` walks each face counter-clockwise with the face on the
left of every half-edge. Along each walk the image shifts are accumulated:
``n_in(h)`` is the image of h's tail relative to the walk's first vertex; every
face of a cellular embedding is contractible, so the shifts of a face sum to 0,
and Euler's relation on the torus reads V - E + F = 0.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numba import njit

from forcespace.errors import DataFormatError
from forcespace.tiling.network import ForceNetwork

__all__ = ["Faces", "trace_faces"]


@dataclasses.dataclass(frozen=True)
class Faces:
    """The faces of a network; half-edge h = 2e is e forward, 2e + 1 backward."""

    n_faces: int
    face: np.ndarray  # (2E,) int64 face on the left of each half-edge
    next: np.ndarray  # (2E,) int64 face successor
    n_in: np.ndarray  # (2E, 2) int64 image of the tail within its face walk
    ring: np.ndarray  # (2E,) int64 half-edges sorted by (tail, angle): rotation system
    ring_offsets: np.ndarray  # (M + 1,) int64 start of each node's ring


@njit(cache=True)
def _trace(nxt, hshift):  # pragma: no cover - numba
    n_half = nxt.shape[0]
    face = -np.ones(n_half, dtype=np.int64)
    n_in = np.zeros((n_half, 2), dtype=np.int64)
    n_faces = 0
    bad = -1
    for h0 in range(n_half):
        if face[h0] >= 0:
            continue
        c0 = 0
        c1 = 0
        h = h0
        while True:
            face[h] = n_faces
            n_in[h, 0] = c0
            n_in[h, 1] = c1
            c0 += hshift[h, 0]
            c1 += hshift[h, 1]
            h = nxt[h]
            if h == h0:
                break
        if (c0 != 0 or c1 != 0) and bad < 0:
            bad = n_faces
        n_faces += 1
    return face, n_in, n_faces, bad


def trace_faces(net: ForceNetwork) -> Faces:
    """Trace all faces of the network's rotation system (METHODS.md 1.4).

    Raises DataFormatError if a face walk does not close in the periodic cell
    (a non-contractible face: the network does not wrap the torus in both
    directions) or if Euler's relation V - E + F = 0 fails.
    """
    n_e = net.n_edges
    m = net.n_nodes
    r = net.branch
    h_tail = np.empty(2 * n_e, dtype=np.int64)
    h_tail[0::2], h_tail[1::2] = net.tail, net.head
    h_vec = np.empty((2 * n_e, 2))
    h_vec[0::2], h_vec[1::2] = r, -r
    h_shift = np.empty((2 * n_e, 2), dtype=np.int64)
    h_shift[0::2], h_shift[1::2] = net.shift, -net.shift
    angle = np.arctan2(h_vec[:, 1], h_vec[:, 0])
    ring = np.lexsort((angle, h_tail))
    offsets = np.zeros(m + 1, dtype=np.int64)
    np.cumsum(np.bincount(h_tail, minlength=m), out=offsets[1:])
    node_of_pos = h_tail[ring]
    start = offsets[node_of_pos]
    deg = offsets[node_of_pos + 1] - start
    prev_in_ring = np.empty(2 * n_e, dtype=np.int64)
    # clockwise predecessor in each node's counter-clockwise ring (cyclic)
    prev_in_ring[ring] = ring[start + (np.arange(2 * n_e) - start - 1) % deg]
    twin = np.arange(2 * n_e) ^ 1
    nxt = prev_in_ring[twin]
    face, n_in, n_faces, bad = _trace(nxt, h_shift)
    if bad >= 0:
        raise DataFormatError(
            f"face {bad} of the force network does not close on the torus: the network "
            "does not wrap the periodic cell in both directions (too few interactions?)"
        )
    euler = m - n_e + int(n_faces)
    if euler != 0:
        raise DataFormatError(
            f"Euler's relation fails on the torus: V - E + F = {m} - {n_e} + {n_faces} = "
            f"{euler} != 0 (non-planar or non-cellular network)"
        )
    return Faces(
        n_faces=int(n_faces), face=face, next=nxt, n_in=n_in, ring=ring, ring_offsets=offsets
    )
