"""Pair force laws of the LF_DEM model in 2D (METHODS.md 2.3-2.6), as compiled kernels.

Code units: lengths [a], forces [F0], resistances divided by 6 pi eta0, so the
one-body drag of particle i is a_i (translation) and (4/3) a_i^3 (rotation about z).
Each particle has three unknowns (U_x, U_y, Omega_z).

Pair geometry: particles 1 and 2 (radii a1, a2, lambda = a2/a1), branch r = x2 - x1,
unit normal n = r/|r|, tangent t = z x n = (-n_y, n_x), reduced gap
xi = 2|r|/(a1 + a2) - 2, surface gap h = |r| - a1 - a2.

Lubrication as a dissipative form on three relative modes (METHODS.md 2.4):

* squeeze    v_n = n . (U2 - U1),
* slip       v_s = t . (U2 - U1) - c1 Omega_1 - c2 Omega_2, c_k = |r| a_k/(a1 + a2),
* rotation   v_q = Omega_2 - Omega_1,

    D = X v_n^2 + A v_s^2 + 2 B v_s v_q + C v_q^2,

with (code units, c_N = 1/(xi + delta), c_L = ln(1/(xi + delta)), 0 where c_N <= 1)

* X = a1 X^A_11 = a1 [2 lambda^2/(1+lambda)^3] c_N          (Jeffrey & Onishi 1984, squeeze),
* A = a1 Y^A_11 = a1 (4/15) lambda(2+lambda+2 lambda^2)/(1+lambda)^3 c_L,
* B = -b11 - A c1, with b11 = (2/3) a1^2 Y^B_11, Y^B_11 = -(1/5) lambda(4+lambda)/(1+lambda)^2 c_L,
* C = c11 - A c1^2 - 2 B c1, with c11 = (4/3) a1^3 Y^C_11, Y^C_11 = (2/5) lambda/(1+lambda) c_L.

The form reproduces J&O's A_11, B~_11 and C_11 exactly, and, by construction,
vanishes for any rigid-body motion of the pair (translation or rotation): this
is the J&O symmetry relations (Y^A_12 = -2/(1+lambda) Y^A_11, ...) made exact at
every gap, rather than only at contact. Forces follow as F = -dD/2dU:

    F_2 = -(X v_n) n - (A v_s + B v_q) t = -F_1,
    T_1 = c1 (A v_s + B v_q) + (B v_s + C v_q),
    T_2 = c2 (A v_s + B v_q) - (B v_s + C v_q).

In contact (h <= 0) the same form is the contact dashpot: X uses 4 k_n t_c in place
of c_N, the tangential terms c_L = ln(1/delta) (METHODS.md 2.5).

>>> round(squeeze_coefficient(1.0, 1.0, 0.0, 1e-3), 6)
250.0
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True)
def g1_xa(lam: float) -> float:
    """J&O leading squeeze function g1(lambda) = 2 lambda^2/(1+lambda)^3 (X^A_11 = g1/xi)."""
    return 2.0 * lam * lam / (1.0 + lam) ** 3


@njit(cache=True)
def g2_ya(lam: float) -> float:
    """Y^A_11 log coefficient (4/15) lambda (2 + lambda + 2 lambda^2)/(1+lambda)^3."""
    return (4.0 / 15.0) * lam * (2.0 + lam + 2.0 * lam * lam) / (1.0 + lam) ** 3


@njit(cache=True)
def g2_yb(lam: float) -> float:
    """Y^B_11 log coefficient -(1/5) lambda (4 + lambda)/(1+lambda)^2."""
    return -0.2 * lam * (4.0 + lam) / (1.0 + lam) ** 2


@njit(cache=True)
def g2_yc(lam: float) -> float:
    """Y^C_11 log coefficient (2/5) lambda/(1+lambda)."""
    return 0.4 * lam / (1.0 + lam)


@njit(cache=True)
def g4_yc(lam: float) -> float:
    """Y^C_12 log coefficient (4/5) lambda^2/(1+lambda)^4 (used by tests only)."""
    return 0.8 * lam * lam / (1.0 + lam) ** 4


@njit(cache=True)
def squeeze_coefficient(a1: float, a2: float, xi: float, delta: float) -> float:
    """Squeeze resistance X = a1 g1(lambda)/(xi + delta) [F0/(gamma_dot0 a)], symmetric in 1, 2.

    For two unit spheres F = (1/4) v/(xi + delta) in code units, i.e. Reynolds'
    (3/2) pi eta0 a^2 v/h (METHODS.md 2.4).
    """
    return a1 * g1_xa(a2 / a1) / (xi + delta)


@njit(cache=True)
def lubrication_form(
    a1: float, a2: float, r: float, c_n: float, c_l: float, tangential: bool
) -> tuple[float, float, float, float, float, float]:
    """Coefficients (X, A, B, C, c1, c2) of the dissipative pair form (module docstring).

    ``c_n`` multiplies the squeeze term (1/(xi+delta), or 4 k_n t_c in contact),
    ``c_l`` the log terms (ln(1/(xi+delta)), or ln(1/delta) in contact).
    """
    lam = a2 / a1
    x = a1 * g1_xa(lam) * c_n
    c1 = r * a1 / (a1 + a2)
    c2 = r * a2 / (a1 + a2)
    if not tangential or c_l <= 0.0:
        return x, 0.0, 0.0, 0.0, c1, c2
    aa = a1 * g2_ya(lam) * c_l
    b11 = (2.0 / 3.0) * a1 * a1 * g2_yb(lam) * c_l
    c11 = (4.0 / 3.0) * a1 * a1 * a1 * g2_yc(lam) * c_l
    bb = -b11 - aa * c1
    cc = c11 - aa * c1 * c1 - 2.0 * bb * c1
    return x, aa, bb, cc, c1, c2


@njit(cache=True)
def repulsion_magnitude(a1: float, a2: float, h: float, debye: float) -> float:
    """F_R = F0 a1 a2/(a1 + a2) exp(-h/lambda) for h > 0, its contact value for h <= 0 [F0].

    Repulsive, along n (METHODS.md 2.6).
    """
    pref = a1 * a2 / (a1 + a2)
    if h <= 0.0:
        return pref
    return pref * math.exp(-h / debye)


@njit(cache=True)
def normal_spring(kn: float, a1: float, a2: float, h: float) -> float:
    """Normal contact force k_n abar |h| for h <= 0, abar = (a1 + a2)/2 [F0] (METHODS.md 2.5)."""
    if h >= 0.0:
        return 0.0
    return kn * 0.5 * (a1 + a2) * (-h)
