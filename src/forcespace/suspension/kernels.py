"""Compiled per-pair kernels of one time step: geometry, contact state, forces, RHS, stress.

Pairs are the Verlet list (i < j, image shift n = (n1, n2)); the branch vector is
r = x_j + n1 a1 + n2 a2 - x_i with the cell columns a1, a2. Forces are by i on j.
See :mod:`forcespace.suspension.laws` for the equations and METHODS.md 2.2-2.8.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from forcespace.suspension.laws import lubrication_form, normal_spring, repulsion_magnitude

# ContactState codes (forcespace.suspension.snapshot.ContactState)
_NONE = 0
_FRICTIONLESS = 1
_STICKING = 2
_SLIDING = 3


@njit(cache=True)
def pair_terms(
    pos,
    radii,
    pair_i,
    pair_j,
    shift,
    cell,
    xi_t,
    state,
    kn,
    kt,
    mu_f,
    t_c,
    delta,
    gap_max,
    debye,
    tangential,
):  # pragma: no cover - compiled
    """Geometry, contact state machine and the position-dependent pair forces.

    Contact update (METHODS.md 2.5): a pair with h <= 0 is in contact; its
    tangential stretch xi_t is projected onto the current tangent plane and capped
    by the Coulomb law k_t abar |xi_t| <= mu_f F_n (sliding) ; a pair that opens
    loses its stretch. Returns (normal (E,2), branch (E,2), gap xi (E,), active (E,),
    coef (E,6), f_spring (E,2), f_rep (E,2), torque_spring (E,2), xi_t' (E,2), state' (E,)).
    """
    e = pair_i.shape[0]
    normal = np.empty((e, 2))
    branch = np.empty((e, 2))
    gap = np.empty(e)
    active = np.zeros(e, dtype=np.bool_)
    coef = np.zeros((e, 6))
    f_spring = np.zeros((e, 2))
    f_rep = np.zeros((e, 2))
    tq_spring = np.zeros((e, 2))
    xi_new = np.zeros((e, 2))
    st_new = np.zeros(e, dtype=np.int8)
    log_contact = math.log(1.0 / delta)
    for k in range(e):
        i = pair_i[k]
        j = pair_j[k]
        rx = pos[j, 0] + shift[k, 0] * cell[0, 0] + shift[k, 1] * cell[0, 1] - pos[i, 0]
        ry = pos[j, 1] + shift[k, 0] * cell[1, 0] + shift[k, 1] * cell[1, 1] - pos[i, 1]
        r = math.sqrt(rx * rx + ry * ry)
        nx = rx / r
        ny = ry / r
        tx = -ny
        ty = nx
        a1 = radii[i]
        a2 = radii[j]
        asum = a1 + a2
        abar = 0.5 * asum
        xi = 2.0 * r / asum - 2.0
        h = r - asum
        normal[k, 0] = nx
        normal[k, 1] = ny
        branch[k, 0] = rx
        branch[k, 1] = ry
        gap[k] = xi
        if h <= 0.0:
            active[k] = True
            fn = normal_spring(kn, a1, a2, h)
            u = 0.0
            if mu_f > 0.0:
                u = xi_t[k, 0] * tx + xi_t[k, 1] * ty  # projection on the new tangent
                st = _STICKING
                if kt * abar * abs(u) > mu_f * fn:
                    u = math.copysign(mu_f * fn / (kt * abar), u)
                    st = _SLIDING
                st_new[k] = st
            else:
                st_new[k] = _FRICTIONLESS
            xi_new[k, 0] = u * tx
            xi_new[k, 1] = u * ty
            ft = kt * abar * u  # tangential spring force on i along t
            f_spring[k, 0] = fn * nx - ft * tx
            f_spring[k, 1] = fn * ny - ft * ty
            tq_spring[k, 0] = a1 * ft
            tq_spring[k, 1] = a2 * ft
            c_n = 4.0 * kn * t_c
            c_l = log_contact
        elif xi < gap_max:
            active[k] = True
            c_n = 1.0 / (xi + delta)
            c_l = math.log(c_n) if c_n > 1.0 else 0.0
        else:
            continue
        fr = repulsion_magnitude(a1, a2, h, debye)
        f_rep[k, 0] = fr * nx
        f_rep[k, 1] = fr * ny
        x, aa, bb, cc, c1, c2 = lubrication_form(a1, a2, r, c_n, c_l, tangential)
        coef[k, 0] = x
        coef[k, 1] = aa
        coef[k, 2] = bb
        coef[k, 3] = cc
        coef[k, 4] = c1
        coef[k, 5] = c2
    return normal, branch, gap, active, coef, f_spring, f_rep, tq_spring, xi_new, st_new


@njit(cache=True)
def add_spring_stiffness(coef, state, radii, pair_i, pair_j, kn_dt, kt_dt):  # pragma: no cover
    """Add the contact springs' k dt to the dissipative form of contact pairs, in place.

    X += k_n dt abar on every contact (the normal spring k_n abar |h|), A += k_t dt abar
    on sticking contacts (the tangential spring k_t abar u; a sliding contact's force is
    capped by Coulomb and has no tangential stiffness). See step.py, "implicit".
    """
    for k in range(coef.shape[0]):
        s = state[k]
        if s == _NONE:
            continue
        abar = 0.5 * (radii[pair_i[k]] + radii[pair_j[k]])
        coef[k, 0] += kn_dt * abar
        if s == _STICKING:
            coef[k, 1] += kt_dt * abar


@njit(cache=True)
def _pair_modes(k, u, pair_i, pair_j, shift, normal, coef, dvx):  # pragma: no cover
    """(v_n, v_s, v_q) of pair k for velocities u (3N,) and image velocity dvx along x."""
    i = pair_i[k]
    j = pair_j[k]
    nx = normal[k, 0]
    ny = normal[k, 1]
    dux = u[3 * j] + shift[k, 1] * dvx - u[3 * i]
    duy = u[3 * j + 1] - u[3 * i + 1]
    vn = nx * dux + ny * duy
    vs = -ny * dux + nx * duy - coef[k, 4] * u[3 * i + 2] - coef[k, 5] * u[3 * j + 2]
    vq = u[3 * j + 2] - u[3 * i + 2]
    return vn, vs, vq


@njit(cache=True)
def resistive_forces(u, rate, ly, pair_i, pair_j, shift, normal, coef, active):  # pragma: no cover
    """Lubrication/dashpot forces by i on j (E, 2), torques (E, 2) on (i, j), slip v_s (E,).

    u is the (3N,) velocity vector; the image of j across n2 cells moves with
    (n2 rate L_y, 0) relative to j (Lees-Edwards).
    """
    e = pair_i.shape[0]
    force = np.zeros((e, 2))
    torque = np.zeros((e, 2))
    slip = np.zeros(e)
    dvx = rate * ly
    for k in range(e):
        if not active[k]:
            continue
        vn, vs, vq = _pair_modes(k, u, pair_i, pair_j, shift, normal, coef, dvx)
        x, aa, bb, cc, c1, c2 = (
            coef[k, 0],
            coef[k, 1],
            coef[k, 2],
            coef[k, 3],
            coef[k, 4],
            coef[k, 5],
        )
        nx = normal[k, 0]
        ny = normal[k, 1]
        ft = aa * vs + bb * vq
        force[k, 0] = -x * vn * nx + ft * ny
        force[k, 1] = -x * vn * ny - ft * nx
        rot = bb * vs + cc * vq
        torque[k, 0] = c1 * ft + rot
        torque[k, 1] = c2 * ft - rot
        slip[k] = vs
    return force, torque, slip


@njit(cache=True)
def gather(n, pair_i, pair_j, force, torque):  # pragma: no cover - compiled
    """Per-particle (3N,) generalized force from pair forces by i on j and torques on (i, j)."""
    out = np.zeros(3 * n)
    for k in range(pair_i.shape[0]):
        i = pair_i[k]
        j = pair_j[k]
        out[3 * i] -= force[k, 0]
        out[3 * i + 1] -= force[k, 1]
        out[3 * j] += force[k, 0]
        out[3 * j + 1] += force[k, 1]
        out[3 * i + 2] += torque[k, 0]
        out[3 * j + 2] += torque[k, 1]
    return out


@njit(cache=True)
def virial(branch, force, area):  # pragma: no cover - compiled
    """Tension-positive stress (xx, xy, yy) = -(1/A) sum sym(r (x) f_{i->j}) [F0/a^2]."""
    sxx = 0.0
    sxy = 0.0
    syy = 0.0
    for k in range(branch.shape[0]):
        sxx -= branch[k, 0] * force[k, 0]
        syy -= branch[k, 1] * force[k, 1]
        sxy -= 0.5 * (branch[k, 0] * force[k, 1] + branch[k, 1] * force[k, 0])
    out = np.empty(3)
    out[0] = sxx / area
    out[1] = sxy / area
    out[2] = syy / area
    return out


@njit(cache=True)
def affine_rhs(pos, radii, ly, pair_i, pair_j, shift, normal, coef, active):  # pragma: no cover
    """b_H (3N,): R_Stokes U_inf-hat plus the pair forces of the LE image motion, at unit rate.

    U_inf-hat(x) = (y, 0), Omega_inf-hat = -1/2 (METHODS.md 2.2, 2.8).
    """
    n = radii.shape[0]
    b = np.zeros(3 * n)
    for p in range(n):
        a = radii[p]
        b[3 * p] = a * pos[p, 1]
        b[3 * p + 2] = -(2.0 / 3.0) * a * a * a
    zero = np.zeros(3 * n)
    f, t, _ = resistive_forces(zero, 1.0, ly, pair_i, pair_j, shift, normal, coef, active)
    b += gather(n, pair_i, pair_j, f, t)
    return b


@njit(cache=True)
def contact_counts(state):  # pragma: no cover - compiled
    """(contacts, frictional = sticking + sliding, sliding) from pair states."""
    nc = 0
    nf = 0
    ns = 0
    for k in range(state.shape[0]):
        s = state[k]
        if s != _NONE:
            nc += 1
        if s == _STICKING or s == _SLIDING:
            nf += 1
        if s == _SLIDING:
            ns += 1
    return nc, nf, ns
