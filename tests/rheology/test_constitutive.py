"""Boyer's mu(I_v) against METHODS.md 4.2 and the seed's power law."""

from __future__ import annotations

import numpy as np
import pytest

from forcespace.errors import ParameterError
from forcespace.rheology.constitutive import BoyerLaw, PowerLaw, fit_power_prefactor, make_law
from forcespace.rheology.dst import seed_dst_condition, viscosity_slope

# METHODS.md 4.2: phi, I_v, mu, eta_s, eta_n
TABLE = [
    (0.50, 0.0289, 0.921478, 31.885, 34.602),
    (0.55, 0.00404959, 0.587163, 144.99, 246.94),
    (0.58, 7.43163e-5, 0.338247, 4551.5, 13456.0),
]


@pytest.mark.parametrize(("phi", "iv", "mu", "eta_s", "eta_n"), TABLE)
def test_boyer_table(phi: float, iv: float, mu: float, eta_s: float, eta_n: float) -> None:
    law = BoyerLaw()
    iv_calc = float(law.iv_of_phi(phi))
    assert iv_calc == pytest.approx(iv, rel=1e-5)
    mu_calc = float(law.mu_of_iv(iv_calc))
    assert mu_calc == pytest.approx(mu, abs=1e-6)
    assert mu_calc / iv_calc == pytest.approx(eta_s, rel=1e-4)
    assert 1.0 / iv_calc == pytest.approx(eta_n, rel=1e-4)
    # the exact inversion returns the same I_v, and eta(mu) is eta_s
    assert float(law.iv_of_mu(mu_calc)) == pytest.approx(iv_calc, rel=1e-10)
    assert float(law.eta(mu_calc)) == pytest.approx(mu_calc / iv_calc, rel=1e-10)


def test_boyer_inversion_at_040_and_asymptote() -> None:
    law = BoyerLaw()
    iv = float(law.iv_of_mu(0.40))
    assert iv == pytest.approx(6.31547e-4, rel=1e-5)
    assert 0.40 / iv == pytest.approx(633.37, rel=1e-4)
    c = 2.5 * law.phi_m
    assert c**2 * 0.40 / (0.40 - law.mu_1) ** 2 == pytest.approx(133.7, rel=1e-3)


def test_boyer_limits_and_monotonic() -> None:
    law = BoyerLaw()
    assert float(law.mu_of_iv(0.0)) == law.mu_1
    assert float(law.phi_of_iv(0.0)) == law.phi_m
    assert float(law.iv_of_mu(law.mu_1)) == 0.0
    assert np.isinf(law.eta(0.3))
    iv = np.logspace(-9, 1, 200)
    assert np.all(np.diff(law.mu_of_iv(iv)) > 0)
    with pytest.raises(ParameterError, match="phi"):
        law.iv_of_phi(0.6)


@pytest.mark.parametrize("law", [PowerLaw(mu_c=0.285, prefactor=3.0), BoyerLaw(mu_c=0.285)])
def test_dlneta_dmu_is_the_derivative(law: PowerLaw | BoyerLaw) -> None:
    mu = np.linspace(0.29, 0.6, 17)
    h = 1e-6
    fd = (np.log(law.eta(mu + h)) - np.log(law.eta(mu - h))) / (2 * h)
    np.testing.assert_allclose(law.dlneta_dmu(mu), fd, rtol=1e-5)


def test_boyer_shift_maps_mu_c_onto_mu_1() -> None:
    plain, shifted = BoyerLaw(), BoyerLaw(mu_c=0.285)
    assert float(shifted.eta(0.285 + 0.05)) == pytest.approx(float(plain.eta(0.32 + 0.05)))


def test_seed_eq8_is_slope_one_of_the_power_law() -> None:
    """(1/mu)|dmu/dln sigma| = (mu - mu_c)/(mu + mu_c)  <=>  d ln eta/d ln sigma = 1."""
    rng = np.random.default_rng(3)
    law = PowerLaw(mu_c=0.28)
    mu = rng.uniform(0.29, 0.5, 500)
    dmu = -rng.uniform(0.0, 0.2, 500)
    slope = viscosity_slope(law, mu, dmu)
    cond = seed_dst_condition(mu, dmu, 0.28)
    assert np.all(np.sign(slope - 1.0) == np.sign(cond))


def test_power_law_jammed_and_prefactor_fit() -> None:
    law = make_law("power", 0.3, 2.0)
    assert np.isinf(law.eta(0.3)) and np.isinf(law.eta(0.2))
    mu = np.array([0.31, 0.35, 0.5, 0.2])
    k, err = fit_power_prefactor(law.eta(mu), mu, 0.3)
    assert k == pytest.approx(2.0) and err == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(ParameterError, match="law"):
        make_law("cubic", 0.3)
