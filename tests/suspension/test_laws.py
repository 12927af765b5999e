"""Analytic checks of the pair laws (METHODS.md 2.4-2.6, 2.10)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from forcespace.suspension import laws
from forcespace.suspension.kernels import PairForm, gather, resistive_forces


def _pair(lam: float, r: float, c_n: float, c_l: float, angle: float = 0.3):
    a1, a2 = 1.0, lam
    n = np.array([math.cos(angle), math.sin(angle)])
    coef = np.array([laws.lubrication_form(a1, a2, r, c_n, c_l, True)])
    return a1, a2, n, coef


def _forces(u, n, coef, rate=0.0, ly=10.0, shift=(0, 0)):
    pi = np.array([0])
    pj = np.array([1])
    sh = np.array([shift], dtype=np.int64)
    form = PairForm(pi, pj, sh, n[None, :], coef, np.array([True]))
    return resistive_forces(u, rate, ly, form)


@pytest.mark.parametrize("lam", [1.0, 1.4, 1 / 1.4])
def test_rigid_body_motions_feel_no_lubrication(lam):
    """Translation together or rigid rotation of the pair: zero force and torque."""
    r = (1.0 + lam) * 1.1
    _, _, n, coef = _pair(lam, r, 1 / 0.1, math.log(10.0))
    x1 = np.zeros(2)
    x2 = r * n
    rng = np.random.default_rng(0)
    for _ in range(5):
        v = rng.normal(size=2)
        w = rng.normal()
        centre = rng.normal(size=2)

        def rigid(x, v=v, w=w, centre=centre):
            d = x - centre
            return v + w * np.array([-d[1], d[0]])

        u = np.concatenate((rigid(x1), [w], rigid(x2), [w]))
        f, t, slip = _forces(u, n, coef)
        assert np.abs(f).max() < 1e-12 * np.abs(coef).max()
        assert np.abs(t).max() < 1e-12 * np.abs(coef).max()
        assert abs(slip[0]) < 1e-12


def test_reynolds_squeeze_law():
    """Two unit disks approaching at v: F = (3/2) pi eta0 a^2 v/h, i.e. v/(4 (xi + delta))."""
    delta = 1e-3
    for xi in (0.001, 0.01, 0.1):
        c_n = 1.0 / (xi + delta)
        _, _, n, coef = _pair(1.0, 2.0 + xi, c_n, 0.0, angle=0.0)
        v = 0.7
        u = np.array([v / 2, 0, 0, -v / 2, 0, 0])
        f, _, _ = _forces(u, n, coef)
        # force by 1 on 2 pushes 2 away (+x), magnitude v/(4(xi + delta))
        assert f[0, 0] == pytest.approx(v / (4 * (xi + delta)), rel=1e-12)
        assert f[0, 1] == pytest.approx(0.0, abs=1e-12)
        # dimensional: 6 pi eta0 * F_code with h = xi a = (3/2) pi eta0 a^2 v / h at delta -> 0
        assert 6 * math.pi * v / (4 * xi) == pytest.approx(1.5 * math.pi * v / xi)


def test_pair_forces_are_antisymmetric():
    """Newton's third law: gathered forces of one pair sum to zero for any velocities."""
    rng = np.random.default_rng(1)
    _, _, n, coef = _pair(1.4, 2.5, 20.0, math.log(20.0))
    u = rng.normal(size=6)
    f, t, _ = _forces(u, n, coef, rate=0.8, shift=(0, 1))
    g = gather(2, np.array([0]), np.array([1]), f, t).reshape(2, 3)
    assert np.abs(g[0, :2] + g[1, :2]).max() < 1e-12


@pytest.mark.parametrize("lam", [1.0, 1.4])
def test_form_reproduces_jeffrey_onishi_couplings(lam):
    """The invariant form equals J&O's A11, B11, C11 by construction and C12 at contact."""
    a1, a2 = 1.0, lam
    r = a1 + a2
    c_l = 1.0
    _, aa, bb, cc, c1, c2 = laws.lubrication_form(a1, a2, r, 0.0, c_l, True)
    # C12: torque on 1 per Omega_2, M_w1w2 = A c1 c2 + B (c2 - c1) - C
    c12_form = aa * c1 * c2 + bb * (c2 - c1) - cc
    c12_jo = (1.0 / 6.0) * r**3 * laws.g4_yc(lam) * c_l
    assert c12_form == pytest.approx(c12_jo, rel=0.02 if lam != 1.0 else 1e-12)
    # C22: torque on 2 per Omega_2 = (4/3) a2^3 Y^C_11(1/lambda)
    c22_form = aa * c2 * c2 - 2 * bb * c2 + cc
    c22_jo = (4.0 / 3.0) * a2**3 * laws.g2_yc(1 / lam) * c_l
    assert c22_form == pytest.approx(c22_jo, rel=0.02 if lam != 1.0 else 1e-12)
    # positive semi-definite tangential form
    assert aa > 0 and cc > 0 and aa * cc >= bb * bb


@pytest.mark.parametrize("lam", [1.0, 1.4])
def test_squeeze_stresslet_equals_force_dipole(lam):
    """J&O squeeze stresslet (X^G terms, nn part) = r0 F . n at contact (METHODS.md 2.4)."""
    a1, a2 = 1.0, lam
    r0 = a1 + a2
    c = 50.0
    g = laws.g1_xa
    xg0 = (2 / 3) * a1**2 * 1.5 * g(lam) * c
    xg1 = (1 / 6) * r0**2 * (-4 / (1 + lam) ** 2) * 1.5 * g(lam) * c
    xg2 = (1 / 6) * r0**2 * (4 * lam**2 / (1 + lam) ** 2) * 1.5 * g(1 / lam) * c
    xg3 = -(2 / 3) * a2**2 * 1.5 * g(1 / lam) * c
    u1n, u2n = 0.3, -0.5
    s_nn = -(xg0 + xg2) * u1n - (xg1 + xg3) * u2n
    x = a1 * g(lam) * c
    dipole = r0 * x * (u2n - u1n)  # -r (f_{1->2} . n), f_{1->2} = -X v_n n
    assert s_nn == pytest.approx(dipole, rel=1e-12)


def test_repulsion_and_spring():
    """F_R = a1 a2/(a1+a2) exp(-h/lambda), constant inside contact; spring k_n abar |h|."""
    assert laws.repulsion_magnitude(1.0, 1.0, 0.0, 0.02) == pytest.approx(0.5)
    assert laws.repulsion_magnitude(1.0, 1.4, 0.04, 0.02) == pytest.approx(
        1.4 / 2.4 * math.exp(-2.0)
    )
    assert laws.repulsion_magnitude(1.0, 1.0, -0.01, 0.02) == pytest.approx(0.5)
    assert laws.normal_spring(2000.0, 1.0, 1.4, -0.01) == pytest.approx(2000 * 1.2 * 0.01)
    assert laws.normal_spring(2000.0, 1.0, 1.4, 0.01) == 0.0
