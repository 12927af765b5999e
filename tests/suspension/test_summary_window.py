"""The steady-state window and the errors of the summaries (issue 15 item 1, 17 item 5a).

Planted answers on synthetic rheology rows: a start-up transient the detection must
cut off, a correlated series whose error the blocks must not understate, and a ratio
whose numerator follows its denominator exactly (zero error, which quadrature misses).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from forcespace.errors import ParameterError
from forcespace.stats import block_jackknife_ratio, detect_equilibration
from forcespace.suspension.summary import SummaryParams, steady_mask, summarize

from .conftest import fake_trajectory


def _ar1(n: int, rho: float, rng: np.random.Generator) -> np.ndarray:
    x = np.empty(n)
    x[0] = rng.normal()
    eps = rng.normal(size=n) * math.sqrt(1.0 - rho**2)
    for t in range(1, n):
        x[t] = rho * x[t - 1] + eps[t]
    return x


def test_detected_window_cuts_a_planted_transient() -> None:
    rng = np.random.default_rng(5)
    t, cut = 2000, 500
    rate = 0.1 * (1.0 + 0.05 * rng.normal(size=t))
    rate[:cut] *= np.linspace(3.0, 1.2, cut)  # start-up: the rate relaxes from 3x
    press = 20.0 * (1.0 + 0.05 * rng.normal(size=t))
    traj = fake_trajectory(rate, np.ones(t), np.full(t, 10.0), press)
    mask = steady_mask(traj, SummaryParams())
    first = int(np.argmax(mask))
    assert cut - 20 <= first <= cut + 100, first
    out = summarize([traj], SummaryParams())
    assert out.steady_start_strain == pytest.approx(traj.rheology.strain[first])
    # the steady rate is 0.1; the fixed window from strain 0 keeps the transient
    assert out.shear_rate == pytest.approx(0.1, abs=3 * out.shear_rate_err)
    fixed = summarize([traj], SummaryParams(window="fixed"))
    assert fixed.shear_rate > 1.15 * 0.1  # biased by the transient...
    assert fixed.n_independent < 0.5 * out.n_independent  # ...whose drift the g sees
    assert fixed.steady_start_strain == pytest.approx(traj.rheology.strain[0])


def test_the_detected_start_never_passes_the_middle_of_the_run() -> None:
    t = 400
    rate = np.linspace(1.0, 0.5, t)  # never steady
    traj = fake_trajectory(rate, np.ones(t), np.full(t, 10.0), np.full(t, 20.0) + rate)
    assert int(np.argmax(steady_mask(traj, SummaryParams()))) <= t // 2


def test_blocks_span_the_correlation_time_so_errors_are_honest() -> None:
    """AR(1) rows with g = 199 (10 independent samples in 2000 rows): 10 blocks of 200
    rows understate the error of the mean by a third; blocks of at least 2 g (g as
    estimated, ~145) come closer. No block length recovers all of it in a run this
    short (2 blocks: 0.84 of the scatter, measured over 200 runs): only replicas do."""
    n, rho, runs = 2000, 0.99, 60
    rng = np.random.default_rng(8)
    auto, ten, means, blocks = [], [], [], []
    for _ in range(runs):
        rate = 0.1 * (1.0 + 0.02 * _ar1(n, rho, rng))
        traj = fake_trajectory(rate, np.ones(n), np.full(n, 10.0), np.full(n, 20.0))
        out = summarize([traj], SummaryParams(window="fixed"))
        forced = summarize([traj], SummaryParams(window="fixed", block_inefficiencies=0.0))
        assert forced.n_blocks_used == 10 and 2 <= out.n_blocks_used <= 10
        assert 2.0 < out.n_independent < 40.0  # exact: 2000 / 199 = 10; g scatters 2x
        blocks.append(out.n_blocks_used)
        means.append(out.shear_rate)
        auto.append(out.shear_rate_err)
        ten.append(forced.shear_rate_err)
    scatter = float(np.std(means, ddof=1))
    # measured (200 runs): 10 blocks give 0.68 of the scatter, 5-6 blocks 0.79-0.82
    assert np.median(blocks) < 10 and np.median(ten) < np.median(auto)
    assert np.sqrt(np.mean(np.square(ten))) < 0.8 * scatter
    assert 0.7 * scatter < np.sqrt(np.mean(np.square(auto))) < 1.3 * scatter


def test_the_jackknife_keeps_the_correlation_of_a_ratio() -> None:
    rng = np.random.default_rng(2)
    rate = rng.uniform(0.05, 0.2, 400)
    sxy = 37.0 * rate  # eta_r = 37 at every row: no error at all
    ratio, err = block_jackknife_ratio(sxy, rate, np.ones(400), 8)
    assert ratio == pytest.approx(37.0) and err < 1e-12
    # adding the two means' relative errors in quadrature would give ~7% here
    traj = fake_trajectory(rate, np.ones(400), sxy, np.full(400, 20.0))
    out = summarize([traj], SummaryParams(window="fixed"))
    assert out.eta_r == pytest.approx(37.0) and out.eta_r_err < 1e-9


def test_summary_params_refuse_bad_window_and_blocks() -> None:
    with pytest.raises(ParameterError, match="window"):
        SummaryParams(window="auto")
    with pytest.raises(ParameterError, match="block_inefficiencies"):
        SummaryParams(block_inefficiencies=-1.0)


def test_detection_agrees_with_pymbar() -> None:
    """forcespace's FFT loop finds pymbar's t0 and g (pymbar counts N - t0 + 1 samples)."""
    from pymbar import timeseries

    rng = np.random.default_rng(4)
    x = _ar1(1500, 0.9, rng)
    x[:150] += np.linspace(4.0, 0.0, 150)
    t0, g, n_eff = detect_equilibration(x)
    t0_p, g_p, n_eff_p = timeseries.detect_equilibration(x, fast=False)
    assert t0 == t0_p
    assert g == pytest.approx(float(g_p), rel=1e-6)
    assert n_eff == pytest.approx((x.size - t0) / g, rel=1e-12)
    assert float(n_eff_p) == pytest.approx((x.size - t0 + 1) / g, rel=1e-6)
