"""Stage 4: the effective potential from g2 and its compiled kernels (METHODS.md 5.1)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from forcespace.errors import DataFormatError, ParameterError
from forcespace.potential import (
    EffectivePotential,
    PotentialParams,
    effective_potential,
    gaussian_potential,
    hard_core_potential,
    hard_disk_potential,
    zero_potential,
)
from forcespace.potential.invert import annular_mean, annulus_index
from forcespace.potential.model import fermi_cutoff, hard_core_energy

EDGES = np.linspace(-12.0, 12.0, 241)  # 0.1 bins, as the stage-3 default
CENTRES = 0.5 * (EDGES[1:] + EDGES[:-1])


def synthetic(g2_func, counts=10_000):
    """A stand-in PairCorrelation with g2 = g2_func(hx, hy) on the bin centres."""
    hx, hy = np.meshgrid(CENTRES, CENTRES, indexing="ij")
    g2 = g2_func(hx, hy)
    return SimpleNamespace(
        x_edges=EDGES, y_edges=EDGES, g2=g2, g2_err=np.full_like(g2, 0.01),
        counts=np.full(g2.shape, counts, dtype=np.int64),
    )  # fmt: skip


def lobes(hx, hy, amp=0.3):
    """Radial clustering times a 2-lobed anisotropy peaked along +-(1, 1)/sqrt(2)."""
    r = np.hypot(hx, hy)
    theta = np.arctan2(hy, hx)
    return (1.0 + 2.0 * np.exp(-r)) * (1.0 + amp * np.sin(2.0 * theta))


def test_hard_core_kernel_matches_the_seed_formula():
    v = hard_core_potential()
    r = np.geomspace(0.01, 13.0, 400)
    theta = np.random.default_rng(0).uniform(0, 2 * np.pi, r.size)
    dh = np.column_stack([r * np.cos(theta), r * np.sin(theta)])
    expected = fermi_cutoff(r, 10.0) * hard_core_energy(r, 0.02)
    np.testing.assert_allclose(v.evaluate(dh), expected, rtol=1e-6, atol=1e-8)
    assert v.evaluate(np.array([v.cutoff + 1e-9, 0.0])) == 0.0
    assert v.cutoff == pytest.approx(10.0 + np.log(1e4 - 1) / 3.0)


@pytest.mark.parametrize("make", [hard_core_potential, lambda: gaussian_potential(2.0, 1.5, 9.0)])
def test_gradient_is_the_derivative_of_the_interpolant(make):
    v = make()
    rng = np.random.default_rng(1)
    dh = rng.uniform(-6, 6, (300, 2))
    dh = dh[np.hypot(*dh.T) > 0.05]
    eps = 1e-7
    fd = np.column_stack(
        [(v.evaluate(dh + e) - v.evaluate(dh - e)) / (2 * eps) for e in np.eye(2) * eps]
    )
    np.testing.assert_allclose(v.gradient(dh), fd, rtol=1e-5, atol=1e-6)


def test_gaussian_and_hard_disk_and_zero():
    g = gaussian_potential(2.0, 1.0, 5.0)
    r = np.linspace(0, 4.9, 50)
    np.testing.assert_allclose(
        g.evaluate(np.column_stack([r, 0 * r])), 2 * np.exp(-(r**2) / 2), rtol=2e-4, atol=1e-6
    )
    d = hard_disk_potential(1.5)
    assert np.isinf(d.evaluate([1.0, 1.0])) and d.evaluate([1.1, 1.1]) == 0.0
    assert zero_potential().evaluate(np.zeros((4, 2))).tolist() == [0.0] * 4


def test_ideal_gas_g2_gives_only_the_hard_core():
    v = effective_potential(synthetic(lambda hx, hy: np.ones_like(hx)))
    dh = np.array([[0.03, 0.0], [1.0, 2.0], [-7.0, 3.0], [11.0, 0.5]])
    r = np.hypot(*dh.T)
    np.testing.assert_allclose(
        v.evaluate(dh), fermi_cutoff(r, 10.0) * hard_core_energy(r, 0.02), rtol=1e-6, atol=1e-8
    )


def test_v2_recovers_the_anisotropy_and_its_annular_normalization():
    pc = synthetic(lobes)
    params = PotentialParams(smoothing_bins=0.0)
    v = effective_potential(pc, params)
    # V2 = -ln(g/gbar): the radial clustering cancels, the lobes remain
    hx, hy = np.meshgrid(CENTRES, CENTRES, indexing="ij")
    index = annulus_index(EDGES, EDGES, 0.1)
    g = lobes(hx, hy)
    expected = -np.log(g / annular_mean(g, index))
    np.testing.assert_allclose(v.v2, expected, atol=1e-12)
    # exact normalization: the annular mean of exp(-V2) is 1 (B2 of V2 vanishes)
    np.testing.assert_allclose(annular_mean(np.exp(-v.v2), index), 1.0, atol=1e-12)
    # the lobes are where g2 is high, not mirrored: V lower along (1, 1) than (1, -1)
    a, b = v.evaluate(np.array([[2.0, 2.0], [2.0, -2.0]]))
    assert a < b - 0.4
    # symmetric under h -> -h
    pts = np.random.default_rng(2).uniform(-9, 9, (100, 2))
    np.testing.assert_allclose(v.evaluate(pts), v.evaluate(-pts), atol=1e-12)


def test_symmetrization_and_low_count_clipping():
    def skew(hx, hy):
        return np.where(hx > 0, 2.0, 1.0)

    pc = synthetic(skew)
    counts = pc.counts.copy()
    counts[:, :5] = 0  # an empty strip at the bottom edge
    pc.counts = counts
    g2 = pc.g2.copy()
    g2[:, :5] = 0.0
    pc.g2 = g2
    v = effective_potential(pc, PotentialParams(smoothing_bins=0.0))
    # g(h) and g(-h) are averaged: no left/right asymmetry survives
    np.testing.assert_allclose(v.v2, v.v2[::-1, ::-1], atol=1e-12)
    assert np.all(np.abs(v.v2) <= 5.0 + np.log(1e4))
    assert np.isfinite(v.v2).all()


def test_bad_histograms_are_rejected():
    pc = synthetic(lambda hx, hy: np.ones_like(hx))
    pc.x_edges = np.concatenate([EDGES[:-1], [EDGES[-1] + 0.5]])
    with pytest.raises(DataFormatError, match="uniformly spaced"):
        effective_potential(pc)
    pc = synthetic(lambda hx, hy: np.ones_like(hx))
    pc.x_edges = EDGES + 0.05
    with pytest.raises(DataFormatError, match="symmetric"):
        effective_potential(pc)
    with pytest.raises(ParameterError, match="h_co"):
        PotentialParams(h_co=-1.0)


def test_save_and_load_round_trip(tmp_path):
    v = effective_potential(synthetic(lobes))
    w = EffectivePotential.load(v.save(tmp_path / "v.h5"))
    pts = np.random.default_rng(3).uniform(-12, 12, (200, 2))
    np.testing.assert_array_equal(w.evaluate(pts), v.evaluate(pts))
    assert w.params == v.params and w.kind == "data"


def test_real_pair_correlation_class():
    """effective_potential accepts the stage-3 PairCorrelation of a random point set."""
    g2mod = pytest.importorskip("forcespace.correlation.g2")
    rng = np.random.default_rng(4)
    lattice = np.array([[40.0, 0.0], [0.0, 40.0]])
    frames = [
        SimpleNamespace(heights=rng.random((400, 2)) @ lattice.T, lattice=lattice) for _ in range(3)
    ]
    pc = g2mod.pair_correlation(frames, g2mod.CorrelationParams(n_bootstrap=0))
    v = effective_potential(pc)
    assert np.isfinite(v.table).all()
    # uniform points: V2 is noise of order (counts)^-1/2 where counts are high
    assert np.abs(v.evaluate(np.array([[3.0, 1.0], [-2.0, 4.0]]))).max() < 0.3
