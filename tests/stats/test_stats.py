"""Statistics helpers against known results (AR(1), iid normal, planted transient)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from forcespace.errors import ParameterError
from forcespace.stats import (
    autocorrelation,
    block_average,
    bootstrap,
    detect_equilibration,
    effective_sample_size,
    statistical_inefficiency,
    subsample_indices,
)


def ar1(n: int, rho: float, rng: np.random.Generator) -> np.ndarray:
    """x_t = rho x_{t-1} + sqrt(1 - rho^2) eps_t, stationary with unit variance."""
    eps = rng.normal(size=n) * np.sqrt(1.0 - rho**2)
    x = np.empty(n)
    x[0] = rng.normal()
    for t in range(1, n):
        x[t] = rho * x[t - 1] + eps[t]
    return x


@pytest.mark.parametrize("rho", [0.0, 0.5, 0.8])
def test_ar1_statistical_inefficiency(rho: float) -> None:
    # g = (1 + rho)/(1 - rho); the estimator's relative sd is about sqrt(4 M / N) with
    # M ~ 5 g the summation window: ~4% for rho = 0.8, N = 1e5. Tolerance: 4 sd.
    n = 100_000
    g = statistical_inefficiency(ar1(n, rho, np.random.default_rng(11)))
    exact = (1 + rho) / (1 - rho)
    tol = 4 * np.sqrt(4 * 5 * exact / n) + 0.01
    assert g == pytest.approx(exact, rel=tol)


def test_autocorrelation_of_ar1_is_rho_to_the_t() -> None:
    c = autocorrelation(ar1(100_000, 0.6, np.random.default_rng(3)))
    assert c[0] == 1.0
    np.testing.assert_allclose(c[1:5], 0.6 ** np.arange(1, 5), atol=0.02)


def test_constant_series_has_unit_inefficiency() -> None:
    assert statistical_inefficiency(np.full(100, 3.0)) == 1.0


def test_iid_block_stderr_is_one_over_sqrt_n() -> None:
    # mean over 400 replicates of stderr^2 (each a chi2_9/9 estimate of 1/n): rel. sd 2.4%
    rng = np.random.default_rng(5)
    n, reps = 1000, 400
    est = np.array([block_average(rng.normal(size=n), 10) for _ in range(reps)])
    assert np.mean(est[:, 1] ** 2) * n == pytest.approx(1.0, rel=0.1)
    # and the error bars cover: z-scores of the means have unit variance
    z = est[:, 0] / est[:, 1]
    assert np.mean(np.abs(z) < 2.26) == pytest.approx(0.95, abs=0.04)  # t_9, 95%


def test_block_average_of_ar1_sees_the_correlation() -> None:
    rho, n = 0.9, 200_000
    g = (1 + rho) / (1 - rho)
    _, err = block_average(ar1(n, rho, np.random.default_rng(8)), 20)
    # relative sd of a 20-block stderr: 1/sqrt(2*19) = 16%; tolerance 3 sd
    assert err == pytest.approx(np.sqrt(g / n), rel=0.5)


def test_block_average_drops_the_oldest_remainder() -> None:
    mean, _ = block_average([100.0, 1.0, 2.0, 3.0, 4.0], 2)
    assert mean == 2.5


def test_bootstrap_of_the_mean_of_iid_normal() -> None:
    rng = np.random.default_rng(9)
    x = rng.normal(size=2000)
    est, err = bootstrap(np.mean, x, 2000, rng)
    assert est == pytest.approx(float(np.mean(x)))
    # bootstrap sd of the mean -> sd(x)/sqrt(n) (ddof=0); resampling error ~ 1.6%
    assert err == pytest.approx(np.std(x) / np.sqrt(x.size), rel=0.08)


def test_bootstrap_vector_statistic_and_reproducibility() -> None:
    frames = np.random.default_rng(0).normal(size=(50, 3)) * [1.0, 2.0, 4.0]
    est, err = bootstrap(lambda f: f.mean(axis=0), frames, 300, np.random.default_rng(1))
    _, err2 = bootstrap(lambda f: f.mean(axis=0), frames, 300, np.random.default_rng(1))
    assert est.shape == err.shape == (3,)
    np.testing.assert_array_equal(err, err2)
    assert err[0] < err[1] < err[2]


def test_planted_transient_is_detected() -> None:
    # x_t = 5 exp(-t/50) + AR(1) noise: the bias drops below the noise's stderr
    # (~0.03 with g ~ 4 over ~3000 samples) by t ~ 250
    rng = np.random.default_rng(4)
    n = 3000
    t = np.arange(n)
    x = 5.0 * np.exp(-t / 50.0) + ar1(n, 0.6, rng)
    t0, g, n_eff = detect_equilibration(x, nskip=1)
    assert 80 <= t0 <= 600
    assert g == pytest.approx(4.0, rel=0.35)
    assert n_eff == pytest.approx((n - t0) / g)
    tail = x[t0:]
    assert abs(tail.mean()) < 4 * np.sqrt(g * tail.var() / tail.size)


def test_stationary_series_keeps_most_samples() -> None:
    x = np.random.default_rng(12).normal(size=2000)
    t0, _, n_eff = detect_equilibration(x)
    assert n_eff > 0.5 * x.size and t0 < 1000


@settings(max_examples=50, deadline=None)
@given(
    st.lists(st.floats(-50, 50), min_size=1, max_size=30),
    st.floats(-1e5, 1e5),
)
def test_ess_bounds_and_shift_invariance(lw: list[float], shift: float) -> None:
    a = np.array(lw)
    ess = effective_sample_size(a)
    assert 1.0 - 1e-9 <= ess <= a.size + 1e-9
    assert effective_sample_size(a + shift) == pytest.approx(ess, rel=1e-9)
    w = np.exp(a - a.max())
    assert ess == pytest.approx(w.sum() ** 2 / (w**2).sum(), rel=1e-9)


def test_ess_limits() -> None:
    assert effective_sample_size(np.zeros(7)) == pytest.approx(7.0)
    assert effective_sample_size([1e4, 0.0, -np.inf]) == pytest.approx(1.0)
    assert effective_sample_size([0.0, np.log(3.0)]) == pytest.approx(16 / 10)
    with pytest.raises(ParameterError):
        effective_sample_size([-np.inf, -np.inf])
    with pytest.raises(ParameterError):
        effective_sample_size([np.nan])


def test_subsample_indices_spacing() -> None:
    idx = subsample_indices(1000, 7.3)
    assert idx[0] == 0 and idx[-1] < 1000
    assert np.all(np.diff(idx) >= 7) and np.all(np.diff(idx) <= 8)


@pytest.mark.parametrize(
    "call",
    [
        lambda: statistical_inefficiency([1.0]),
        lambda: statistical_inefficiency(np.ones((3, 3))),
        lambda: statistical_inefficiency([1.0, np.nan]),
        lambda: block_average(np.ones(10), 1),
        lambda: block_average(np.ones(3), 4),
        lambda: bootstrap(np.mean, np.ones(10), 100, 0),
        lambda: subsample_indices(10, 0.5),
    ],
)
def test_bad_input_raises_parameter_error(call: Callable[[], object]) -> None:
    with pytest.raises(ParameterError):
        call()
