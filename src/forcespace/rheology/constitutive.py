"""Constitutive laws linking the macroscopic friction coefficient mu to the viscosity.

Two laws, both written as ``eta(mu)`` together with ``d ln eta / d mu`` so that
the DST condition d ln eta / d ln sigma = 1 (METHODS.md 4.1) can be evaluated for
either of them without finite differences:

* the seed's law (its Eq. 7 and SI Eq. eta_mu_SI),
  ``eta = K mu (mu - mu_c)^-2``, divergent as mu -> mu_c+;
* Boyer, Guazzelli & Pouliquen (PRL 107, 188301, 2011), METHODS.md 4.1,
  ``mu(I_v) = mu_1 + (mu_2 - mu_1)/(1 + I_0/I_v) + I_v + (5/2) phi_m I_v^(1/2)``,
  ``phi(I_v) = phi_m/(1 + I_v^(1/2))``, ``eta_s = mu/I_v``, ``eta_n = 1/I_v``,
  inverted exactly (brentq) for I_v(mu). As a law in the seed's mu it is used
  with the shift mu' = mu_1 + (mu - mu_c), so that mu_c plays the role of mu_1.

>>> law = BoyerLaw()
>>> round(float(law.mu_of_iv(0.0289)), 6)
0.921478
>>> round(float(law.iv_of_mu(0.40)), 9)
0.000631547
>>> round(float(PowerLaw(mu_c=0.285).eta(0.385)), 3)
38.5
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq

from forcespace.errors import ParameterError
from forcespace.params import Params, require_positive, require_range

FloatArray = NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class PowerLaw(Params):
    """The seed's law eta = K mu (mu - mu_c)^-2 (seed Eq. 7; SI Eq. eta_mu_SI).

    ``d ln eta/d mu = 1/mu - 2/(mu - mu_c)``. For mu <= mu_c the suspension is
    jammed and eta is +inf.
    """

    mu_c: float = 0.285  # jamming friction coefficient [1]
    prefactor: float = 1.0  # K [eta0]

    def validate(self) -> None:
        require_range("mu_c", self.mu_c, 0.0, None, lo_open=True)
        require_positive("prefactor", self.prefactor)

    def eta(self, mu: ArrayLike) -> FloatArray:
        """Relative viscosity K mu (mu - mu_c)^-2 [eta0]; +inf where mu <= mu_c."""
        mu = np.asarray(mu, dtype=float)
        gap = mu - self.mu_c
        with np.errstate(divide="ignore", invalid="ignore"):
            out = self.prefactor * mu / gap**2
        return np.where(gap > 0, out, np.inf)

    def dlneta_dmu(self, mu: ArrayLike) -> FloatArray:
        """d ln eta / d mu = 1/mu - 2/(mu - mu_c) [1]; NaN where mu <= mu_c."""
        mu = np.asarray(mu, dtype=float)
        gap = mu - self.mu_c
        with np.errstate(divide="ignore", invalid="ignore"):
            out = 1.0 / mu - 2.0 / gap
        return np.where(gap > 0, out, np.nan)


@dataclasses.dataclass(frozen=True)
class BoyerLaw(Params):
    """Boyer-Guazzelli-Pouliquen mu(I_v) rheology with exact inversion (METHODS.md 4.1).

    ``eta_s = mu/I_v`` and ``eta_n = P/(eta_f gamma_dot) = 1/I_v``. As a law in the
    seed's friction coefficient, ``eta(mu) = mu'/I_v(mu')`` with
    ``mu' = mu_1 + (mu - mu_c)`` (``mu_c = None`` means mu_c = mu_1, i.e. no shift).
    """

    mu_1: float = 0.32
    mu_2: float = 0.7
    i_0: float = 0.005
    phi_m: float = 0.585
    mu_c: float | None = None  # shift: mu_c is mapped onto mu_1 [1]

    def validate(self) -> None:
        require_positive("mu_1", self.mu_1)
        require_range("mu_2", self.mu_2, self.mu_1, None, lo_open=True)
        require_positive("i_0", self.i_0)
        require_range("phi_m", self.phi_m, 0.0, 1.0, lo_open=True, hi_open=True)
        if self.mu_c is not None:
            require_positive("mu_c", self.mu_c)

    # --- the law in I_v ---------------------------------------------------------
    def mu_of_iv(self, iv: ArrayLike) -> FloatArray:
        """mu(I_v) = mu_1 + (mu_2 - mu_1)/(1 + I_0/I_v) + I_v + (5/2) phi_m sqrt(I_v)."""
        iv = np.asarray(iv, dtype=float)
        return (
            self.mu_1
            + (self.mu_2 - self.mu_1) * iv / (iv + self.i_0)
            + iv
            + 2.5 * self.phi_m * np.sqrt(iv)
        )

    def dmu_div(self, iv: ArrayLike) -> FloatArray:
        """d mu / d I_v = (mu_2 - mu_1) I_0/(I_v + I_0)^2 + 1 + (5/4) phi_m I_v^(-1/2)."""
        iv = np.asarray(iv, dtype=float)
        with np.errstate(divide="ignore"):
            return (
                (self.mu_2 - self.mu_1) * self.i_0 / (iv + self.i_0) ** 2
                + 1.0
                + 1.25 * self.phi_m / np.sqrt(iv)
            )

    def phi_of_iv(self, iv: ArrayLike) -> FloatArray:
        """phi(I_v) = phi_m / (1 + I_v^(1/2))."""
        return self.phi_m / (1.0 + np.sqrt(np.asarray(iv, dtype=float)))

    def iv_of_phi(self, phi: ArrayLike) -> FloatArray:
        """Inverse of phi(I_v) along the steady curve: I_v = (phi_m/phi - 1)^2."""
        phi = np.asarray(phi, dtype=float)
        if np.any((phi <= 0) | (phi >= self.phi_m)):
            raise ParameterError(f"phi must lie in (0, phi_m={self.phi_m})")
        return (self.phi_m / phi - 1.0) ** 2

    def iv_of_mu(self, mu: ArrayLike) -> FloatArray:
        """Exact inverse I_v(mu) of the monotonic mu(I_v) (brentq); 0 at mu <= mu_1."""
        mu_arr = np.asarray(mu, dtype=float)
        out = np.empty(mu_arr.shape)
        for idx, m in np.ndenumerate(mu_arr):
            out[idx] = self._invert(float(m))
        return out

    def _invert(self, m: float) -> float:
        if not math.isfinite(m):
            return math.nan
        if m <= self.mu_1:
            return 0.0
        hi = 1.0
        while float(self.mu_of_iv(hi)) < m:
            hi *= 4.0
        return float(
            brentq(lambda x: float(self.mu_of_iv(x)) - m, 0.0, hi, xtol=1e-300, rtol=1e-14)
        )

    # --- as a law in the seed's mu ----------------------------------------------
    def _shifted(self, mu: ArrayLike) -> FloatArray:
        mu = np.asarray(mu, dtype=float)
        return mu if self.mu_c is None else mu - self.mu_c + self.mu_1

    def eta(self, mu: ArrayLike) -> FloatArray:
        """Shear viscosity mu'/I_v(mu') [eta_f], +inf where mu' <= mu_1."""
        mp = self._shifted(mu)
        iv = self.iv_of_mu(mp)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(iv > 0, mp / iv, np.inf)

    def dlneta_dmu(self, mu: ArrayLike) -> FloatArray:
        """d ln eta/d mu = 1/mu' - 1/(I_v dmu/dI_v) (implicit differentiation)."""
        mp = self._shifted(mu)
        iv = self.iv_of_mu(mp)
        with np.errstate(divide="ignore", invalid="ignore"):
            out = 1.0 / mp - 1.0 / (iv * self.dmu_div(iv))
        return np.where(iv > 0, out, np.nan)


