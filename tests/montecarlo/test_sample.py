"""Monte Carlo of the vertex gas: exact ensembles and reproducibility (METHODS.md 5.2, 5.5)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from forcespace.errors import ParameterError
from forcespace.montecarlo import (
    MonteCarloParams,
    MonteCarloRun,
    box_area,
    box_area_derivative,
    du_dmu,
    monte_carlo,
    mu_of_area,
    total_energy,
)
from forcespace.montecarlo.box import tiling_box
from forcespace.montecarlo.cells import build_grid, cell_offsets
from forcespace.montecarlo.energy import grid_sums
from forcespace.montecarlo.sample import box_grid, drift_z
from forcespace.plots.montecarlo import plot_mu_trajectory
from forcespace.potential import gaussian_potential, hard_disk_potential, zero_potential
from forcespace.stats.equilibration import statistical_inefficiency


def thinned(x: np.ndarray, every: int) -> np.ndarray:
    return x[::every]


def chi2_against(samples: np.ndarray, cdf, n_bins: int = 12) -> float:
    """p-value of a chi-square test of ``samples`` in bins of equal expected probability."""
    u = cdf(samples)
    observed = np.bincount(np.minimum((u * n_bins).astype(int), n_bins - 1), minlength=n_bins)
    expected = np.full(n_bins, len(samples) / n_bins)
    return float(stats.chisquare(observed, expected).pvalue)


def test_ideal_gas_area_follows_the_gamma_law():
    """V = 0, NPT: P(A) ~ A^N exp(-N f A), i.e. Gamma(N + 1, scale 1/(N f))."""
    n, f = 10, 6.5e-4
    params = MonteCarloParams(
        n_vertices=n, f_p_star=f, mu_init=0.35, n_sweeps=12_000, n_tune_sweeps=400,
        box_move_every=1, box_moves_per_sweep=1, record_every=1, mu_step=0.05, seed=11,
    )  # fmt: skip
    run = monte_carlo(zero_potential(), params)
    assert 0.2 < run.box_acceptance < 0.7
    law = stats.gamma(a=n + 1, scale=1.0 / (n * f))
    samples = thinned(run.area, 8)
    assert chi2_against(samples, law.cdf) > 1e-3
    # the mean (N+1)/(N f) within 4 standard errors of the thinned samples
    assert abs(samples.mean() - (n + 1) / (n * f)) < 4 * law.std() / np.sqrt(len(samples))
    assert np.all(run.energy == 0.0) and np.all(run.du_dmu == 0.0)


def test_ideal_gas_mu_mode_at_the_seed_size():
    """N = 3000: the mu distribution peaks at mu* = (1 + 1/(f sigma^2))^-1/2 = 0.3572."""
    n, f, sigma = 3000, 6.5e-4, 15.0
    mu_grid = np.linspace(0.33, 0.385, 20001)
    area = sigma**2 * (1 / mu_grid**2 - 1)
    log_p = n * np.log(area) - n * f * area + np.log(2 * sigma**2 / mu_grid**3)
    mode = mu_grid[np.argmax(log_p)]
    assert mode == pytest.approx(0.3572, abs=2e-4)
    p = np.exp(log_p - log_p.max())
    mean_exact = np.sum(mu_grid * p) / np.sum(p)
    params = MonteCarloParams(
        n_vertices=n, f_p_star=f, mu_init=0.3, n_sweeps=1500, n_tune_sweeps=300,
        box_move_every=1, record_every=1, mu_step=0.003, seed=3,
    )  # fmt: skip
    run = monte_carlo(zero_potential(), params)
    mu = run.mu
    sd = np.sqrt(np.sum((mu_grid - mean_exact) ** 2 * p) / np.sum(p))
    assert mu.std() == pytest.approx(sd, rel=0.25)
    assert run.n_eff_mu > 100  # the box walk decorrelates within a few sweeps
    assert abs(mu.mean() - mean_exact) < 4 * sd / np.sqrt(run.n_eff_mu)
    assert abs(mu_of_area(1 / f, sigma) - 0.3572) < 5e-5


def _two_body_run(potential, f, mu_bounds, seed):
    params = MonteCarloParams(
        n_vertices=2, f_p_star=f, mu_init=0.3, mu_min=mu_bounds[0], mu_max=mu_bounds[1],
        n_sweeps=40_000, n_tune_sweeps=500, box_move_every=1, box_moves_per_sweep=1,
        record_every=1, vertex_step=5.0, mu_step=0.05, seed=seed,
    )  # fmt: skip
    return monte_carlo(potential, params)


def _area_cdf(b, f, mu_bounds, sigma=15.0):
    """CDF of P(A) ~ A (A - B) exp(-2 f A) on the A range of (mu_min, mu_max)."""
    a_lo, a_hi = box_area(mu_bounds[1], sigma), box_area(mu_bounds[0], sigma)
    grid = np.linspace(a_lo, a_hi, 20001)
    dens = grid * (grid - b) * np.exp(-2 * f * (grid - a_lo))
    cdf = np.concatenate([[0], np.cumsum(0.5 * (dens[1:] + dens[:-1]) * np.diff(grid))])
    cdf /= cdf[-1]
    return lambda a: np.interp(a, grid, cdf)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("potential", "b_exact"),
    [
        (hard_disk_potential(12.0), np.pi * 12.0**2),
        (gaussian_potential(10.0, 6.0, 12.5), None),
    ],
    ids=["hard_disk", "gaussian"],
)
def test_two_vertices_sample_the_exact_area_law(potential, b_exact):
    """N = 2: exp(-epsilon(A)) = 1 - B/A with B = int (1 - exp(-V)) d^2h (hard disk: pi d^2).

    mu is kept in (0.2, 0.45) so that the cut-off stays below half the shortest box
    vector (one image of the partner, no self-images): then the law is exact.
    """
    f, bounds = 5e-4, (0.2, 0.45)
    if b_exact is None:  # quadrature of the tabulated potential itself
        r = np.linspace(0, potential.cutoff, 4001)[1:]
        theta = np.linspace(0, 2 * np.pi, 64, endpoint=False)
        dh = np.stack([np.outer(r, np.cos(theta)), np.outer(r, np.sin(theta))], axis=-1)
        integrand = (1 - np.exp(-potential.evaluate(dh))).mean(axis=1) * 2 * np.pi * r
        b = float(np.trapezoid(integrand, r))
    else:
        b = b_exact
    run = _two_body_run(potential, f, bounds, seed=5)
    samples = thinned(run.area, 10)
    assert chi2_against(samples, _area_cdf(b, f, bounds)) > 1e-3
    # and the law without the interaction (B = 0) is rejected: the test has power
    assert chi2_against(samples, _area_cdf(0.0, f, bounds)) < 1e-3


def test_nvt_keeps_the_box_and_records_du_dmu():
    v = gaussian_potential(1.0, 1.0, 4.0)
    params = MonteCarloParams(
        n_vertices=300, ensemble="nvt", mu_init=0.5, n_sweeps=20, n_tune_sweeps=5,
        record_every=5, n_saved_frames=2, seed=2,
    )  # fmt: skip
    run = monte_carlo(v, params)
    assert np.all(run.mu == 0.5) and np.isnan(run.box_acceptance)
    assert run.du_dmu[-1] == pytest.approx(du_dmu(run.final_s, 0.5, 15.0, v), rel=1e-10)
    assert run.energy[-1] == pytest.approx(total_energy(run.final_s, 0.5, 15.0, v), rel=1e-10)
    assert run.heights.shape == (2, 300, 2) and run.lattices.shape == (2, 2, 2)
    frame = run.frames()[-1]
    assert np.linalg.det(frame.lattice) == pytest.approx(box_area(0.5))
    assert abs(box_area_derivative(0.5)) > 0


def test_reproducible_and_saved(tmp_path):
    v = gaussian_potential(1.0, 1.0, 4.0)
    params = MonteCarloParams(n_vertices=100, n_sweeps=30, n_tune_sweeps=10, box_move_every=2,
                              record_every=3, seed=9)  # fmt: skip
    a, b = monte_carlo(v, params), monte_carlo(v, params)
    np.testing.assert_array_equal(a.mu, b.mu)
    np.testing.assert_array_equal(a.final_s, b.final_s)
    c = monte_carlo(v, params.replace(seed=10))
    assert not np.array_equal(a.final_s, c.final_s)
    loaded = MonteCarloRun.load(a.save(tmp_path / "mc.h5"))
    np.testing.assert_array_equal(loaded.energy, a.energy)
    assert loaded.params == params


def test_bad_parameters():
    with pytest.raises(ParameterError, match="mu_init"):
        MonteCarloParams(mu_init=1.2)
    with pytest.raises(ParameterError, match="pair_counting"):
        MonteCarloParams(pair_counting="twice")
    with pytest.raises(ParameterError, match="initial_s"):
        monte_carlo(zero_potential(), MonteCarloParams(n_vertices=3), initial_s=np.zeros((2, 2)))


def batch_means_error(x: np.ndarray, n_batches: int = 10) -> float:
    b = x[: len(x) // n_batches * n_batches].reshape(n_batches, -1).mean(axis=1)
    return float(b.std(ddof=1) / np.sqrt(n_batches))


@pytest.mark.slow
def test_same_area_different_shape_gives_the_same_fluid():
    """METHODS.md 5.2: a fluid's excess properties depend on A, not on the box shape.

    Two boxes of the seed family with equal A = 886 (mu = 0.45 at sigma = 15, and
    mu = 0.6 at sigma = 22.3): the mean excess energy <U>/N agrees within errors.
    """
    v = gaussian_potential(2.0, 1.5, 7.0)
    area = box_area(0.45, 15.0)
    sigma2 = np.sqrt(area / (1 / 0.6**2 - 1))
    assert box_area(0.6, sigma2) == pytest.approx(area)
    means, errors = [], []
    for mu, sigma in ((0.45, 15.0), (0.6, sigma2)):
        params = MonteCarloParams(
            n_vertices=250, ensemble="nvt", mu_init=mu, sigma=sigma, n_sweeps=600,
            n_tune_sweeps=100, record_every=2, n_saved_frames=0, seed=8,
        )  # fmt: skip
        u = monte_carlo(v, params).energy / 250
        means.append(u.mean())
        errors.append(batch_means_error(u))
    z = (means[0] - means[1]) / np.hypot(*errors)
    assert abs(z) < 4.0, (means, errors)


def test_ideal_gas_npt_at_n300_samples_the_gamma_law_and_decorrelates_mu():
    """N = 300 with the default box moves: A ~ Gamma(N + 1, 1/(N f)), n_eff_mu >= 50.

    The old default (one box move every 10 sweeps) gave n_eff_mu ~ 19 in 2000
    recorded sweeps; the defaults (4 moves every sweep) give tau_mu ~ 1 sweep.
    """
    n, f = 300, 6.5e-4
    params = MonteCarloParams(
        n_vertices=n, f_p_star=f, mu_init=0.3572, n_sweeps=2000, n_tune_sweeps=200,
        record_every=1, seed=21,
    )  # fmt: skip
    run = monte_carlo(zero_potential(), params)
    assert run.n_eff_mu >= 50 and run.converged and run.start == "random"
    assert "sweeps" in plot_mu_trajectory(run).get_title()
    assert run.tau_mu == pytest.approx(statistical_inefficiency(run.mu))
    assert run.n_eff_mu == pytest.approx(run.mu.size / run.tau_mu)
    # the energy is exactly 0: no fluctuation, no drift, equilibrated from the start
    assert (run.tau_energy, run.energy_drift, run.equilibration_start) == (1.0, 0.0, 0)
    law = stats.gamma(a=n + 1, scale=1.0 / (n * f))
    samples = thinned(run.area, int(np.ceil(run.tau_mu)))
    assert stats.kstest(samples, law.cdf).pvalue > 1e-3
    se = law.std() / np.sqrt(run.n_eff_mu)
    assert abs(run.area.mean() - law.mean()) < 4 * se
    # power: the same samples reject the law at a 2% different f_p* (at this N a missing
    # 3 ln(mu/mu') shifts <A> by only 1.5/(N f) ~ 3 se; the N = 10 test above sees it)
    wrong = stats.gamma(a=n + 1, scale=1.0 / (n * f * 1.02))
    assert stats.kstest(samples, wrong.cdf).pvalue < 1e-4


def test_log_area_box_moves_carry_the_n_plus_1_jacobian():
    """N = 5, moves uniform in ln A: (N + 1) ln(A'/A) gives Gamma(N + 1), N ln(A'/A) Gamma(N)."""
    n, f = 5, 6.5e-4
    params = MonteCarloParams(
        n_vertices=n, f_p_star=f, mu_init=0.35, mu_min=0.01, mu_max=0.99, n_sweeps=8000,
        n_tune_sweeps=400, box_moves_per_sweep=1, box_variable="log_area", record_every=1,
        seed=4,
    )  # fmt: skip
    run = monte_carlo(zero_potential(), params)
    assert 0.2 < run.box_acceptance < 0.7 and run.box_step > 0.3  # tuned in ln A
    samples = thinned(run.area, int(np.ceil(run.tau_mu)))
    law = stats.gamma(a=n + 1, scale=1.0 / (n * f))
    assert stats.kstest(samples, law.cdf).pvalue > 1e-3
    assert stats.kstest(samples, stats.gamma(a=n, scale=1.0 / (n * f)).cdf).pvalue < 1e-6


def test_diagnostics_flag_a_chain_that_has_not_decorrelated():
    """Tiny untuned box moves from a box far from equilibrium: mu drifts, n_eff_mu ~ 1."""
    params = MonteCarloParams(
        n_vertices=300, mu_init=0.5, n_sweeps=400, n_tune_sweeps=0, mu_step=2e-4,
        record_every=2, seed=2,
    )  # fmt: skip
    s0 = np.random.default_rng(0).random((300, 2))
    run = monte_carlo(zero_potential(), params, initial_s=s0)
    assert run.start == "given"
    assert run.mu_drift < -4 and run.n_eff_mu < params.min_n_eff and not run.converged
    # tuned, the same chain is fine
    good = monte_carlo(zero_potential(), params.replace(n_tune_sweeps=200), initial_s=s0)
    assert good.converged and abs(good.mu_drift) < 4


def test_nvt_diagnostics_and_their_hdf5_round_trip(tmp_path):
    v = gaussian_potential(1.0, 1.0, 4.0)
    params = MonteCarloParams(
        n_vertices=100, ensemble="nvt", mu_init=0.4, n_sweeps=300, n_tune_sweeps=20,
        record_every=3, n_saved_frames=0, seed=5,
    )  # fmt: skip
    run = monte_carlo(v, params)
    assert np.isnan(run.tau_mu) and np.isnan(run.n_eff_mu) and np.isnan(run.mu_drift)
    assert run.tau_energy >= 1.0 and 0 <= run.equilibration_start < run.energy.size
    assert run.n_eff_energy == pytest.approx(run.energy.size / run.tau_energy)
    assert run.energy_drift == pytest.approx(drift_z(run.energy))
    assert run.converged == (run.n_eff_energy >= 20 and abs(run.energy_drift) <= 4)
    back = MonteCarloRun.load(run.save(tmp_path / "nvt.h5"))
    for name in ("tau_energy", "n_eff_energy", "energy_drift", "box_step"):
        assert getattr(back, name) == getattr(run, name)
    assert np.isnan(back.tau_mu) and np.isnan(back.n_eff_mu)
    assert type(back.converged) is bool and back.converged == run.converged
    assert type(back.equilibration_start) is int and back.start == "random"
    # a file written before these fields existed (and before attribute digests) still
    # loads, with the defaults
    import h5py

    from forcespace.io.hdf5 import _DIGEST_ATTR

    with h5py.File(tmp_path / "nvt.h5", "a") as handle:
        for name in ("tau_energy", "converged", "start", "equilibration_start", _DIGEST_ATTR):
            del handle.attrs[name]
    old = MonteCarloRun.load(tmp_path / "nvt.h5")
    assert np.isnan(old.tau_energy) and not old.converged and old.start == "random"
    assert old.equilibration_start == -1


def test_drift_z_sees_a_trend_not_noise():
    rng = np.random.default_rng(3)
    noise = rng.normal(size=600)
    assert abs(drift_z(noise)) < 3
    assert drift_z(noise + np.linspace(0.0, 1.5, 600)) > 4
    assert np.isnan(drift_z(np.ones(5))) and drift_z(np.ones(30)) == 0.0


@pytest.mark.parametrize("mu_start", [0.3, 0.3572, 0.45])
def test_box_grid_gives_the_energy_of_a_fresh_grid(mu_start):
    """The cells reused by an affine box move give the energy of a freshly built grid."""
    v = gaussian_potential(0.5, 2.0, 8.0, spacing=0.1)
    s = np.random.default_rng(7).random((250, 2))
    grid = build_grid(s, tiling_box(mu_start, 15.0), v.cutoff, 5)
    for mu in mu_start + np.array([-0.05, -0.004, -1e-4, 0.0, 2e-3, 0.01, 0.1]):
        moved = box_grid(grid, tiling_box(mu, 15.0), 5)
        fresh = build_grid(s, tiling_box(mu, 15.0), v.cutoff, 5)
        np.testing.assert_allclose(moved.heights, s @ tiling_box(mu, 15.0).T, atol=1e-9)
        assert grid_sums(moved, v)[0] == pytest.approx(grid_sums(fresh, v)[0], rel=1e-11)
        expected = total_energy(s, mu, 15.0, v)
        assert grid_sums(moved, v)[0] == pytest.approx(expected, rel=1e-11)
        np.testing.assert_array_equal(
            moved.offsets,
            cell_offsets(moved.reduced, moved.n_a, moved.n_b, moved.k_a, moved.k_b, v.cutoff),
        )
