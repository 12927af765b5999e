"""Force tilings: oracles T1, T3, T4, T7-T10 of METHODS.md 1.7, decision 7, tiles."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from forcespace.errors import DataFormatError, ParameterError
from forcespace.tiling.build import TilingParams, build_tiling, build_tilings, rescale_tiling
from forcespace.tiling.synthetic import triangular_snapshot

from .helpers import balanced_copy, random_frame

RAW = TilingParams(scale="fixed")


def _rot(a):
    return np.array([a[1], -a[0]])


def test_euler_closure_and_box_equal_virial_with_le_offset():
    """T1, T3, T4 on a random network, LE offset 0.37 L, O(1) drag."""
    snap = random_frame(le_fraction=0.37)
    t = build_tiling(snap, RAW)
    m, e = t.node_positions.shape[0], t.edge_tail.shape[0]
    assert m - e + t.n_v == 0  # T1 (trace_faces also checks it)
    assert t.closure_error < 1e-12  # T3
    assert t.balance_error < 1e-12  # T2
    # T4: Gamma(a_k) = sigma~^T R a_k and A = Lx Ly det sigma~, recomputed here independently
    lx, ly = t.box_size
    a1, a2 = np.array([lx, 0.0]), np.array([t.le_offset, ly])
    r = t.node_positions[t.edge_head] + t.edge_shift @ np.column_stack([a1, a2]).T
    sig = (r - t.node_positions[t.edge_tail]).T @ t.edge_force / (lx * ly)
    np.testing.assert_allclose(t.sigma_tilde, sig, rtol=1e-12, atol=1e-14)
    g = np.column_stack([sig.T @ _rot(a1), sig.T @ _rot(a2)])
    scale = np.max(np.abs(g))
    assert np.max(np.abs(t.lattice - g)) < 1e-12 * scale
    assert abs(t.area - lx * ly * np.linalg.det(sig)) < 1e-12 * t.area
    np.testing.assert_allclose(t.gamma_x, -lx * sig[1, :], rtol=1e-12)  # (sigma_yx, sigma_yy)
    np.testing.assert_allclose(t.gamma_y, ly * sig[0, :], rtol=1e-12, atol=1e-12 * scale)


def test_paper_box_quantities():
    """P-script, N1-script, mu, rho_v follow the seed SI's definitions from Gamma_x, Gamma_y."""
    t = build_tiling(random_frame(), RAW)
    gxx, gxy = t.gamma_x
    gyx, gyy = t.gamma_y
    assert t.sigma == gyy > 0  # decision 5: reflected so that Gamma_yy > 0
    assert t.pressure == pytest.approx(gyx - gxy) and t.pressure > 0
    assert t.n1 == pytest.approx(gyx + gxy)
    assert t.mu == pytest.approx(2 * gyy / (gyx - gxy))
    assert t.area == pytest.approx(abs(gxx * gyy - gxy * gyx))
    assert t.rho_v == pytest.approx(t.n_v / t.area)
    # Sigma~ = L [[G_yx, G_yy], [-G_xx, -G_xy]] (seed Eq. 1, L = L_x = L_y)
    big = t.sigma_tilde * t.box_size.prod()
    L = t.box_size[0]
    np.testing.assert_allclose(big, L * np.array([[gyx, gyy], [-gxx, -gxy]]), rtol=1e-10)


def test_euler_count_matches_mean_degree():
    """T8: N_v = E - N (+ crossings) on the torus, i.e. N_v/N = z/2 - 1."""
    t = build_tiling(random_frame(), RAW)
    assert t.n_dropped_particles == 0 and t.n_crossings == 0
    assert t.n_v == pytest.approx(t.n_particles * (t.mean_degree / 2 - 1))


def test_planarization_leaves_stress_and_periods_unchanged():
    """T7: with balanced input forces, crossings change neither sigma~ nor the periods."""
    snap = balanced_copy(random_frame(gap_max=1.2, seed=3))
    t = build_tiling(snap, RAW)
    assert t.n_crossings > 10  # the long-range network is not planar
    assert t.drag_correction < 1e-12  # b = 0 on the planar network too: f~ = f
    # sigma~ of the original (non-planar) edge set
    r = np.asarray(snap.branch_vectors) * [1, -1]
    f = np.asarray(snap.pair_force) * [1, -1]
    sig0 = r.T @ f / np.prod(snap.box_size)
    np.testing.assert_allclose(t.sigma_tilde, sig0, rtol=1e-12, atol=1e-13 * np.abs(sig0).max())
    lx, ly = t.box_size
    g = np.column_stack([sig0.T @ _rot([lx, 0]), sig0.T @ _rot([t.le_offset, ly])])
    assert np.max(np.abs(t.lattice - g)) < 1e-11 * np.max(np.abs(g))
    m, e = t.node_positions.shape[0], t.edge_tail.shape[0]
    assert m == t.n_particles + t.n_crossings and m - e + t.n_v == 0