ConstitutiveLaw = PowerLaw | BoyerLaw
"""Any law with ``eta(mu)`` and ``dlneta_dmu(mu)``."""


def make_law(kind: str, mu_c: float, prefactor: float = 1.0) -> ConstitutiveLaw:
    """Build the law named ``kind`` ("power" or "boyer") with jamming point ``mu_c``.

    For "boyer", ``prefactor`` is ignored (the law carries its own scale).
    """
    if kind == "power":
        return PowerLaw(mu_c=mu_c, prefactor=prefactor)
    if kind == "boyer":
        return BoyerLaw(mu_c=mu_c)
    raise ParameterError(f"law={kind!r} must be one of 'power', 'boyer'")


def fit_power_prefactor(eta: ArrayLike, mu: ArrayLike, mu_c: float) -> tuple[float, float]:
    """Least-squares K in ln eta = ln K + ln[mu (mu - mu_c)^-2] over points with mu > mu_c.

    Returns (K, relative standard error of K). Used to put the theory's viscosity on
    the simulations' scale (SI figure eta against mu).

    >>> mu = np.array([0.3, 0.35, 0.4])
    >>> k, _ = fit_power_prefactor(2.0 * mu / (mu - 0.285) ** 2, mu, 0.285)
    >>> round(k, 12)
    2.0
    """
    eta = np.asarray(eta, dtype=float).ravel()
    mu = np.asarray(mu, dtype=float).ravel()
    ok = np.isfinite(eta) & np.isfinite(mu) & (mu > mu_c) & (eta > 0)
    if not np.any(ok):
        raise ParameterError(f"no simulated point has mu > mu_c={mu_c} to fit the prefactor")
    resid = np.log(eta[ok]) - np.log(mu[ok] / (mu[ok] - mu_c) ** 2)
    n = int(ok.sum())
    sem = float(np.std(resid, ddof=1) / math.sqrt(n)) if n > 1 else math.nan
    return float(math.exp(resid.mean())), sem
