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


# --- Jeffrey & Onishi's stresslet functions (METHODS.md 2.4, 2.7) --------------------------
#
# The pair stresslet of the leading singular lubrication terms (Jeffrey & Onishi 1984;
# Jeffrey 1992, whose G~, H~ and M tensors give it) is
#
#     S^a = -sum_b [G~^{ab} . V^b + H~^{ab} . W^b] + M^{ab} : E,
#
# with V, W the non-affine velocities U - U_inf, Omega - Omega_inf and E the rate of
# strain (E_xy = rate/2 in simple shear). In 2D (n = (n_x, n_y), t = z x n, Omega about
# z), without the trace removal (LF_DEM keeps the traces so that the pressure is there):
#
#     G~^{ab} . V = X^G_ab (n . V) nn + 2 Y^G_ab (t . V) sym(n t),
#     H~^{ab} . W = 2 Y^H_ab W sym(n t),
#     M^{ab} : E  = (3/2) X^M_ab (n.E.n) nn + 2 Y^M_ab (t.E.n) sym(n t),
#
# each divided by 6 pi eta0 (METHODS.md 2.4, "dimensional prefactors"): with s = 2 a_1,
# 2 a_2 for the 11 and 22 parts and s = a1 + a2 for the 12 and 21 parts, G carries s^2/6,
# H s^3/6 and M (5/36) s^3. The coefficient functions of lambda are METHODS.md 2.4's
# list; c_N multiplies the X functions, c_L the Y functions.
#
# Identities (exact for every lambda; tests/suspension/test_lfdem_choices.py): the scaled sums are
# X^G: X (a1 + a2), Y^G: A (a1 + a2)/2, Y^H: -b11 (a1 + a2)/2 and (A (a1 + a2) + b11)(a1 + a2)/2,
# X^M: (2/3) X (a1 + a2)^2, Y^M: A (a1 + a2)^2/2, with X, A, b11 of :func:`lubrication_form`.
# So the stresslet is the dipole (a1 + a2) n (x) f of the pair force f that the same
# tensors give, the resistance form evaluated at r = a1 + a2 acting on the non-affine
# velocities plus the strain drive at a1 + a2 (kernels.stresslet_forces).


@njit(cache=True)
def g1_xg(lam: float) -> float:
    """X^G_11 coefficient (3/2) g1(lambda) = 3 lambda^2/(1+lambda)^3 (times c_N)."""
    return 3.0 * lam * lam / (1.0 + lam) ** 3


@njit(cache=True)
def g2_yg(lam: float) -> float:
    """Y^G_11 coefficient (1/10) lambda (4 - lambda + 7 lambda^2)/(1+lambda)^3 (times c_L)."""
    return 0.1 * lam * (4.0 - lam + 7.0 * lam * lam) / (1.0 + lam) ** 3


@njit(cache=True)
def g2_yh(lam: float) -> float:
    """Y^H_11 coefficient (1/10) lambda (2 - lambda)/(1+lambda)^2 (times c_L)."""
    return 0.1 * lam * (2.0 - lam) / (1.0 + lam) ** 2


@njit(cache=True)
def g5_yh(lam: float) -> float:
    """Y^H_12 coefficient before 8/(1+lambda)^3: (1/20) lambda^2 (1 + 7 lambda)/(1+lambda)^2."""
    return 0.05 * lam * lam * (1.0 + 7.0 * lam) / (1.0 + lam) ** 2


@njit(cache=True)
def g1_xm(lam: float) -> float:
    """X^M_11 coefficient (6/5) lambda^2/(1+lambda)^3 (times c_N)."""
    return 1.2 * lam * lam / (1.0 + lam) ** 3


@njit(cache=True)
def g4_xm(lam: float) -> float:
    """X^M_12 coefficient before 8/(1+lambda)^3: (6/5) lambda^3/(1+lambda)^3."""
    return 1.2 * lam**3 / (1.0 + lam) ** 3


@njit(cache=True)
def g2_ym(lam: float) -> float:
    """Y^M_11 coefficient (6/25) lambda (1 - lambda + 4 lambda^2)/(1+lambda)^3 (times c_L)."""
    return 0.24 * lam * (1.0 - lam + 4.0 * lam * lam) / (1.0 + lam) ** 3


@njit(cache=True)
def g5_ym(lam: float) -> float:
    """Y^M_12 coefficient before 8/(1+l)^3: (3/50) l^2 (7 - 10 l + 7 l^2)/(1+l)^3, l = lambda."""
    return 0.06 * lam * lam * (7.0 - 10.0 * lam + 7.0 * lam * lam) / (1.0 + lam) ** 3


