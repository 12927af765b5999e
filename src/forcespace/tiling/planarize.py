"""Planarization of a periodic force network with virtual crossing vertices.

The straight-segment drawing of a lubrication-range network on the torus is in
general not planar (METHODS.md 1.3). Each proper crossing of segments (i, j) and
(k, l) gets a virtual vertex X at the intersection; the two edges are replaced by
(i, X), (X, j) carrying f_ij and (k, X), (X, l) carrying f_kl. X is balanced
automatically, the collinear pieces leave the virial sum r (x) f unchanged, the
height periods are unchanged, and each crossing adds one void (V+1, E+2, F+1).

Candidate pairs come from a cell list over the edge midpoints in the reduced
lattice basis: two segments of lengths l_a, l_b can only cross if their midpoints
are closer than (l_a + l_b)/2 <= l_max, so with bins of at least l_max (in plane
distance) only the 3 x 3 neighbouring bins need testing. Cells too small for three
bins per direction fall back to all pairs and all images around the nearest one.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from forcespace.tiling.network import ForceNetwork

__all__ = ["find_crossings", "planarize"]

_EPS = 1e-10  # crossings this close to a segment end (relative) are shared endpoints


@njit(cache=True)
def _cross_test(px, py, rx, ry, qx, qy, sx, sy):  # pragma: no cover - numba
    """Parameters (t, u) of a proper crossing of P + t r and Q + u s, or (-1, -1)."""
    denom = rx * sy - ry * sx
    norm = (rx * rx + ry * ry) * (sx * sx + sy * sy)
    if denom * denom <= 1e-24 * norm:
        return -1.0, -1.0
    dx = qx - px
    dy = qy - py
    t = (dx * sy - dy * sx) / denom
    u = (dx * ry - dy * rx) / denom
    if _EPS < t < 1.0 - _EPS and _EPS < u < 1.0 - _EPS:
        return t, u
    return -1.0, -1.0


@njit(cache=True)
def _crossings_kernel(start, vec, mid_s, mid_u, red, n1, n2, brute, capacity):  # pragma: no cover
    """Crossing pairs (a, b, t, u, k1, k2): segment a meets segment b shifted by k @ red.T.

    ``mid_s``: midpoints' reduced fractional coordinates wrapped to [0, 1) (binning);
    ``mid_u``: the same unwrapped (images relative to the stored segments).
    """
    n_edges = start.shape[0]
    out_ab = np.empty((capacity, 2), dtype=np.int64)
    out_tu = np.empty((capacity, 2), dtype=np.float64)
    out_k = np.empty((capacity, 2), dtype=np.int64)
    count = 0
    half = np.empty(n_edges)
    for a in range(n_edges):
        half[a] = 0.5 * np.sqrt(vec[a, 0] ** 2 + vec[a, 1] ** 2)
    # cell list (only used when not brute)
    nb = n1 * n2
    bin_of = np.empty(n_edges, dtype=np.int64)
    counts = np.zeros(nb + 1, dtype=np.int64)
    for a in range(n_edges):
        b1 = int(np.floor(mid_s[a, 0] * n1)) % n1
        b2 = int(np.floor(mid_s[a, 1] * n2)) % n2
        bin_of[a] = b1 * n2 + b2
        counts[bin_of[a] + 1] += 1
    for k in range(nb):
        counts[k + 1] += counts[k]
    order = np.empty(n_edges, dtype=np.int64)
    fill = counts[:-1].copy()
    for a in range(n_edges):
        order[fill[bin_of[a]]] = a
        fill[bin_of[a]] += 1
    span = 1 if brute else 0
    for a in range(n_edges):
        if brute:
            lo, hi = a + 1, n_edges
        else:
            lo, hi = 0, 0
        a1 = bin_of[a] // n2
        a2 = bin_of[a] % n2
        n_nb = 1 if brute else 9
        for nbi in range(n_nb):
            if not brute:
                c1 = (a1 + nbi // 3 - 1) % n1
                c2 = (a2 + nbi % 3 - 1) % n2
                c = c1 * n2 + c2
                lo, hi = counts[c], counts[c + 1]
            for idx in range(lo, hi):
                b = idx if brute else order[idx]
                if b <= a:
                    continue
                d0 = mid_u[b, 0] - mid_u[a, 0]
                d1 = mid_u[b, 1] - mid_u[a, 1]
                base0 = -np.rint(d0)
                base1 = -np.rint(d1)
                for k0 in range(-span, span + 1):
                    for k1 in range(-span, span + 1):
                        m0 = base0 + k0
                        m1 = base1 + k1
                        ox = m0 * red[0, 0] + m1 * red[0, 1]
                        oy = m0 * red[1, 0] + m1 * red[1, 1]
                        qx = start[b, 0] + ox
                        qy = start[b, 1] + oy
                        mx = qx + 0.5 * vec[b, 0] - start[a, 0] - 0.5 * vec[a, 0]
                        my = qy + 0.5 * vec[b, 1] - start[a, 1] - 0.5 * vec[a, 1]
                        reach = half[a] + half[b]
                        if mx * mx + my * my > reach * reach:
                            continue
                        t, u = _cross_test(
                            start[a, 0],
                            start[a, 1],
                            vec[a, 0],
                            vec[a, 1],
                            qx,
                            qy,
                            vec[b, 0],
                            vec[b, 1],
                        )
                        if t < 0.0:
                            continue
                        if count < capacity:
                            out_ab[count, 0] = a
                            out_ab[count, 1] = b
                            out_tu[count, 0] = t
                            out_tu[count, 1] = u
                            out_k[count, 0] = int(m0)
                            out_k[count, 1] = int(m1)
                        count += 1
    return out_ab, out_tu, out_k, count


def find_crossings(net: ForceNetwork) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All proper crossings of the network's straight edges on the torus.

    Returns ``(ab, tu, image)``: for crossing c, edge ``ab[c, 0]`` at parameter
    ``tu[c, 0]`` meets the copy of edge ``ab[c, 1]`` translated by the lattice
    vector ``image[c] @ M.T`` (cell basis) at its parameter ``tu[c, 1]``.
    """
    cell = net.cell
    red = cell.reduced()
    start = net.positions[net.tail]
    vec = net.branch
    if net.n_edges < 2:
        z = np.zeros((0, 2), dtype=np.int64)
        return z, np.zeros((0, 2)), z
    mid = start + 0.5 * vec
    mid_u = red.fractional(mid)  # unwrapped: images are relative to the segments as stored
    mid_s = mid_u - np.floor(mid_u)
    l_max = float(np.max(np.hypot(vec[:, 0], vec[:, 1])))
    planes = red.plane_distances
    nbin = np.floor(planes / max(l_max, 1e-300)).astype(np.int64)
    brute = bool(np.any(nbin < 3))
    n1, n2 = (1, 1) if brute else (int(nbin[0]), int(nbin[1]))
    red_m = np.ascontiguousarray(red.matrix)
    capacity = 4 * net.n_edges + 16
    while True:
        ab, tu, k, count = _crossings_kernel(
            np.ascontiguousarray(start),
            np.ascontiguousarray(vec),
            mid_s,
            mid_u,
            red_m,
            n1,
            n2,
            brute,
            capacity,
        )
        if count <= capacity:
            break
        capacity = count
    image = k[:count] @ cell.unimodular.T  # reduced-basis shift -> cell basis
    return ab[:count], tu[:count], image


