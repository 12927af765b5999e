"""Inverse Monte Carlo of g2 into the pair potential (METHODS.md 11; montecarlo/inversion.py).

The planted answer: a known anisotropic potential

    V_true(h) = 1.5 exp(-(r/0.8)^2) + 0.6 exp(-(r - 1.5)^2/0.5) cos(2 (theta - 30 deg))

is sampled by the NVT Monte Carlo of the vertex gas; the stage-3 g2 of those frames is
the "data". Inverting it must give V_true back where the data constrain it (Henderson:
at the data's density and box the answer is unique up to a constant, and V_true vanishes
at the cut-off, so the constant is 0), reproduce the data's g2, with its lobes the right
way round (the data transposed, h_x <-> h_y, or mirrored, h_y -> -h_y, must match
clearly worse; at 30 deg both move the lobes), and do better than the potential of mean
force it starts from. At this density (about 18 neighbours within |h| < 4.5) -ln g2 is
not V_true, which is what gives the check its power.

The unit tests pin the pieces: the shrunk covariance, the polar hat basis, the Newton
step, and the chi2 of g2 on the comparison bins (montecarlo/compare.py).
"""

from __future__ import annotations

import contextlib
from types import SimpleNamespace

import numba
import numpy as np
import pytest
from scipy import sparse

from forcespace.errors import DataFormatError, ParameterError
from forcespace.montecarlo import MonteCarloParams, box_area, monte_carlo, mu_of_area
from forcespace.montecarlo.compare import comparison_bins, g2_chi2, sampled_pair_correlation
from forcespace.montecarlo.inversion import (
    RefineParams,
    ibi_step,
    invert_potential,
    iteration_potential,
    newton_step,
    pmf_start,
    polar_basis,
    shrunk_covariance,
)
from forcespace.potential import PotentialParams, effective_potential
from forcespace.potential.invert import potential_from_v2
from forcespace.potential.model import fermi_cutoff, tabulate

g2mod = pytest.importorskip("forcespace.correlation.g2")

# ----------------------------------------------------------------------- shrunk covariance


def test_shrunk_covariance_keeps_the_sample_variances():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(40, 30)) * np.linspace(0.5, 5.0, 30) + 7.0
    c = shrunk_covariance(x)
    np.testing.assert_allclose(np.diag(c), x.var(axis=0, ddof=1), rtol=1e-12)
    np.testing.assert_allclose(c, c.T, rtol=0, atol=1e-12)


def test_shrunk_covariance_shrinks_a_pure_noise_correlation_towards_zero():
    """50 frames of 200 independent variables: the sample correlations are noise of
    size 1/sqrt(50) = 0.14; the shrunk ones must be an order of magnitude smaller."""
    rng = np.random.default_rng(1)
    x = rng.normal(size=(50, 200))
    off = ~np.eye(200, dtype=bool)
    sample = np.corrcoef(x, rowvar=False)[off]
    c = shrunk_covariance(x)
    sd = np.sqrt(np.diag(c))
    shrunk = (c / np.outer(sd, sd))[off]
    assert np.sqrt(np.mean(sample**2)) > 0.12
    assert np.sqrt(np.mean(shrunk**2)) < 0.1 * np.sqrt(np.mean(sample**2))  # measured 0.012x


def test_shrunk_covariance_approaches_the_sample_covariance_with_many_frames():
    """Real correlations (up to 0.7) survive; the shrinkage vanishes as frames grow."""
    true = np.array(
        [[2.0, 1.2, 0.0, -0.5], [1.2, 1.5, 0.3, 0.0], [0.0, 0.3, 1.0, 0.4], [-0.5, 0.0, 0.4, 0.8]]
    )
    chol = np.linalg.cholesky(true)
    rng = np.random.default_rng(2)
    gaps = []
    for frames in (200, 2000, 20000):
        x = rng.normal(size=(frames, 4)) @ chol.T + 3.0
        gaps.append(float(np.abs(shrunk_covariance(x) - np.cov(x, rowvar=False)).max()))
    # measured 0.041, 0.0042, 0.00046: the shrinkage (not the sampling error) falls as 1/F
    assert gaps[1] < 0.3 * gaps[0] and gaps[2] < 0.3 * gaps[1]
    assert gaps[2] < 2e-3
    x = rng.normal(size=(20000, 4)) @ chol.T
    np.testing.assert_allclose(shrunk_covariance(x), true, atol=0.06)  # sampling error ~0.02


