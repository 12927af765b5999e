"""Vertex-gas energies: cell lists against brute force, box derivatives (METHODS.md 5.3, 6.3 B)."""

from __future__ import annotations

import numpy as np
import pytest

from forcespace.montecarlo import (
    box_area,
    box_area_derivative,
    box_derivative_map,
    du_dmu,
    tiling_box,
    total_energy,
    total_energy_reference,
)
from forcespace.montecarlo.cells import build_grid
from forcespace.montecarlo.energy import grid_sums
from forcespace.montecarlo.sample import MonteCarloParams, _box_move, _State, _sweep
from forcespace.potential import gaussian_potential, hard_core_potential, hard_disk_potential

SMOOTH = gaussian_potential(1.0, 2.5, 14.0)  # V(r_c) ~ 2e-7: continuous enough for FD


def test_box_family():
    mu, sigma = 0.37, 15.0
    m = tiling_box(mu, sigma)
    assert np.linalg.det(m) == pytest.approx(box_area(mu, sigma))
    eps = 1e-6
    dm = (tiling_box(mu + eps, sigma) - tiling_box(mu - eps, sigma)) / (2 * eps)
    np.testing.assert_allclose(dm @ np.linalg.inv(m), box_derivative_map(mu), rtol=1e-7)
    assert np.trace(box_derivative_map(mu)) == pytest.approx(box_area_derivative(mu) / box_area(mu))
    # the seed's ideal-gas optimum
    assert 1 / np.sqrt(1 + 1 / (6.5e-4 * 225)) == pytest.approx(0.3572, abs=5e-5)


@pytest.mark.parametrize("mu", [0.3, 0.45, 0.6, 0.85])
@pytest.mark.parametrize("counting", ["once", "seed_double"])
def test_cell_list_energy_equals_all_images_sum(mu, counting):
    """Includes boxes whose shortest vector is below 2 r_c (several images, self-images)."""
    s = np.random.default_rng(int(mu * 100)).random((30, 2))
    ref = total_energy_reference(s, mu, 15.0, SMOOTH, counting)
    assert total_energy(s, mu, 15.0, SMOOTH, counting) == pytest.approx(ref, rel=1e-12)
    if counting == "once":
        single = total_energy_reference(s, mu, 15.0, SMOOTH, "seed_double") / 2
        assert ref == pytest.approx(single, rel=1e-14)


@pytest.mark.parametrize("mu", [0.35, 0.7])
def test_du_dmu_equals_reference_and_finite_difference(mu):
    s = np.random.default_rng(5).random((25, 2))
    g = du_dmu(s, mu, 15.0, SMOOTH)
    assert g == pytest.approx(total_energy_reference(s, mu, 15.0, SMOOTH, gradient=True), rel=1e-10)
    d = 1e-5
    fd = (total_energy(s, mu + d, 15.0, SMOOTH) - total_energy(s, mu - d, 15.0, SMOOTH)) / (2 * d)
    # the table is C0 (piecewise bilinear): pairs crossing a cell edge make FD differ at O(d)
    assert g == pytest.approx(fd, rel=2e-4)


def test_seed_potential_energy_matches_reference_at_its_density():
    """The hard-core potential of the seed, 300 vertices in a quarter-size box."""
    s = np.random.default_rng(6).random((300, 2))
    v = hard_core_potential()
    ref = total_energy_reference(s, 0.6, 15.0, v)
    assert total_energy(s, 0.6, 15.0, v) == pytest.approx(ref, rel=1e-10)


def test_hard_disk_overlap_is_infinite():
    v = hard_disk_potential(2.0)
    s = np.array([[0.5, 0.5], [0.5, 0.51]])  # |h| ~ 0.45 at mu = 0.35
    assert np.isinf(total_energy(s, 0.35, 15.0, v))


@pytest.mark.parametrize("counting", ["once", "seed_double"])
def test_moves_track_the_energy_exactly(counting):
    """Vertex moves update U incrementally; a box move's U equals a recomputation."""
    params = MonteCarloParams(n_vertices=200, mu_init=0.5, pair_counting=counting, mu_step=0.02)
    factor = 1.0 if counting == "once" else 2.0
    rng = np.random.default_rng(7)
    grid = build_grid(rng.random((200, 2)), tiling_box(0.5), SMOOTH.cutoff)
    state = _State(grid, 0.5, factor * grid_sums(grid, SMOOTH)[0])
    accepted = _sweep(state, SMOOTH, params, rng, 0.3, factor)
    assert 0 < accepted < 200
    recomputed = total_energy(state.grid.s, state.mu, 15.0, SMOOTH, counting)
    assert state.energy == pytest.approx(recomputed, rel=1e-10)
    n_accepted = 0
    for _ in range(20):
        n_accepted += _box_move(state, SMOOTH, params, rng, 0.02, factor)
        direct = total_energy(state.grid.s, state.mu, 15.0, SMOOTH, counting)
        assert state.energy == pytest.approx(direct, rel=1e-10)
    assert n_accepted > 0


@pytest.mark.parametrize("mu", [0.3, 0.6])
def test_batched_energies_equal_one_by_one(mu):
    """total_energies reuses one cell geometry; it must equal total_energy bit for bit,
    also when a configuration overflows the first configuration's cell capacity."""
    from forcespace.montecarlo.energy import total_energies

    rng = np.random.default_rng(5)
    pot = gaussian_potential(1.0, 1.0, 4.0)
    batch = rng.random((6, 80, 2))
    batch[3, :40] = 0.5 + 1e-3 * rng.random((40, 2))  # a crowded cell: forces a regrow
    one_by_one = [total_energy(s, mu, 15.0, pot, "seed_double") for s in batch]
    assert np.array_equal(total_energies(batch, mu, 15.0, pot, "seed_double"), one_by_one)
