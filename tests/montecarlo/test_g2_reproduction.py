"""The g2 of the sampled gas against its target (seed Fig. 2c; METHODS.md 0.3, 5.1, 5.5).

A purely angular target g2 = 1 + a w(r) sin(2 theta) is Boltzmann-inverted. At low
density (about 6 partners within the cut-off) the Monte Carlo gas, analysed by the
stage-3 code, must give the target back, with the lobes where they were and not
mirrored about the h_x axis (the transposed-box bug of METHODS.md 0.3). At the seed's
density bare inversion does not reproduce g2 (METHODS.md 5.1); a gas of V2 alone is
not even H-stable (bounded, with attractive sectors), which is why the seed adds a
hard core.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from forcespace.montecarlo import MonteCarloParams, monte_carlo
from forcespace.montecarlo.compare import compare_g2, sampled_pair_correlation
from forcespace.potential import PotentialParams, effective_potential

g2mod = pytest.importorskip("forcespace.correlation.g2")

H_MAX, BIN = 6.0, 0.5


def angular_target() -> SimpleNamespace:
    edges = np.arange(-H_MAX, H_MAX + BIN / 2, BIN)
    c = 0.5 * (edges[1:] + edges[:-1])
    hx, hy = np.meshgrid(c, c, indexing="ij")
    r, th = np.hypot(hx, hy), np.arctan2(hy, hx)
    g2 = 1.0 + 0.5 * (r / (1 + r)) * np.exp(-r / 6) * np.sin(2 * th)
    return SimpleNamespace(
        x_edges=edges, y_edges=edges, g2=g2, g2_err=np.zeros_like(g2),
        counts=np.full(g2.shape, 10**6),
    )  # fmt: skip


def test_sampled_g2_reproduces_the_target_lobes_not_mirrored():
    target = angular_target()
    potential = effective_potential(target, PotentialParams(smoothing_bins=0.0, h_co=7.0))
    params = MonteCarloParams(
        n_vertices=40, ensemble="nvt", mu_init=0.3572, n_sweeps=3000, n_tune_sweeps=50,
        record_every=10, n_saved_frames=300, seed=1,
    )  # fmt: skip
    run = monte_carlo(potential, params)
    corr = g2mod.CorrelationParams(
        h_max=H_MAX, bin_width=BIN, radial_max=6.0, lobe_r_max=5.0, n_bootstrap=0
    )
    sampled = sampled_pair_correlation(run, corr)
    cmp = compare_g2(target, sampled, r_min=2.5, r_max=5.5)
    assert cmp.distance < 0.5 * cmp.mirrored_distance
    # quadrant means of g2 on the annulus: lobes along +-(1, 1), troughs along +-(1, -1)
    c = 0.5 * (sampled.x_edges[1:] + sampled.x_edges[:-1])
    hx, hy = np.meshgrid(c, c, indexing="ij")
    ring = (np.hypot(hx, hy) > 2.5) & (np.hypot(hx, hy) < 5.5)
    for sign in (1, -1):
        quadrant = ring & (sign * hx * hy > 0)
        expected = target.g2[quadrant].mean()  # 1.128 and 0.872
        assert sampled.g2[quadrant].mean() == pytest.approx(expected, abs=0.04)


@pytest.mark.slow
def test_iterative_boltzmann_inversion_improves_the_match():
    """At 3x the density bare inversion underestimates the lobes; IBI closes the gap."""
    from forcespace.montecarlo.refine import refine_potential
    from forcespace.potential.invert import potential_from_v2

    target = angular_target()
    params = PotentialParams(smoothing_bins=0.0, h_co=7.0)
    bare = effective_potential(target, params)
    c = 0.5 * (target.x_edges[1:] + target.x_edges[:-1])
    hx, hy = np.meshgrid(c, c, indexing="ij")
    core = 3.0 * np.exp(-(hx**2 + hy**2) / 2)  # keeps the gas H-stable at this density
    start = potential_from_v2(target.x_edges, target.y_edges, bare.v2 + core, params)
    target.g2 = target.g2 * np.exp(-core)  # the low-density g2 of the cored potential
    mc = MonteCarloParams(
        n_vertices=120, ensemble="nvt", mu_init=0.3572, n_sweeps=1500, n_tune_sweeps=50,
        record_every=10, n_saved_frames=150, seed=4,
    )  # fmt: skip
    corr = g2mod.CorrelationParams(
        h_max=H_MAX, bin_width=BIN, radial_max=6.0, lobe_r_max=5.0, n_bootstrap=0
    )
    best, history = refine_potential(start, target, mc, corr, n_iterations=3, alpha=0.6, r_max=5.5)
    assert history.distance.shape == (4,)
    assert history.distance[1:].min() < 0.8 * history.distance[0]
    assert best.kind == "ibi"
