"""No silent estimator mixing: NaN and a flag where an estimator has no answer.

Cheap, exact inputs: ideal-gas areas drawn from the Gamma law P(A) ~ A^N exp(-N f A)
(what a correct NPT chain samples, METHODS.md 5.2), ideal-gas mechanical samples
(<dU/dmu> = 0 exactly) and hand-made uniform-sampling tables.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest

from forcespace.errors import ParameterError
from forcespace.freeenergy.curve import FreeEnergyCurve, FreeEnergyParams, assemble
from forcespace.freeenergy.ideal import ideal_free_energy, ideal_mu_star
from forcespace.freeenergy.mechanical import (
    MechanicalSamples,
    bracketing_nodes,
    fit_p_ex,
    mechanical_estimate,
    mechanical_mu_star,
)
from forcespace.freeenergy.npt import (
    NptSamples,
    npt_free_energy,
    npt_free_energy_points,
    npt_mu_star,
)
from forcespace.freeenergy.uniform import UniformSampling
from forcespace.plots.freeenergy import plot_free_energy

F0, F1, SIGMA = 6.5e-4, 8.466e-4, 15.0
MU_GRID = tuple(round(0.25 + 0.02 * k, 2) for k in range(11))


def gamma_samples(n_v: int, f: float = F0, size: int = 4000, seed: int = 0) -> NptSamples:
    area = np.random.default_rng(seed).gamma(n_v + 1.0, 1.0 / (n_v * f), size)
    return NptSamples(area, n_v, SIGMA, f, 0.4, 0.5, tau=1.0, converged=True)


def ideal_mechanical(nodes: tuple[float, ...], n_v: int = 200) -> MechanicalSamples:
    m = len(nodes)
    return MechanicalSamples(
        mu=np.array(nodes), n_v=n_v, sigma=SIGMA, du_dmu=np.zeros(m), du_dmu_err=np.zeros(m),
        n_samples=np.full(m, 100), vertex_acceptance=np.ones(m),
    )  # fmt: skip


def uniform_table(n_eff: float, sizes=(100, 200)) -> UniformSampling:
    shape = (len(sizes), len(MU_GRID))
    return UniformSampling(
        n_v=np.array(sizes), n_mc=np.full(len(sizes), 500), mu=np.array(MU_GRID), sigma=SIGMA,
        pair_counting="once", epsilon=np.zeros(shape), epsilon_err=np.full(shape, 0.01),
        n_eff=np.full(shape, n_eff), energy_mean=np.zeros(shape), energy_std=np.zeros(shape),
        checkpoints=np.array([10.0]), epsilon_running=np.zeros((*shape, 1)),
    )  # fmt: skip


def test_npt_reweighting_without_overlap_returns_nan() -> None:
    """Sampled at f = 6.5e-4, asked at 8.466e-4 (exact mu* = 0.4000): no overlap, NaN."""
    samples = gamma_samples(200)
    exact = ideal_mu_star(F1, SIGMA)
    assert exact == pytest.approx(0.4000, abs=1e-4)
    mu, err, n_eff = npt_mu_star(samples, F1)
    assert np.isnan(mu) and np.isnan(err) and 0 < n_eff < 50
    # without the threshold: a value whose error does not cover the truth (the old bug)
    mu_old, err_old, _ = npt_mu_star(samples, F1, min_n_eff=0.0)
    assert abs(mu_old - exact) > 2 * err_old
    # at the sampled f_p* (and nearby) the estimate stands and covers the truth
    for f in (F0, F0 * 1.01):
        mu, err, n_eff = npt_mu_star(samples, f)
        assert n_eff >= 50 and abs(mu - ideal_mu_star(f, SIGMA)) < 4 * err
    # the chain's correlation counts: tau = 100 leaves 40 effective samples of 4000
    correlated = NptSamples(samples.area, 200, SIGMA, F0, 0.4, 0.5, tau=100.0)
    assert np.isnan(npt_mu_star(correlated)[0]) and npt_mu_star(correlated)[2] == 40.0


def test_npt_free_energy_lives_on_its_own_points() -> None:
    """N = 3000: the histogram of A spans ~0.02 in mu, about one grid spacing."""
    samples = gamma_samples(3000)
    on_grid = npt_free_energy(samples, np.array(MU_GRID))
    assert np.isfinite(on_grid).sum() <= 1  # what used to be drawn as a "curve"
    mu, f = npt_free_energy_points(samples)
    assert mu.size > 20 and np.all(np.diff(mu) > 0) and f.min() == 0.0
    assert np.ptp(mu) < 0.03
    exact = ideal_free_energy(mu, F0, SIGMA)
    core = f < 2.0 / 3000  # well-populated bins (within ~2 units of -ln P of the mode)
    np.testing.assert_allclose(f[core], exact[core] - exact.min(), atol=1.0 / 3000)
    assert npt_free_energy_points(samples, F1)[0].size == 0  # no overlap: no points


def test_method_is_calibrate_with_even_when_nan() -> None:
    """Mechanical nodes below the root: its mu* is NaN and stays the primary estimate."""
    params = FreeEnergyParams(n_v=200, mu_grid=MU_GRID, mechanical_mu=(0.25, 0.30))
    npt = gamma_samples(200)
    curve = assemble(params, F0, None, ideal_mechanical((0.25, 0.30)), npt)
    assert curve.method == "mechanical"
    assert np.isnan(curve.mu_star) and np.isnan(curve.mu_star_err)
    assert curve.mu_star_flag == curve.mechanical_mu_star_flag
    assert curve.mu_star_flag.startswith("outside the sampled mu range [0.25, 0.3]")
    assert np.isfinite(curve.npt_mu_star) and curve.npt_mu_star_flag == ""  # not used instead
    # asking for NPT at a far f_p*: NaN with the n_eff reason, not the mechanical value
    moved = assemble(params.replace(calibrate_with="npt"), F1, None, None, npt)
    assert moved.method == "npt" and np.isnan(moved.mu_star)
    assert moved.mu_star_flag.startswith("n_eff = ") and "no overlap" in moved.mu_star_flag
    assert moved.npt_f_mu.size == 0
    # an estimator that did not run cannot be the answer either
    missing = assemble(params.replace(calibrate_with="paper"), F0, None, None, npt)
    assert np.isnan(missing.mu_star) and missing.mu_star_flag == "paper did not run"
    # bracketing nodes: the same route gives the exact ideal-gas root, unflagged
    nodes = bracketing_nodes(ideal_mu_star(F0, SIGMA), 0.05, 4)
    ok = assemble(params.replace(mechanical_mu=nodes), F0, None, ideal_mechanical(nodes), npt)
    assert ok.mu_star == pytest.approx(ideal_mu_star(F0, SIGMA), abs=1e-8)
    assert ok.mu_star_flag == ""


def test_mechanical_root_outside_the_nodes_is_not_extrapolated() -> None:
    fit = fit_p_ex(ideal_mechanical((0.40, 0.45, 0.5)))
    mu, err, flag = mechanical_estimate(fit, F0, SIGMA)
    assert np.isnan(mu) and np.isnan(err)
    assert flag == "outside the sampled mu range [0.4, 0.5] (mu* below)"
    assert np.isnan(mechanical_mu_star(fit, F0, SIGMA)[0])
    mu, _, flag = mechanical_estimate(fit, F0, SIGMA, extrapolate=0.1)
    assert mu == pytest.approx(ideal_mu_star(F0, SIGMA), abs=1e-8)
    assert flag.startswith("extrapolated outside the sampled mu range")


def test_bracketing_nodes() -> None:
    nodes = bracketing_nodes(0.36, 0.06, 5)
    assert nodes == (0.3, 0.33, 0.36, 0.39, 0.42)
    for centre, half, n in ((0.06, 0.2, 7), (0.94, 0.3, 4), (0.5, 0.6, 9)):
        nodes = np.array(bracketing_nodes(centre, half, n))
        assert nodes.size == n and np.all(np.diff(nodes) > 0)
        assert nodes[0] > 0.05 and nodes[-1] < 0.95
        assert nodes[0] < centre < nodes[-1]
        assert nodes[0] == pytest.approx(max(centre - half, 0.05), abs=1e-5)
    for bad in ((0.02, 0.1, 5), (0.4, 0.0, 5), (0.4, 0.1, 1), (0.97, 0.1, 3)):
        with pytest.raises(ParameterError):
            bracketing_nodes(*bad)


@pytest.mark.parametrize(("n_eff", "flagged"), [(1.2, True), (99.0, True), (500.0, False)])
def test_paper_error_is_nan_below_the_n_eff_threshold(n_eff: float, flagged: bool) -> None:
    params = FreeEnergyParams(
        n_v=3000, mu_grid=MU_GRID, paper_n_v=(100, 200), paper_n_mc=(500, 500),
        paper_fit_n_v=(100, 200), calibrate_with="paper", n_resample=20,
    )  # fmt: skip
    curve = assemble(params, F0, uniform_table(n_eff), None, None)
    assert curve.method == "paper" and curve.paper_min_n_eff == n_eff
    assert curve.mu_star == pytest.approx(ideal_mu_star(F0, SIGMA), abs=1e-6)  # value kept
    if flagged:
        assert np.isnan(curve.mu_star_err)
        assert curve.mu_star_flag == f"N_v^3 extrapolation, n_eff ~ {n_eff:.2g} < 100"
    else:
        assert np.isfinite(curve.mu_star_err) and curve.mu_star_flag == ""


def test_new_fields_round_trip_and_npt_is_drawn_on_its_points(tmp_path: Path) -> None:
    params = FreeEnergyParams(n_v=3000, mu_grid=MU_GRID, mechanical_mu=(0.25, 0.30))
    curve = assemble(params, F0, None, ideal_mechanical((0.25, 0.30), 3000), gamma_samples(3000))
    back = FreeEnergyCurve.load(curve.save(tmp_path / "fe.h5"))
    for name in ("mu_star_flag", "mechanical_mu_star_flag", "npt_mu_star_flag", "method"):
        assert getattr(back, name) == getattr(curve, name)
        assert type(getattr(back, name)) is str
    assert back.npt_mu_star_flag == "" and np.isnan(back.mu_star)
    np.testing.assert_array_equal(back.npt_f_mu, curve.npt_f_mu)
    np.testing.assert_array_equal(back.npt_f, curve.npt_f)
    assert back.npt.tau == 1.0 and back.npt.converged is True
    fig, ax = plt.subplots()
    plot_free_energy(back, ax=ax)
    (npt_line,) = [ln for ln in ax.lines if ln.get_label().startswith("npt")]
    np.testing.assert_array_equal(npt_line.get_xdata(), back.npt_f_mu)
    assert npt_line.get_linestyle() == "None" and npt_line.get_marker() == "^"
    (mech,) = [ln for ln in ax.lines if ln.get_label().startswith("mechanical")]
    assert "(flagged)" in mech.get_label()
    plt.close(fig)
