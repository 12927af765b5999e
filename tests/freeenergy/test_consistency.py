"""One ensemble (METHODS.md 11.4): the NPT maximum and the minimum of f(mu) agree.

For an interacting gas (a soft Gaussian repulsion, strong enough to move mu* well away
from the ideal gas's value), the mode of the NPT chain's area distribution at f_p* and
the root of the mechanical route dF/dmu = 0 (NVT runs on nodes bracketing it) are two
estimates of argmin f. They must agree within their combined errors, and both must
differ from the ideal gas (else the test could not fail for a wrong excess pressure).
"""

from __future__ import annotations

import math

import pytest

from forcespace.freeenergy.curve import FreeEnergyParams, free_energy
from forcespace.freeenergy.ideal import ideal_mu_star
from forcespace.potential.analytic import gaussian_potential


@pytest.mark.slow
def test_npt_mode_equals_the_minimum_of_f() -> None:
    potential = gaussian_potential(amplitude=2.0, width=1.0, cutoff=4.0, spacing=0.05)
    params = FreeEnergyParams(
        n_v=200, f_p_star=6.5e-4, estimators=("mechanical", "npt"),
        calibrate_with="mechanical", mechanical_mu=(0.26, 0.30, 0.34, 0.38, 0.42),
        mu_grid=(0.26, 0.30, 0.34, 0.38), n_sweeps=300, n_tune_sweeps=100, record_every=2,
        npt_sweeps=3000, seed=4,
    )  # fmt: skip
    curve = free_energy(potential, params)
    est = curve.estimates()
    m, m_err = est["mechanical"]
    n, n_err = est["npt"]
    assert math.isfinite(m) and math.isfinite(n), curve.mu_star_flag
    ideal = ideal_mu_star(6.5e-4, 15.0)
    # repulsion raises the pressure at a given area: the minimum moves to a larger box
    # (smaller mu*) than the ideal gas's, by far more than the errors
    assert ideal - m > 10 * m_err and ideal - n > 5 * n_err
    assert abs(m - n) < 3.0 * math.hypot(m_err, n_err) + 2e-3, (m, m_err, n, n_err)
