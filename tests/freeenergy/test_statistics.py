"""Zwanzig estimator, effective sample size, batch means and the cumulant mode."""

from __future__ import annotations

import numpy as np
import pytest

from forcespace.errors import ParameterError
from forcespace.freeenergy.ideal import (
    f_p_star_for,
    ideal_area_moments,
    ideal_free_energy,
    ideal_mu_star,
    stationarity_rhs,
)
from forcespace.freeenergy.statistics import cumulant_mode, energy_ess, zwanzig, zwanzig_error
from forcespace.stats import block_average


def test_ideal_gas_oracle() -> None:
    mu_star = ideal_mu_star(6.5e-4, 15.0)
    assert mu_star == pytest.approx(0.3572, abs=5e-5)
    assert mu_star == pytest.approx((1 + 1 / (6.5e-4 * 225)) ** -0.5, rel=1e-14)
    mu = np.linspace(0.2, 0.6, 4001)
    assert mu[np.argmin(ideal_free_energy(mu, 6.5e-4, 15.0))] == pytest.approx(mu_star, abs=1e-4)
    assert float(stationarity_rhs(mu_star, 3000, 6.5e-4, 15.0)) == pytest.approx(0.0, abs=1e-9)
    assert f_p_star_for(mu_star, 0.0, 3000, 15.0) == pytest.approx(6.5e-4, rel=1e-12)
    mean, _var, mode = ideal_area_moments(3000, 6.5e-4)
    assert mode == pytest.approx(1 / 6.5e-4) and mean == pytest.approx(mode * 3001 / 3000)


def test_zwanzig_gaussian_energies_reliable_regime() -> None:
    """U ~ N(m, s^2): eps = m - s^2/2 exactly; with s = 0.5 the estimate is within its error."""
    rng = np.random.default_rng(1)
    m, s, n = 10.0, 0.5, 20000
    u = rng.normal(m, s, n)
    assert abs(zwanzig(u) - (m - s**2 / 2)) < 4 * zwanzig_error(u)
    # Kish n_eff for lognormal weights: N exp(-s^2)
    assert energy_ess(u) == pytest.approx(n * np.exp(-(s**2)), rel=0.05)


def test_zwanzig_fails_for_wide_energies() -> None:
    """s = 10: n_eff collapses and the estimate sits many reported errors above the truth."""
    rng = np.random.default_rng(2)
    m, s, n = 200.0, 10.0, 2000
    u = rng.normal(m, s, n)
    truth = m - s**2 / 2
    assert energy_ess(u) < 10
    assert zwanzig(u) - truth > 5.0
    assert zwanzig(u) - truth > 10 * zwanzig_error(u)  # the delta-method error is meaningless


def test_block_average_and_mode() -> None:
    rng = np.random.default_rng(3)
    x = rng.normal(2.0, 1.0, 40000)
    mean, err = block_average(x, 20)
    assert abs(mean - 2.0) < 4 * err and err == pytest.approx(1 / 200, rel=0.4)
    with pytest.raises(ParameterError, match="n_blocks"):
        block_average(x[:5], 20)
    a = rng.gamma(301.0, 1.0 / (300 * 6.5e-4), 400_000)
    assert cumulant_mode(a) * 6.5e-4 == pytest.approx(1.0, abs=3e-3)
    assert np.mean(a) * 6.5e-4 == pytest.approx(301 / 300, abs=2e-3)