def planarize(net: ForceNetwork) -> tuple[ForceNetwork, int]:
    """Insert a virtual vertex at every crossing; returns ``(planar network, n_crossings)``.

    Virtual vertices get ``particle = -1``; every piece of an edge keeps the
    edge's force and its ``edge_pair``. The piece shifts are integer differences of
    the images of consecutive points along the edge, so periods are exact.
    """
    ab, tu, image = find_crossings(net)
    n_cross = int(ab.shape[0])
    if n_cross == 0:
        return net, 0
    cell = net.cell
    m0 = net.n_nodes
    vec = net.branch
    point = net.positions[net.tail[ab[:, 0]]] + tu[:, :1] * vec[ab[:, 0]]
    p_x, s_x = cell.wrap_with_shift(point, centred=True)
    node_x = m0 + np.arange(n_cross, dtype=np.int64)
    # events along edges: (edge, parameter, node, image of the node in the edge's frame)
    e_all = np.arange(net.n_edges, dtype=np.int64)
    ev_edge = np.concatenate([e_all, e_all, ab[:, 0], ab[:, 1]])
    ev_par = np.concatenate([np.zeros(net.n_edges), np.ones(net.n_edges), tu[:, 0], tu[:, 1]])
    ev_node = np.concatenate([net.tail, net.head, node_x, node_x])
    ev_img = np.concatenate([np.zeros_like(net.shift), net.shift, s_x, s_x - image])
    order = np.lexsort((ev_par, ev_edge))
    ev_edge, ev_node, ev_img = ev_edge[order], ev_node[order], ev_img[order]
    piece = np.flatnonzero(ev_edge[:-1] == ev_edge[1:])
    parent = ev_edge[piece]
    out = ForceNetwork(
        positions=np.concatenate([net.positions, p_x]),
        cell=cell,
        tail=ev_node[piece],
        head=ev_node[piece + 1],
        shift=ev_img[piece + 1] - ev_img[piece],
        force=net.force[parent],
        particle=np.concatenate([net.particle, -np.ones(n_cross, dtype=np.int64)]),
        edge_pair=net.edge_pair[parent],
    )
    return out, n_cross
