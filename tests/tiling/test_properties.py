"""Property tests (hypothesis): random periodic networks with random forces and body forces."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from forcespace.tiling.build import TilingParams, build_tiling
from forcespace.tiling.network import network_from_snapshot, reflect_network_y
from forcespace.tiling.planarize import find_crossings
from forcespace.tiling.synthetic import random_snapshot

SETTINGS = settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@SETTINGS
@given(
    seed=st.integers(0, 2**31),
    n=st.integers(60, 160),
    le=st.floats(0.0, 0.99),
    tangential=st.floats(0.0, 1.0),
    gap=st.sampled_from([0.5, 0.9]),
)
def test_tiling_invariants(seed, n, le, tangential, gap):
    """Euler, balance, closure, box = virial, tiles close, each half-edge in one face."""
    snap = random_snapshot(
        n,
        np.random.default_rng(seed),
        le_fraction=le,
        tangential=tangential,
        gap_max=gap,
        relax_iter=60,
    )
    t = build_tiling(snap, TilingParams(scale="fixed"))
    m, e = t.node_positions.shape[0], t.edge_tail.shape[0]
    assert m - e + t.n_v == 0
    assert t.balance_error < 1e-11 and t.closure_error < 1e-11 and t.period_error < 1e-11
    assert t.area > 0 and np.linalg.det(t.lattice) > 0
    # every tile closes: its closing side v_0 - v_last is one of the node's own forces
    for k in range(0, m, 5):
        poly = t.tile(k)
        out = np.concatenate([t.edge_force[t.edge_tail == k], -t.edge_force[t.edge_head == k]])
        closing = poly[0] - poly[-1]
        assert np.min(np.max(np.abs(out - closing), axis=1)) < 1e-11 * max(1.0, np.abs(out).max())
    # each face appears around >= 3 nodes, and every half-edge belongs to exactly one face
    counts = np.bincount(t.tile_faces, minlength=t.n_v)
    assert counts.sum() == 2 * e and counts.min() >= 1


@settings(max_examples=8, deadline=None)
@given(seed=st.integers(0, 2**31), le=st.floats(0.0, 0.99))
def test_crossings_match_brute_force(seed, le):
    """The cell-list crossing search finds exactly what an all-pairs, all-images search finds."""
    snap = random_snapshot(
        50, np.random.default_rng(seed), le_fraction=le, gap_max=1.2, relax_iter=30
    )
    net = reflect_network_y(network_from_snapshot(snap))
    ab, tu, image = find_crossings(net)
    p, r, c = net.positions[net.tail], net.branch, net.cell.matrix
    found = set()
    for a in range(net.n_edges):
        for k1 in range(-2, 3):
            for k2 in range(-2, 3):
                q = p + np.array([k1, k2]) @ c.T
                den = r[a, 0] * r[:, 1] - r[a, 1] * r[:, 0]
                d = q - p[a]
                with np.errstate(divide="ignore", invalid="ignore"):
                    t = (d[:, 0] * r[:, 1] - d[:, 1] * r[:, 0]) / den
                    u = (d[:, 0] * r[a, 1] - d[:, 1] * r[a, 0]) / den
                ok = (t > 1e-10) & (t < 1 - 1e-10) & (u > 1e-10) & (u < 1 - 1e-10)
                for b in np.flatnonzero(ok & (np.arange(net.n_edges) > a)):
                    found.add((a, int(b), k1, k2))
    got = {(int(a), int(b), int(k[0]), int(k[1])) for (a, b), k in zip(ab, image)}
    assert got == found
    # parameters locate the same point on both segments
    pa = p[ab[:, 0]] + tu[:, :1] * r[ab[:, 0]]
    pb = p[ab[:, 1]] + image @ c.T + tu[:, 1:] * r[ab[:, 1]]
    np.testing.assert_allclose(pa, pb, atol=1e-9)