def test_triangular_lattice_regular_hexagons_and_analytic_box():
    """T9: uniform compression of a triangular lattice: regular hexagons, Gamma = L sigma."""
    d, f = 2.0, 0.8
    snap = triangular_snapshot(6, 8, spacing=d, force=f)
    t = build_tiling(snap, RAW)
    n = 48
    lx, ly = t.box_size
    p = n * 1.5 * d * f / (lx * ly)
    np.testing.assert_allclose(t.sigma_tilde, p * np.eye(2), atol=1e-14)
    np.testing.assert_allclose(t.gamma_x, [0.0, -lx * p], atol=1e-12)
    np.testing.assert_allclose(t.gamma_y, [ly * p, 0.0], atol=1e-12)
    assert t.n_v == 2 * n and t.drag_correction < 1e-14
    for k in range(n):
        poly = t.tile(k)
        assert poly.shape == (6, 2)
        sides = np.hypot(*(np.roll(poly, -1, axis=0) - poly).T)
        np.testing.assert_allclose(sides, f, rtol=1e-12)
        centre = poly.mean(axis=0)
        np.testing.assert_allclose(np.hypot(*(poly - centre).T), f, rtol=1e-12)


def test_reflection_flips_only_the_shear_components():
    """T10: y -> -y flips the sign of sigma~_xy and sigma~_yx only."""
    snap = random_frame()
    a = build_tiling(snap, RAW)
    b = build_tiling(snap, RAW.replace(reflect_y=False))
    np.testing.assert_allclose(a.sigma_tilde, b.sigma_tilde * [[1, -1], [-1, 1]], rtol=1e-12)
    assert a.n_v == b.n_v
    assert b.sigma < 0 < a.sigma


def test_tiles_close_and_faces_match_heights():
    """Each tile is its grain's force polygon; its vertices are face heights mod the lattice."""
    t = build_tiling(random_frame(le_fraction=0.6), RAW)
    lat_inv = np.linalg.inv(t.lattice)
    for k in range(0, t.node_positions.shape[0], 7):
        poly = t.tile(k)
        faces = t.tile_faces[t.tile_offsets[k] : t.tile_offsets[k + 1]]
        s = (poly - t.heights[faces]) @ lat_inv.T  # integer lattice translations
        np.testing.assert_allclose(s, np.rint(s), atol=1e-9)
        assert len(set(faces.tolist())) >= 2


def test_sigma_box_scale_per_state_point():
    """Decision 7: one scale per state point, mean Gamma_yy = 15; the raw ratio is kept."""
    s1, s2 = random_frame(seed=1), random_frame(seed=2)
    other = dataclasses.replace(random_frame(seed=4), sigma=50.0)
    tiles = build_tilings([s1, s2, other], TilingParams())
    assert tiles[0].force_scale == tiles[1].force_scale != tiles[2].force_scale
    assert np.mean([tiles[0].sigma, tiles[1].sigma]) == pytest.approx(15.0, rel=1e-12)
    assert tiles[2].sigma == pytest.approx(15.0, rel=1e-12)
    raw = build_tiling(s1, RAW)
    assert tiles[0].stress_ratio == raw.stress_ratio
    assert tiles[0].mu == pytest.approx(raw.mu, rel=1e-12)
    assert tiles[0].area == pytest.approx(raw.area / tiles[0].force_scale ** 2, rel=1e-12)
    assert tiles[0].sigma * tiles[0].force_scale == pytest.approx(raw.sigma, rel=1e-12)
    lx = raw.box_size[1]
    assert raw.stress_ratio == pytest.approx(raw.sigma / (lx * 10.0 / (6 * math.pi)))


def test_imposed_stress_scale_and_bad_params():
    snap = random_frame()
    t = build_tiling(snap, TilingParams(scale="imposed_stress"))
    assert t.force_scale == pytest.approx(10.0 / (6 * math.pi))
    with pytest.raises(ParameterError, match="sigma_box"):
        TilingParams(sigma_box=-1.0)
    with pytest.raises(ParameterError, match="force_scale"):
        rescale_tiling(t, 0.0)
    with pytest.raises(DataFormatError, match="crossing"):
        build_tiling(random_frame(gap_max=1.2, seed=3), RAW.replace(planarize=False))


def test_save_load_roundtrip(tmp_path):
    """A ForceTiling is a Result: it saves and loads unchanged."""
    t = build_tiling(random_frame(n=80, seed=5))
    path = t.save(tmp_path / "tiling.h5")
    back = type(t).load(path)
    np.testing.assert_array_equal(back.heights, t.heights)
    np.testing.assert_array_equal(back.lattice, t.lattice)
    assert back.n_v == t.n_v and back.params == t.params
