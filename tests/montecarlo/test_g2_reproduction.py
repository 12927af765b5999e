"""The g2 of the sampled gas against its target (seed Fig. 2c; METHODS.md 0.3, 5.1, 5.5).

A purely angular target g2 = 1 + a w(r) cos(2 (theta - 22.5 deg)) is Boltzmann-inverted.
At low density (about 6 partners within the cut-off) the Monte Carlo gas, analysed by
the stage-3 code, must give the target back, with the lobes where they were: not
mirrored about the h_x axis (the transposed-box bug of METHODS.md 0.3) and not
transposed (h_x and h_y swapped). Lobes at +-45 deg, e.g. sin(2 theta), are blind to
the transposition, which maps theta to 90 deg - theta. At 22.5 deg the mirror image
(lobes at -22.5 deg) and the transpose (at 67.5 deg) are both 45 deg away; the lobe
angle is read from the phase of the m = 2 angular mode of g2 on an annulus. At the seed's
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
LOBE_DEG = 22.5  # lobes along 22.5 and 202.5 deg, troughs along 112.5 and 292.5 deg
LOBE = np.deg2rad(LOBE_DEG)


def angular_target() -> SimpleNamespace:
    edges = np.arange(-H_MAX, H_MAX + BIN / 2, BIN)
    c = 0.5 * (edges[1:] + edges[:-1])
    hx, hy = np.meshgrid(c, c, indexing="ij")
    r, th = np.hypot(hx, hy), np.arctan2(hy, hx)
    g2 = 1.0 + 0.5 * (r / (1 + r)) * np.exp(-r / 6) * np.cos(2 * (th - LOBE))
    return SimpleNamespace(
        x_edges=edges, y_edges=edges, g2=g2, g2_err=np.zeros_like(g2),
        counts=np.full(g2.shape, 10**6),
    )  # fmt: skip


def _ring_distance(a: np.ndarray, b: np.ndarray, mask: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a[mask] - b[mask]) ** 2)))


def _ring(pc) -> tuple[np.ndarray, np.ndarray]:
    c = 0.5 * (np.asarray(pc.x_edges)[1:] + np.asarray(pc.x_edges)[:-1])
    hx, hy = np.meshgrid(c, c, indexing="ij")
    r = np.hypot(hx, hy)
    return (r > 2.5) & (r < 5.5), np.arctan2(hy, hx)


def lobe_angle(g: np.ndarray, ring: np.ndarray, theta: np.ndarray) -> tuple[float, float]:
    """(angle in degrees, modulo 180, amplitude) of the m = 2 angular mode on the ring."""
    z = np.sum((g[ring] - g[ring].mean()) * np.exp(2j * theta[ring])) / ring.sum()
    return float(np.rad2deg(np.angle(z)) / 2), 2 * float(abs(z))


def test_target_changes_under_mirror_and_transposition():
    """The test below has power only if the target changes under both maps."""
    target = angular_target()
    ring, theta = _ring(target)
    g = target.g2
    assert lobe_angle(g, ring, theta)[0] == pytest.approx(LOBE_DEG, abs=1.0)
    assert lobe_angle(g.T, ring, theta)[0] == pytest.approx(90 - LOBE_DEG, abs=1.0)  # h_x <-> h_y
    assert lobe_angle(g[:, ::-1], ring, theta)[0] == pytest.approx(-LOBE_DEG, abs=1.0)
    sin_lobes = 1.0 + np.sin(2 * theta)  # the old target's pattern: transposition-blind
    assert _ring_distance(sin_lobes, sin_lobes.T, ring) < 1e-12


def test_sampled_g2_reproduces_the_target_lobes_not_mirrored_not_transposed():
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
    assert cmp.distance < cmp.mirrored_distance
    ring, theta = _ring(sampled)
    g_s, g_t = np.asarray(sampled.g2), np.asarray(target.g2)
    g_s = 0.5 * (g_s + g_s[::-1, ::-1])  # h -> -h, as compare_g2 does
    assert _ring_distance(g_s, g_t, ring) < _ring_distance(g_s, g_t.T, ring)
    # the lobes where the target has them: 45 deg from the transpose and the mirror image
    angle, amplitude = lobe_angle(g_s, ring, theta)
    assert angle == pytest.approx(LOBE_DEG, abs=10.0)
    assert amplitude == pytest.approx(lobe_angle(g_t, ring, theta)[1], rel=0.25)
