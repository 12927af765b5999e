"""The three estimators of mu*: ideal gas, agreement where the paper's is reliable, failure."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from forcespace.errors import ParameterError
from forcespace.freeenergy.curve import (
    FreeEnergyCurve,
    FreeEnergyParams,
    calibrate_f_p_star,
    free_energy,
    reweight,
)
from forcespace.freeenergy.ideal import ideal_mu_star
from forcespace.freeenergy.mechanical import fit_p_ex
from forcespace.freeenergy.npt import npt_f_p_star
from forcespace.freeenergy.uniform import UniformSampling, scaling_fit
from forcespace.montecarlo.box import box_area
from forcespace.montecarlo.energy import du_dmu, total_energy
from forcespace.potential.analytic import gaussian_potential, zero_potential

IDEAL = ideal_mu_star(6.5e-4, 15.0)


@pytest.fixture(scope="module")
def ideal_curve() -> FreeEnergyCurve:
    params = FreeEnergyParams(
        n_v=200, paper_n_v=(50, 100), paper_n_mc=(50, 50), paper_fit_n_v=(100,),
        mechanical_mu=(0.30, 0.36, 0.42), n_sweeps=50, n_tune_sweeps=20,
        npt_sweeps=4000, box_move_every=1, box_moves_per_sweep=1, record_every=2,
    )  # fmt: skip
    return free_energy(zero_potential(), params)


def test_ideal_gas_every_estimator(ideal_curve: FreeEnergyCurve) -> None:
    est = ideal_curve.estimates()
    assert set(est) == {"mechanical", "npt", "paper"}
    assert est["mechanical"][0] == pytest.approx(IDEAL, abs=1e-8)
    assert est["paper"][0] == pytest.approx(IDEAL, abs=1e-6)
    mu, err = est["npt"]
    assert 0 < err < 2e-3 and abs(mu - IDEAL) < 4 * err
    assert ideal_curve.paper_min_n_eff == 50.0  # every weight is 1
    # 50 configurations are too few for an error bar (METHODS.md 6.2): value kept, flagged
    assert np.isnan(ideal_curve.paper_mu_star_err)
    assert ideal_curve.paper_mu_star_flag == "N_v^3 extrapolation, n_eff ~ 50 < 100"
    assert ideal_curve.method == "mechanical" and ideal_curve.mu_star_flag == ""
    assert ideal_curve.npt.converged and ideal_curve.npt_n_eff > 200
    assert ideal_curve.npt_f_mu.size == ideal_curve.npt_f.size > 10
    np.testing.assert_allclose(ideal_curve.paper_f, ideal_curve.f_ideal, atol=1e-12)
    inside = (ideal_curve.mu >= 0.30) & (ideal_curve.mu <= 0.42)  # the node range
    assert np.all(np.isnan(ideal_curve.mechanical_f[~inside]))
    np.testing.assert_allclose(ideal_curve.mechanical_epsilon[inside], 0.0, atol=1e-9)
    np.testing.assert_allclose(
        ideal_curve.mechanical_f[inside], ideal_curve.f_ideal[inside], atol=1e-6
    )


def test_calibration_and_reweighting(ideal_curve: FreeEnergyCurve) -> None:
    f, _ = calibrate_f_p_star(ideal_curve, 0.33, "mechanical")
    assert f == pytest.approx(1 / box_area(0.33, 15.0), rel=1e-10)
    f_paper, _ = calibrate_f_p_star(ideal_curve, 0.33, "paper")
    assert f_paper == pytest.approx(f, rel=1e-8)
    moved = reweight(ideal_curve, f)
    assert moved.mechanical_mu_star == pytest.approx(0.33, abs=1e-8)
    assert moved.paper_mu_star == pytest.approx(0.33, abs=1e-6)
    # NPT: reweighting to a nearby f' moves the mode to the ideal mu*(f')
    f_near = 6.5e-4 * 1.03
    near = reweight(ideal_curve, f_near)
    assert abs(near.npt_mu_star - ideal_mu_star(f_near, 15.0)) < 4 * near.npt_mu_star_err
    assert near.npt_n_eff < ideal_curve.npt_n_eff
    # ... and to a far one (exact mu* 0.4000) it has no overlap: NaN, not 0.3637 +- 0.0005
    far = reweight(ideal_curve, 8.466e-4)
    assert np.isnan(far.npt_mu_star) and np.isnan(far.npt_mu_star_err) and far.npt_n_eff < 50
    assert far.mechanical_mu_star == pytest.approx(ideal_mu_star(8.466e-4, 15.0), abs=1e-8)
    with pytest.raises(ParameterError, match="calibrate"):
        calibrate_f_p_star(ideal_curve, 0.2, "mechanical")


def test_calibrated_run_reaches_target() -> None:
    params = FreeEnergyParams(
        n_v=40, estimators=("mechanical",), mechanical_mu=(0.3, 0.4), n_sweeps=10,
        n_tune_sweeps=0, record_every=2, calibrate_mu=0.32,
    )  # fmt: skip
    curve = free_energy(zero_potential(), params)
    assert curve.calibrated and curve.mu_star == pytest.approx(0.32, abs=1e-9)
    assert curve.f_p_star == pytest.approx(1 / box_area(0.32, 15.0), rel=1e-9)


def test_du_dmu_is_finite_difference_of_energy() -> None:
    v = gaussian_potential(1.0, 2.0, 8.0, spacing=0.1)
    s = np.random.default_rng(4).random((120, 2))
    for mu in (0.3, 0.4):
        h = 1e-6
        fd = (total_energy(s, mu + h, 15.0, v) - total_energy(s, mu - h, 15.0, v)) / (2 * h)
        assert du_dmu(s, mu, 15.0, v) == pytest.approx(fd, rel=1e-4)


def test_estimators_agree_where_paper_is_reliable() -> None:
    """N_v = 64, a soft Gaussian: n_eff > 100 and the three mu* agree within errors."""
    v = gaussian_potential(0.5, 2.0, 8.0, spacing=0.1)
    params = FreeEnergyParams(
        n_v=64, mu_grid=tuple(np.round(np.linspace(0.27, 0.45, 7), 3)), paper_n_v=(64,),
        paper_n_mc=(3000,), paper_fit_n_v=(64,), mechanical_mu=(0.27, 0.33, 0.39, 0.45),
        n_sweeps=1000, n_tune_sweeps=100, npt_sweeps=4000, box_move_every=1, record_every=5,
    )  # fmt: skip
    curve = free_energy(v, params)
    assert curve.paper_min_n_eff > params.paper_n_eff_threshold == 100
    assert curve.mu_star_flag == curve.paper_mu_star_flag == curve.npt_mu_star_flag == ""
    est = curve.estimates()
    assert est["mechanical"][0] < IDEAL - 0.02  # a real shift from the ideal gas
    for a in est:
        for b in est:
            (ma, ea), (mb, eb) = est[a], est[b]
            assert abs(ma - mb) < 4 * np.hypot(ea, eb), (a, b, est)


@pytest.mark.slow
def test_paper_estimator_biased_at_large_n() -> None:
    """N_v = 512: n_eff ~ 2 and eps_hat exceeds the TI value by tens of its own errors."""
    n = 512
    v = gaussian_potential(0.5, 2.0, 8.0, spacing=0.1)
    params = FreeEnergyParams(
        n_v=n, estimators=("paper", "mechanical"), mu_grid=(0.33, 0.39), paper_n_v=(n,),
        paper_n_mc=(200,), paper_fit_n_v=(n,), mechanical_mu=(0.1, 0.15, 0.2, 0.27, 0.33, 0.39),
        mechanical_degree=3, n_sweeps=400, n_tune_sweeps=100, record_every=5,
    )  # fmt: skip
    curve = free_energy(v, params)
    fit = fit_p_ex(curve.mechanical, 3)
    assert curve.paper.n_eff.max() < 10
    for k, mu in enumerate((0.33, 0.39)):
        ti, ti_err = float(fit.epsilon(mu, n)), fit.epsilon_std(mu, n)
        eps, err = curve.paper.epsilon[0, k], curve.paper.epsilon_err[0, k]
        assert eps - ti > 10 * np.hypot(err, ti_err)


def test_scaling_fit_recovers_cubic_law() -> None:
    mu = np.array([0.3, 0.35, 0.4])
    sizes = np.array([128, 256, 512])
    e_true = np.array([1e-6, 2e-6, 3e-6])
    eps = sizes[:, None].astype(float) ** 3 * e_true[None, :]
    sampling = UniformSampling(
        n_v=sizes, n_mc=np.full(3, 100), mu=mu, sigma=15.0, pair_counting="once",
        epsilon=eps, epsilon_err=0.01 * eps, n_eff=np.full((3, 3), 100.0),
        energy_mean=eps, energy_std=eps, checkpoints=np.array([10.0]),
        epsilon_running=eps[..., None],
    )  # fmt: skip
    fit = scaling_fit(sampling, (256, 512), 3000)
    np.testing.assert_allclose(fit.e, e_true, rtol=1e-12)
    np.testing.assert_allclose(fit.epsilon_phys, 3000**3 * e_true, rtol=1e-12)
    np.testing.assert_allclose(fit.exponent, 3.0, rtol=1e-10)
    with pytest.raises(ParameterError, match="paper_fit_n_v"):
        scaling_fit(sampling, (1024,), 3000)


def test_save_load_and_validation(ideal_curve: FreeEnergyCurve, tmp_path: Path) -> None:
    back = FreeEnergyCurve.load(ideal_curve.save(tmp_path / "fe.h5"))
    assert back.params == ideal_curve.params
    np.testing.assert_equal(back.estimates(), ideal_curve.estimates())  # NaN == NaN here
    assert back.paper_mu_star_flag == ideal_curve.paper_mu_star_flag != ""
    np.testing.assert_array_equal(back.paper.epsilon, ideal_curve.paper.epsilon)
    np.testing.assert_array_equal(back.npt.area, ideal_curve.npt.area)
    with pytest.raises(ParameterError, match="paper_fit_n_v"):
        FreeEnergyParams(paper_fit_n_v=(2000,))
    with pytest.raises(ParameterError, match="estimators"):
        FreeEnergyParams(estimators=("magic",))
    with pytest.raises(ParameterError, match="mu_grid"):
        FreeEnergyParams(mu_grid=(0.4, 0.3))
    with pytest.raises(ParameterError, match="calibrate_with"):
        FreeEnergyParams(estimators=("npt",), calibrate_mu=0.3)


def test_npt_calibration_by_reweighting(ideal_curve: FreeEnergyCurve) -> None:
    target = ideal_mu_star(6.5e-4 * 0.98, 15.0)
    f, n_eff = npt_f_p_star(ideal_curve.npt, target)
    assert n_eff >= 50
    assert f == pytest.approx(6.5e-4 * 0.98, rel=0.01)


def test_workers_do_not_change_the_result() -> None:
    v = gaussian_potential(0.5, 2.0, 8.0, spacing=0.2)
    params = FreeEnergyParams(
        n_v=24, estimators=("paper", "mechanical"), mu_grid=(0.3, 0.36, 0.42),
        paper_n_v=(24,), paper_n_mc=(20,), paper_fit_n_v=(24,), mechanical_mu=(0.3, 0.42),
        n_sweeps=10, n_tune_sweeps=5, record_every=2,
    )  # fmt: skip
    one = free_energy(v, params)
    two = free_energy(v, params, n_workers=2)
    np.testing.assert_array_equal(one.paper.epsilon, two.paper.epsilon)
    np.testing.assert_array_equal(one.mechanical.du_dmu, two.mechanical.du_dmu)


def test_a_calibration_that_misses_its_target_is_flagged(ideal_curve: FreeEnergyCurve) -> None:
    """calibrate_grid checks that the calibrated mu* at the calibration point is its
    target: the f_p* solving f'(target) = 0 need not make the target the minimum. Here
    the paper route's epsilon is tilted (its slope at 0.33 is not the samples'), so the
    f_p* read from it puts the reweighted minimum elsewhere, and every point is flagged;
    the mechanical route hits 0.33 and is not."""
    import dataclasses

    from forcespace.freeenergy.calibrate import CalibrationParams, calibrate_grid
    from forcespace.suspension.summary import SimulatedRheology

    numbers = {
        f.name: 1.0
        for f in dataclasses.fields(SimulatedRheology)
        if f.type in ("float", float) and f.name not in ("phi", "sigma", "mu")
    }
    sim = SimulatedRheology(phi=0.78, sigma=100.0, mu=0.33, **numbers)
    tilted = dataclasses.replace(
        ideal_curve,
        paper_epsilon_phys=ideal_curve.paper_epsilon_phys + 400.0 * ideal_curve.mu,
    )
    cal = calibrate_grid([ideal_curve] * 2, [sim, sim], CalibrationParams(), [tilted] * 2)
    assert cal.mu_star[0] == pytest.approx(0.33, abs=1e-8)
    assert "calibration missed" not in cal.mu_star_flag[0]
    assert abs(cal.paper_mu_star[0] - 0.33) > 0.005
    assert all("calibration missed: mu* = " in f for f in cal.paper_mu_star_flag)


@pytest.mark.parametrize(
    ("nodes", "added"),
    [((0.45, 0.5, 0.55), (0.35, 0.4)), ((0.2, 0.25), (0.3, 0.35, 0.45, 0.55))],
)
def test_mechanical_nodes_are_extended_until_they_bracket_the_root(nodes, added) -> None:
    """The ideal gas's mu* (0.3572) below or above the given nodes: nodes are added on the
    root's side, two a round at 2^k node spacings, until it is inside; with no extension
    it is NaN, flagged."""
    params = FreeEnergyParams(
        n_v=30, estimators=("mechanical",), mechanical_mu=nodes, n_sweeps=10,
        n_tune_sweeps=5, record_every=2,
    )  # fmt: skip
    curve = free_energy(zero_potential(), params)
    assert tuple(np.round(curve.mechanical.mu, 6)) == tuple(sorted(nodes + added))
    assert curve.mechanical_mu_star == pytest.approx(IDEAL, abs=1e-9)
    assert curve.mechanical_mu_star_flag == ""
    fixed = free_energy(zero_potential(), params.replace(mechanical_extend=0))
    assert tuple(fixed.mechanical.mu) == nodes
    assert np.isnan(fixed.mechanical_mu_star)
    side = "below" if nodes[0] > IDEAL else "above"
    assert fixed.mechanical_mu_star_flag.endswith(f"(mu* {side})")


def test_a_root_where_h_falls_is_a_maximum_of_f_not_mu_star() -> None:
    """h(mu) = 1/A - f_p* - p_ex with p_ex = 4e4/A^3 (x_scale 1) crosses zero upwards near
    the ideal gas's 0.357 (a minimum of f) and downwards at 1/A = 0.005, mu = 0.728 (a
    maximum). On nodes [0.6, 0.85] only the maximum is inside: no mu*, the minimum lies
    below (where the extension looks); on [0.3, 0.85] mu* is the minimum."""
    from scipy.optimize import brentq

    from forcespace.freeenergy.mechanical import PexFit, mechanical_estimate, root_side

    def fit(lo: float) -> PexFit:
        return PexFit(np.array([4e4, 0.0]), np.zeros((2, 2)), 15.0, 1.0, lo, 0.85)

    star, _, flag = mechanical_estimate(fit(0.6), 6.5e-4, 15.0)
    assert np.isnan(star) and flag.endswith("(mu* below)")
    assert root_side(fit(0.6), 6.5e-4, 15.0) == -1
    star, _, flag = mechanical_estimate(fit(0.3), 6.5e-4, 15.0)
    x = brentq(lambda x: x - 6.5e-4 - 4e4 * x**3, 1e-4, 2e-3)  # 1/A at the minimum
    assert flag == "" and star == pytest.approx(1 / np.sqrt(1 + 1 / (x * 225)), abs=1e-9)
    assert root_side(fit(0.3), 6.5e-4, 15.0) == 0