def jeffrey_onishi_stresslet(
    a1: float,
    a2: float,
    c_n: float,
    c_l: float,
    normal: tuple[float, float],
    dv: tuple[float, float],
    w1: float,
    w2: float,
    rate: float,
    tangential: bool = True,
) -> tuple[float, float, float]:
    """(xx, xy, yy) of the pair stresslet S^1 + S^2 [F0 a], straight from J&O's tensors.

    ``dv`` = V^2 - V^1 is the non-affine relative velocity, ``w1``, ``w2`` the non-affine
    angular velocities, ``rate`` the shear rate (E_xy = rate/2); the tensors are the ones in
    the block comment above. The stress contribution (tension positive) is S/(L_x L_y).
    Translation invariance makes the G~ part depend on dv only (X^G_11 + X^G_12 = 0 after
    scaling, likewise Y^G). This is the reference form: the simulator uses the equal, cheaper
    dipole form of :func:`forcespace.suspension.kernels.stresslet_forces` (tested equal).

    >>> s = jeffrey_onishi_stresslet(1.0, 1.0, 10.0, 0.0, (1.0, 0.0), (-1.0, 0.0), 0.0, 0.0, 0.0)
    >>> [round(v, 6) for v in s]  # squeeze: r0 X v_n on nn, X = 1/4 c_N, r0 = 2
    [-5.0, 0.0, 0.0]
    """
    lam = a2 / a1
    il = 1.0 / lam
    r0 = a1 + a2
    nx, ny = normal
    tx, ty = -ny, nx
    s11, s22, s12 = (2.0 * a1) ** 2 / 6.0, (2.0 * a2) ** 2 / 6.0, r0**2 / 6.0
    h11, h22, h12 = (2.0 * a1) ** 3 / 6.0, (2.0 * a2) ** 3 / 6.0, r0**3 / 6.0
    m11, m22, m12 = 5.0 * (2.0 * a1) ** 3 / 36.0, 5.0 * (2.0 * a2) ** 3 / 36.0, 5.0 * r0**3 / 36.0
    k12 = 4.0 / (1.0 + lam) ** 2  # the 12-part factor of X^G, Y^G
    k21 = 4.0 * lam * lam / (1.0 + lam) ** 2  # the 21-part factor (X_21(l) = -X_12(1/l))
    e3 = 8.0 / (1.0 + lam) ** 3
    # velocity couplings: stresslet index a, velocity index b; 11, 12, 21, 22
    xg = (s11 * g1_xg(lam), -s12 * k12 * g1_xg(lam), s12 * k21 * g1_xg(il), -s22 * g1_xg(il))
    yg = (s11 * g2_yg(lam), -s12 * k12 * g2_yg(lam), s12 * k21 * g2_yg(il), -s22 * g2_yg(il))
    yh = (h11 * g2_yh(lam), h12 * e3 * g5_yh(lam), h12 * e3 * lam**3 * g5_yh(il), h22 * g2_yh(il))
    xm = m11 * g1_xm(lam) + 2.0 * m12 * e3 * g4_xm(lam) + m22 * g1_xm(il)
    ym = m11 * g2_ym(lam) + 2.0 * m12 * e3 * g5_ym(lam) + m22 * g2_ym(il)
    v1, v2 = (0.0, 0.0), dv  # only dv matters (translation invariance)
    vn = (nx * v1[0] + ny * v1[1], nx * v2[0] + ny * v2[1])
    vt = (tx * v1[0] + ty * v1[1], tx * v2[0] + ty * v2[1])
    w = (w1, w2)
    s_nn = 0.0
    s_nt = 0.0  # coefficients of nn and of 2 sym(n t)
    for a in range(2):
        for b in range(2):
            s_nn -= xg[2 * a + b] * c_n * vn[b]
            if tangential:
                s_nt -= yg[2 * a + b] * c_l * vt[b] + yh[2 * a + b] * c_l * w[b]
    n_e_n = rate * nx * ny
    t_e_n = rate * 0.5 * (tx * ny + ty * nx)
    s_nn += 1.5 * xm * c_n * n_e_n
    if tangential:
        s_nt += ym * c_l * t_e_n
    sym_xx, sym_xy, sym_yy = nx * tx, 0.5 * (nx * ty + ny * tx), ny * ty
    return (
        s_nn * nx * nx + 2.0 * s_nt * sym_xx,
        s_nn * nx * ny + 2.0 * s_nt * sym_xy,
        s_nn * ny * ny + 2.0 * s_nt * sym_yy,
    )