def test_shrunk_covariance_needs_three_frames_and_tolerates_a_constant_column():
    with pytest.raises(ParameterError):
        shrunk_covariance(np.ones((2, 3)))
    rng = np.random.default_rng(3)
    x = rng.normal(size=(30, 4))
    x[:, 2] = 5.0
    c = shrunk_covariance(x)
    assert np.all(np.isfinite(c))
    assert np.all(c[2] == 0.0) and np.all(c[:, 2] == 0.0)


# ----------------------------------------------------------------------- polar hat basis

EDGES = np.round(np.arange(-6.0, 6.0 + 0.05, 0.1), 10)  # the g2 bins of the planted test


def _centres(edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    c = 0.5 * (edges[1:] + edges[:-1])
    hx, hy = np.meshgrid(c, c, indexing="ij")
    return np.hypot(hx, hy), np.arctan2(hy, hx)


def test_polar_basis_is_a_partition_of_unity_on_the_matched_range():
    """At fixed r the angular hats sum to the radial hat, for every direction (the
    angles wrap modulo pi); the radial hats sum to 1 between r_min and r_max."""
    params = RefineParams(r_min=0.5, r_max=4.0, basis_dr=0.5, basis_n_theta=8)
    basis = polar_basis(EDGES, params, h_co=5.0, steepness=3.0)
    n_r, n_t = 8, 8
    assert basis.n_basis == n_r * n_t
    assert basis.shape.shape == (n_r * n_t, (EDGES.size - 1) ** 2)
    r, theta = _centres(EDGES)
    dense = basis.shape.toarray().reshape(n_r, n_t, *r.shape)
    for k in range(n_r):
        hat = np.maximum(0.0, 1.0 - np.abs(r - (0.5 + 0.5 * k)) / 0.5)
        np.testing.assert_allclose(dense[k].sum(axis=0), hat, atol=1e-12)
    total = dense.sum(axis=(0, 1))
    inside = (r >= 0.5) & (r <= 4.0)
    np.testing.assert_allclose(total[inside], 1.0, atol=1e-12)
    assert np.all(total[r >= 4.5] == 0.0)
    # each angular hat peaks at its node: the bins nearest theta_j = j pi/8 (mod pi)
    ring = (r > 2.9) & (r < 3.1)
    for j in range(n_t):
        d = np.abs(np.mod(theta - j * np.pi / n_t + np.pi / 2, np.pi) - np.pi / 2)
        w = dense[5, j][ring]  # node r = 3
        assert d[ring][np.argmax(w)] < 0.05


def test_polar_basis_is_symmetric_under_h_to_minus_h_and_carries_the_cutoff():
    params = RefineParams(r_min=0.0, r_max=5.0, basis_dr=0.5, basis_n_theta=6)
    basis = polar_basis(EDGES, params, h_co=4.0, steepness=3.0)
    n = EDGES.size - 1
    dense = basis.shape.toarray().reshape(basis.n_basis, n, n)
    np.testing.assert_allclose(dense, dense[:, ::-1, ::-1], atol=1e-12)
    r, _ = _centres(EDGES)
    weighted = basis.shape.multiply(fermi_cutoff(r.ravel(), 4.0, 3.0)[None, :])
    assert abs(basis.values - sparse.csr_matrix(weighted)).max() < 1e-12


# ----------------------------------------------------------------------- Newton step


def _poisson_frames(seed: int, frames: int = 4000):
    rng = np.random.default_rng(seed)
    means = np.linspace(50.0, 500.0, 12)
    t = rng.poisson(means, size=(frames, means.size)).astype(float)
    target = t.mean(axis=0) * (1.0 + rng.uniform(-0.1, 0.1, means.size))
    return t, target


def test_newton_step_for_independent_counts_is_the_ln_free_ibi_limit():
    """Independent Poisson counts: C is diagonal, so Delta = (<T> - T*)/Var(T), which is
    IBI with alpha = 1 to first order in ln(<T>/T*) (Var = mean for Poisson)."""
    t, target = _poisson_frames(seed=4)
    step = newton_step(t, target)
    diagonal = (t.mean(axis=0) - target) / t.var(axis=0, ddof=1)
    # residual shrunk correlations move it by <= 4.6% of the largest step (200 seeds)
    np.testing.assert_allclose(step, diagonal, rtol=0, atol=0.1 * np.abs(diagonal).max())
    np.testing.assert_allclose(step, ibi_step(t, target, 1.0), rtol=0, atol=0.02)


def test_newton_step_solves_the_coupled_system_for_correlated_counts():
    """T_b = sum of shared Poisson counts: the step is C^-1 (<T> - T*), not the diagonal."""
    rng = np.random.default_rng(5)
    base = rng.poisson([200.0, 300.0, 250.0, 100.0], size=(20000, 4)).astype(float)
    t = np.column_stack([base[:, 0] + base[:, 1], base[:, 1] + base[:, 2], base[:, 2], base[:, 3]])
    target = t.mean(axis=0) + np.array([10.0, -10.0, 5.0, 0.0])
    step = newton_step(t, target)
    c = np.cov(t, rowvar=False)
    np.testing.assert_allclose(c @ step, t.mean(axis=0) - target, rtol=0.01, atol=0.1)
    diagonal = (t.mean(axis=0) - target) / t.var(axis=0, ddof=1)
    assert np.abs(step - diagonal).max() > 0.5 * np.abs(diagonal).max()


def test_newton_step_leaves_unseen_basis_functions_alone():
    t, target = _poisson_frames(seed=6, frames=500)
    t[:, 3] = 0.0  # no frame ever has a pair on basis function 3
    target[3] = 40.0
    step = newton_step(t, target)
    assert step[3] == 0.0 and np.all(np.isfinite(step))


# ----------------------------------------------------------------------- chi2 of g2

BIN = 0.1
LOBE = np.deg2rad(30.0)


def _lobed_target(rng: np.random.Generator, rel_err: float = 0.02) -> SimpleNamespace:
    """A g2 with lobes at 30 deg (symmetric under h -> -h), its errors and counts, and
    the noise-free truth (``truth``) it was drawn from."""
    edges = np.round(np.arange(-5.0, 5.0 + BIN / 2, BIN), 10)
    r, th = _centres(edges)
    truth = (1.0 - np.exp(-((r / 0.7) ** 2))) * (
        1.0 + 0.4 * np.exp(-(((r - 1.5) / 1.2) ** 2)) * np.cos(2 * (th - LOBE))
    )
    err = rel_err * np.maximum(truth, 0.05)
    g2 = truth + err * rng.standard_normal(truth.shape)
    counts = np.where(r > 0.5, 400, 5)
    return SimpleNamespace(x_edges=edges, y_edges=edges, g2=g2, g2_err=err, counts=counts,
                           truth=truth)  # fmt: skip


def _coarse_mean(values: np.ndarray, q: int) -> np.ndarray:
    n = values.shape[0] // q
    return values[: n * q, : n * q].reshape(n, q, n, q).mean(axis=(1, 3))


def test_comparison_bins_keep_the_upper_half_annulus_with_data():
    rng = np.random.default_rng(7)
    target = _lobed_target(rng)
    bins = comparison_bins(target, rebin=2, r_min=1.0, r_max=4.0, min_counts=20 * 4)
    assert bins.rebin == 2 and bins.n_coarse == 50
    assert bins.area == pytest.approx(0.04)
    c = -5.0 + 0.2 * (np.arange(50) + 0.5)
    hx, hy = np.meshgrid(c, c, indexing="ij")
    r = np.hypot(hx, hy)
    expected = np.flatnonzero(((r >= 1.0) & (r <= 4.0) & (hy > 0)).ravel())
    np.testing.assert_array_equal(bins.index, expected)
    # min_counts on the merged (2 x 2) counts: the core's bins (5 pairs each) drop out
    core = comparison_bins(target, rebin=2, r_min=0.0, r_max=4.0, min_counts=100)
    assert np.all(r.ravel()[core.index] > 0.5)
    with pytest.raises(DataFormatError):
        comparison_bins(target, rebin=60)
    with pytest.raises(DataFormatError):
        comparison_bins(target, r_min=1.0, r_max=4.0, min_counts=10**6)


def test_g2_chi2_is_one_for_a_sample_drawn_with_the_data_errors():
    """A 'sampled' g2 drawn (on the fine bins) from the same truth with the same errors:
    chi2/dof = 1 within its own scatter sqrt(2/n_bins). Merging 2 x 2 bins must combine
    the errors in quadrature (a linear sum would give chi2 ~ 0.25)."""
    rng = np.random.default_rng(8)
    target = _lobed_target(rng)
    bins = comparison_bins(target, rebin=2, r_min=0.5, r_max=4.5, min_counts=20)
    fine = target.truth + target.g2_err * rng.standard_normal(target.truth.shape)
    g_s = _coarse_mean(fine, 2).ravel()[bins.index]
    e_s = (np.sqrt(_coarse_mean(target.g2_err**2, 2) * 4) / 4).ravel()[bins.index]
    res = g2_chi2(target, bins, g_s, e_s)
    assert res.n_bins == bins.index.size > 500
    assert abs(res.chi2_per_dof - 1.0) < 4 * np.sqrt(2.0 / res.n_bins)
    np.testing.assert_allclose(res.g_data_err, e_s, rtol=1e-12)
    # the same sample 3% too high (1.5 of its combined errors) is rejected
    shifted = g2_chi2(target, bins, 1.03 * g_s, e_s)
    assert shifted.chi2_per_dof > 1.0 + 10 * np.sqrt(2.0 / res.n_bins)


def test_g2_chi2_detects_a_transposed_or_mirrored_sample_at_30_degrees():
    """Lobes at 30 deg: the transpose puts them at 60 deg, the mirror image at -30 deg.
    A correctly oriented sample fits the data and not its transpose or mirror image;
    a transposed (mirrored) sample fits only the data's transpose (mirror image)."""
    rng = np.random.default_rng(9)
    target = _lobed_target(rng)
    bins = comparison_bins(target, rebin=2, r_min=0.5, r_max=4.5, min_counts=20)
    e_s = (np.sqrt(_coarse_mean(target.g2_err**2, 2) * 4) / 4).ravel()[bins.index]
    tol = 4 * np.sqrt(2.0 / bins.index.size)

    def draw(truth: np.ndarray):
        fine = truth + target.g2_err * rng.standard_normal(truth.shape)
        return g2_chi2(target, bins, _coarse_mean(fine, 2).ravel()[bins.index], e_s)

    right = draw(target.truth)
    assert abs(right.chi2_per_dof - 1.0) < tol
    assert right.transposed > 5.0 and right.mirrored > 5.0
    transposed = draw(target.truth.T)
    assert transposed.chi2_per_dof > 5.0 and abs(transposed.transposed - 1.0) < tol
    mirrored = draw(target.truth[:, ::-1])
    assert mirrored.chi2_per_dof > 5.0 and abs(mirrored.mirrored - 1.0) < tol
    with pytest.raises(DataFormatError):
        zero = SimpleNamespace(**{**vars(target), "g2_err": np.zeros_like(target.g2)})
        g2_chi2(zero, bins, right.g_sampled, np.zeros_like(e_s))


# ----------------------------------------------------------------------- the planted answer

# Sizes: the data are 1500 sweeps of N_v = 200 (500 frames), each inversion sample 300
# sweeps (300 frames), one update. The three slow tests share the fixtures: 19 s CPU,
# 27 s wall on the 2-core machine at load 5 (the prototype's N_v = 250, 3000 data
# sweeps, 200 frames a sample took 45 s CPU). Frames are cheap next to sweeps with the
# pair count on one thread, and the covariance needs frames: 300 frames of 300 sweeps
# gave IMC errors of 0.04, 100 frames of 300 sweeps 0.07 (the PMF's is 0.10).
PLANTED_N_V = 200
# the prototype's density (N_v = 250 at mu = 0.45, A = 886): 0.28 per force scale^2
PLANTED_MU = mu_of_area(box_area(0.45) * PLANTED_N_V / 250)
PLANTED_CORR = dict(h_max=6.0, bin_width=0.1, radial_max=6.0, lobe_r_max=5.0, n_bootstrap=0)
INVERSION = dict(
    n_iterations=1, chi2_target=1e-3, r_min=0.0, r_max=5.0, core="paper", alpha=0.5,
    n_sweeps=300, n_tune_sweeps=50, n_saved_frames=300, jump_fraction=0.0,
    start="pmf", backtrack=False, max_step=1.0, basis_dr=0.5,
)  # fmt: skip  # the textbook IMC from the PMF, one full Newton step


def v_true(hx: np.ndarray, hy: np.ndarray) -> np.ndarray:
    r, th = np.hypot(hx, hy), np.arctan2(hy, hx)
    return 1.5 * np.exp(-((r / 0.8) ** 2)) + 0.6 * np.exp(-((r - 1.5) ** 2) / 0.5) * np.cos(
        2 * (th - np.pi / 6)
    )


@contextlib.contextmanager
def _one_numba_thread():
    """The pair-count kernel is numba-parallel; on a loaded 2-core machine its threads
    spin and cost ~10x (measured 30 ms against 3 ms a frame at N_v = 200)."""
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(before)


@pytest.fixture(scope="module")
def planted():
    true = tabulate(v_true, 6.0, 0.05, kind="custom")
    mc = MonteCarloParams(
        n_vertices=PLANTED_N_V, ensemble="nvt", mu_init=PLANTED_MU, n_sweeps=1500,
        n_tune_sweeps=100, record_every=10, n_saved_frames=500, seed=11,
    )  # fmt: skip
    with _one_numba_thread():
        run = monte_carlo(true, mc)
        target = sampled_pair_correlation(run, g2mod.CorrelationParams(**PLANTED_CORR))
    pot_params = PotentialParams(h_co=5.0)
    bare = effective_potential(target, pot_params)
    c = 0.5 * (target.x_edges[1:] + target.x_edges[:-1])
    hx, hy = np.meshgrid(c, c, indexing="ij")
    r = np.hypot(hx, hy)
    nodes = np.stack([hx, hy], axis=-1)
    mask = (r > 0.6) & (r < 4.0) & (target.counts > 50)  # where the data constrain V
    start = potential_from_v2(
        target.x_edges, target.y_edges, pmf_start(bare, target, 0.0), pot_params
    )

    def error(potential) -> tuple[float, float]:
        d = (potential.evaluate(nodes) - true.evaluate(nodes))[mask]
        return float(np.sqrt(np.mean(d**2))), float(np.abs(d).max())

    return SimpleNamespace(mc=mc.replace(seed=5), target=target, bare=bare, start=start,
                           error=error, mask=mask, nodes=nodes, r=r,
                           theta=np.arctan2(hy, hx))  # fmt: skip


def _invert(planted, method: str):
    with _one_numba_thread():
        return invert_potential(
            planted.bare, planted.target, planted.mc, RefineParams(method=method, **INVERSION)
        )


@pytest.fixture(scope="module")
def imc(planted):
    return _invert(planted, "imc")


@pytest.fixture(scope="module")
def ibi(planted):
    return _invert(planted, "ibi")


def _m2_mode(values: np.ndarray, planted) -> tuple[float, float]:
    """(phase in deg, amplitude) of the cos(2 theta) mode of V on 1.1 < r < 1.9."""
    ring = (planted.r > 1.1) & (planted.r < 1.9)
    v = values[ring] - values[ring].mean()
    z = 2 * np.sum(v * np.exp(2j * planted.theta[ring])) / ring.sum()
    return float(np.rad2deg(np.angle(z)) / 2), float(abs(z))


# Tolerances, measured over 12 data chains at these sizes (seeds 1-6 at this mu and at
# mu = 0.4907; the test's own chain in brackets): IMC rms |V - V_true| 0.028-0.052
# [0.036], max 0.10-0.21 [0.20]; the PMF it starts from 0.096-0.098, max 0.39-0.44
# [0.096, 0.42]; IBI after the same one update (6 chains) 0.080-0.085 [0.082]. chi2/dof
# 1.42-1.62 at the start [1.61], 1.10-1.33 after IMC [1.24]; transposed 4.0-4.5 [4.26],
# mirrored 8.7-9.9 [8.87]. The m = 2 amplitude of V on the ring (true 0.54): IMC
# 0.44-0.53 [0.52], the PMF 0.34-0.35; its phase 28.4-30.6 deg [29.2].
RMS_TOL, MAX_TOL = 0.07, 0.3


@pytest.mark.slow
def test_imc_recovers_the_planted_potential_where_the_data_constrain_it(planted, imc):
    best, history = imc
    rms, worst = planted.error(best)
    start_rms, start_worst = planted.error(planted.start)
    assert start_rms > 1.3 * RMS_TOL and start_worst > MAX_TOL  # power: the PMF fails
    assert planted.mask.sum() > 4000
    assert history.best == 1
    assert rms < RMS_TOL, (rms, start_rms)
    assert worst < MAX_TOL, (worst, start_worst)
    # the lobes of V: the cos(2 (theta - 30 deg)) mode on 1.1 < r < 1.9, which the PMF
    # underestimates by a third (the many-body part of -ln g2 screens it)
    true_phase, true_amp = _m2_mode(v_true(*np.moveaxis(planted.nodes, -1, 0)), planted)
    phase, amp = _m2_mode(best.evaluate(planted.nodes), planted)
    start_amp = _m2_mode(planted.start.evaluate(planted.nodes), planted)[1]
    assert true_phase == pytest.approx(30.0, abs=0.5)
    assert phase == pytest.approx(30.0, abs=5.0)  # transposed: 60, mirrored: -30
    assert abs(start_amp - true_amp) > 0.3 * true_amp  # power
    assert amp == pytest.approx(true_amp, rel=0.25)


@pytest.mark.slow
def test_imc_reproduces_g2_with_the_lobes_the_right_way_round(imc):
    _, history = imc
    assert history.chi2.shape == (2,) and history.n_bins > 900
    k = history.best
    assert history.chi2[k] <= 1.5
    assert history.chi2[k] < history.chi2[0] - 0.1  # better than the PMF it starts from
    assert history.transposed_chi2[k] > 2.5 * history.chi2[k]
    assert history.mirrored_chi2[k] > 5.0 * history.chi2[k]


@pytest.mark.slow
def test_imc_is_no_worse_than_ibi_after_the_same_iterations(planted, imc, ibi):
    (best_imc, h_imc), (best_ibi, h_ibi) = imc, ibi
    assert h_imc.chi2.shape == h_ibi.chi2.shape == (2,)
    assert h_imc.chi2[0] == pytest.approx(h_ibi.chi2[0])  # the same start, the same chain
    assert planted.error(best_imc)[0] <= planted.error(best_ibi)[0]


# ----------------------------------------------------------------- the iteration's control


def test_a_chain_that_did_not_converge_is_neither_best_nor_kept(monkeypatch):
    """A collapsing chain can pass through a g2 like the data's (docs/theory.md 3): its
    chi2 is low but its chain has not converged. Scripted samples (chi2 10 converged,
    1.0 not converged, 8 converged): the second is taken back, the step halved, the chain
    restarted from the first sample's configuration, and the third is the best, with
    ``converged`` False (8 > chi2_target)."""
    from forcespace.montecarlo import inversion

    rng = np.random.default_rng(3)
    target = _lobed_target(rng)
    potential = potential_from_v2(
        target.x_edges, target.y_edges, np.zeros_like(target.g2), PotentialParams(h_co=5.0)
    )
    script = [(10.0, True), (1.0, False), (8.0, True)]
    seen_starts: list[object] = []

    def fake_sample(current, mc, target_, bins, basis, params, s, seed):
        k = len(seen_starts)
        seen_starts.append(s)
        chi2, ok = script[k]
        n = bins.index.size
        c = SimpleNamespace(chi2_per_dof=chi2, transposed=2 * chi2, mirrored=3 * chi2,
                            n_bins=n, g_data=np.ones(n), g_data_err=np.ones(n),
                            g_sampled=np.ones(n), g_sampled_err=np.ones(n))  # fmt: skip
        return inversion._Sample(
            np.zeros((4, basis.n_basis)), c, 0.0, 0.0, 0.5, np.full((2, 2), float(k)),
            ok, 0.0 if ok else -9.0,
        )  # fmt: skip

    step = None

    def fake_newton(frames_t, target_t):
        nonlocal step
        step = np.linspace(-2.0, 1.0, frames_t.shape[1])
        return step

    monkeypatch.setattr(inversion, "_sample", fake_sample)
    monkeypatch.setattr(inversion, "newton_step", fake_newton)
    mc = MonteCarloParams(n_vertices=50, ensemble="nvt", mu_init=0.45)
    params = RefineParams(n_iterations=2, r_min=0.5, r_max=4.0, max_step=0.3, min_counts=20)
    _, history = invert_potential(potential, target, mc, params, initial_s=np.zeros((2, 2)))
    assert history.chain_converged.tolist() == [True, False, True]
    assert history.best == 2 and history.converged is False
    capped = step * (0.3 / 2.0)
    np.testing.assert_allclose(history.coefficients[0], 0.0)
    np.testing.assert_allclose(history.coefficients[1], capped)
    np.testing.assert_allclose(history.coefficients[2], 0.5 * capped)
    # the third chain restarted from the first sample's configuration, not the second's
    np.testing.assert_array_equal(seen_starts[2], np.full((2, 2), 0.0))
    # and the potential of any iteration is rebuilt from its coefficients
    rebuilt = iteration_potential(potential, target, params, history, 1)
    basis = polar_basis(potential.x_edges, params, 5.0, PotentialParams().fermi_steepness)
    np.testing.assert_allclose(rebuilt.v2, (basis.shape.T @ capped).reshape(target.g2.shape))
    with pytest.raises(ParameterError):
        iteration_potential(potential, target, params, history, 3)


def test_a_start_table_replaces_the_first_guess_and_is_checked(monkeypatch):
    """``start_table`` (scripts/inversion_paths.py section 6) is the V0 every sampled
    potential is built on, in the inversion and in ``iteration_potential``; a table on
    other bins is refused."""
    from forcespace.montecarlo import inversion

    rng = np.random.default_rng(4)
    target = _lobed_target(rng)
    potential = potential_from_v2(
        target.x_edges, target.y_edges, np.zeros_like(target.g2), PotentialParams(h_co=5.0)
    )
    c = 0.5 * (target.x_edges[1:] + target.x_edges[:-1])
    table = 2.0 * np.exp(-((np.hypot(c[:, None], c[None, :]) / 1.5) ** 4))
    sampled_v2: list[np.ndarray] = []

    def fake_sample(current, mc, target_, bins, basis, params, s, seed):
        sampled_v2.append(np.asarray(current.v2).copy())
        n = bins.index.size
        g = SimpleNamespace(chi2_per_dof=5.0, transposed=10.0, mirrored=15.0, n_bins=n,
                            g_data=np.ones(n), g_data_err=np.ones(n), g_sampled=np.ones(n),
                            g_sampled_err=np.ones(n))  # fmt: skip
        return inversion._Sample(
            np.zeros((4, basis.n_basis)), g, 0.0, 0.0, 0.5, s, True, 0.0
        )  # fmt: skip

    monkeypatch.setattr(inversion, "_sample", fake_sample)
    monkeypatch.setattr(inversion, "newton_step", lambda ft, tt: np.zeros(ft.shape[1]))
    mc = MonteCarloParams(n_vertices=50, ensemble="nvt", mu_init=0.45)
    params = RefineParams(n_iterations=1, r_min=0.5, r_max=4.0, min_counts=20)
    _, history = invert_potential(
        potential, target, mc, params, initial_s=np.zeros((2, 2)), start_table=table
    )
    np.testing.assert_allclose(sampled_v2[0], table)
    rebuilt = iteration_potential(potential, target, params, history, 0, table)
    np.testing.assert_allclose(rebuilt.v2, table)
    # without it, the params' start (the ideal gas) is used
    np.testing.assert_allclose(iteration_potential(potential, target, params, history, 0).v2, 0)
    with pytest.raises(ParameterError, match="start_table"):
        invert_potential(potential, target, mc, params, start_table=table[:-1])
