from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from forcespace.suspension.laws import lubrication_form, normal_spring, repulsion_magnitude
from forcespace.suspension.snapshot import ContactState


class PairLaw(NamedTuple):
    """The constants of the pair force laws, in code units (METHODS.md 2.3-2.6)."""

    kn: float  # normal contact stiffness k_n [F0/a]
    kt: float  # tangential contact stiffness k_t [F0/a]
    mu_f: float  # Coulomb friction coefficient (0: frictionless contacts)
    t_c: float  # contact relaxation time; normal dashpot 4 k_n t_c [1/gamma_dot0]
    delta: float  # lubrication regularization delta in 1/(xi + delta)
    gap_max: float  # lubrication range in reduced gap xi
    debye: float  # Debye length of the repulsion [a]
    tangential: bool  # tangential lubrication modes (False: squeeze mode only)


class PairTerms(NamedTuple):
    """Per-pair geometry, resistance form and position-dependent forces (E pairs)."""

    normal: np.ndarray  # (E, 2) unit vector n = r/|r|
    branch: np.ndarray  # (E, 2) branch vector r [a]
    gap: np.ndarray  # (E,) reduced gap xi = 2 r/(a_i + a_j) - 2
    active: np.ndarray  # (E,) bool: in contact or within the lubrication range
    coef: np.ndarray  # (E, 6) dissipative form (X, A, B, C, c1, c2) of laws.lubrication_form
    f_spring: np.ndarray  # (E, 2) contact spring force by i on j [F0]
    f_rep: np.ndarray  # (E, 2) repulsive force by i on j [F0]
    tq_spring: np.ndarray  # (E, 2) spring torques on (i, j) [F0 a]
    xi_t: np.ndarray  # (E, 2) tangential stretch after the contact update [a]
    contact_state: np.ndarray  # (E,) int8 ContactState after the contact update


class PairForm(NamedTuple):
    """What the resistive kernels read of a pair list: indices, images and the form."""

    pair_i: np.ndarray  # (E,) int64
    pair_j: np.ndarray  # (E,) int64
    shift: np.ndarray  # (E, 2) int64 image shift (n1, n2)
    normal: np.ndarray  # (E, 2) unit vector n
    coef: np.ndarray  # (E, 6) (X, A, B, C, c1, c2)
    active: np.ndarray  # (E,) bool


class ResistiveForces(NamedTuple):
    """Resistive (lubrication/dashpot) pair forces of a velocity field."""

    force: np.ndarray  # (E, 2) by i on j [F0]
    torque: np.ndarray  # (E, 2) on (i, j) [F0 a]
    slip: np.ndarray  # (E,) slip velocity v_s [gamma_dot0 a]


@njit(cache=True, inline="always")
def _store_form(coef, k, form):
    """Row ``k`` of a (P, 6) form table: (X, A, B, C, c1, c2) of lubrication_form."""
    x, aa, bb, cc, c1, c2 = form
    coef[k, 0] = x
    coef[k, 1] = aa
    coef[k, 2] = bb
    coef[k, 3] = cc
    coef[k, 4] = c1
    coef[k, 5] = c2


@njit(cache=True)
def pair_terms(pos, radii, pair_i, pair_j, shift, cell, xi_t, law):  # pragma: no cover - compiled
    """Geometry, contact state machine and the position-dependent pair forces.

    Contact update (METHODS.md 2.5): a pair with h <= 0 is in contact; its
    tangential stretch xi_t is projected onto the current tangent plane and capped
    by the Coulomb law k_t abar |xi_t| <= mu_f F_n (sliding) ; a pair that opens
    loses its stretch. ``law`` is a :class:`PairLaw`; returns :class:`PairTerms`.
    """
    kn, kt, mu_f, t_c = law.kn, law.kt, law.mu_f, law.t_c
    delta, gap_max, debye, tangential = law.delta, law.gap_max, law.debye, law.tangential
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
                st = ContactState.STICKING
                if kt * abar * abs(u) > mu_f * fn:
                    u = math.copysign(mu_f * fn / (kt * abar), u)
                    st = ContactState.SLIDING
                st_new[k] = st
            else:
                st_new[k] = ContactState.FRICTIONLESS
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
        _store_form(coef, k, lubrication_form(a1, a2, r, c_n, c_l, tangential))
    return PairTerms(normal, branch, gap, active, coef, f_spring, f_rep, tq_spring, xi_new, st_new)


@njit(cache=True)
def add_spring_stiffness(coef, state, radii, pair_i, pair_j, kn_dt, kt_dt):  # pragma: no cover
    """Add the contact springs' k dt to the dissipative form of contact pairs, in place.

    X += k_n dt abar on every contact (the normal spring k_n abar |h|), A += k_t dt abar
    on sticking contacts (the tangential spring k_t abar u; a sliding contact's force is
    capped by Coulomb and has no tangential stiffness). See step.py, "implicit".
    """
    for k in range(coef.shape[0]):
        s = state[k]
        if s == ContactState.NONE:
            continue
        abar = 0.5 * (radii[pair_i[k]] + radii[pair_j[k]])
        coef[k, 0] += kn_dt * abar
        if s == ContactState.STICKING:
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
def resistive_forces(u, rate, ly, form):  # pragma: no cover - compiled
    """:class:`ResistiveForces` of the :class:`PairForm` ``form`` for velocities u (3N,).

    Forces by i on j (E, 2), torques (E, 2) on (i, j), slip v_s (E,); the image of j
    across n2 cells moves with (n2 rate L_y, 0) relative to j (Lees-Edwards).
    """
    pair_i, pair_j, shift, normal, coef, active = form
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
    return ResistiveForces(force, torque, slip)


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
def affine_rhs(pos, radii, ly, form):  # pragma: no cover - compiled
    """b_H (3N,): R_Stokes U_inf-hat plus the pair forces of the LE image motion, at unit rate.

    ``form`` is the :class:`PairForm` of the pair list.

    U_inf-hat(x) = (y, 0), Omega_inf-hat = -1/2 (METHODS.md 2.2, 2.8).
    """
    n = radii.shape[0]
    b = np.zeros(3 * n)
    for p in range(n):
        a = radii[p]
        b[3 * p] = a * pos[p, 1]
        b[3 * p + 2] = -(2.0 / 3.0) * a * a * a
    zero = np.zeros(3 * n)
    res = resistive_forces(zero, 1.0, ly, form)
    b += gather(n, form.pair_i, form.pair_j, res.force, res.torque)
    return b


# --- LF_DEM's lubrication choices (SuspensionParams.lubrication_distance, lubrication_stress) --


@njit(cache=True)
def contact_distance_forms(coef, gap, radii, pair_i, pair_j, free, delta, tangential):
    """A copy of ``coef`` with the ``free`` pairs' forms evaluated at r = a1 + a2.

    :func:`forcespace.suspension.laws.lubrication_form` at the contact distance: the same
    X, A, B, C functions of the gap (c_N = 1/(xi + delta), c_L = ln c_N), but the lever
    arms c_k = a_k, so that the form's tangential and rotational couplings are Jeffrey &
    Onishi's at-contact tensors (J&O 1984 eqs. 1.6; LF_DEM's resistance matrix). Such a
    form is not invariant under a rigid rotation of a pair at r > a1 + a2, so it must act
    on non-affine velocities (step.py does this through the strain drive).
    """
    out = coef.copy()
    for k in range(coef.shape[0]):
        if not free[k]:
            continue
        a1 = radii[pair_i[k]]
        a2 = radii[pair_j[k]]
        c_n = 1.0 / (gap[k] + delta)
        c_l = math.log(c_n) if c_n > 1.0 else 0.0
        _store_form(out, k, lubrication_form(a1, a2, a1 + a2, c_n, c_l, tangential))
    return out


@njit(cache=True)
def strain_drive(coef, normal, distance, mask):  # pragma: no cover - compiled
    """Forces (E, 2) by i on j and torques (E, 2) on (i, j) of the unit-rate strain drive.

    The pair form's resistive force when pair k moves apart with the pure strain of
    simple shear at separation ``distance[k]`` (E_xy = 1/2, no rotation):
    v_n = d n.E.n = d n_x n_y, v_s = d t.E.n = d (n_x^2 - n_y^2)/2, v_q = 0. At
    d = |r| and the form at r, this is the pair force of the affine flow (the form vanishes
    on the affine rotation); at d = a1 + a2 and the form at a1 + a2 it is Jeffrey & Onishi's
    G~:E force and H~:E torques (the identities in forcespace.suspension.laws), LF_DEM's
    R_FE:E.
    """
    e = coef.shape[0]
    force = np.zeros((e, 2))
    torque = np.zeros((e, 2))
    for k in range(e):
        if not mask[k]:
            continue
        nx = normal[k, 0]
        ny = normal[k, 1]
        d = distance[k]
        vn = d * nx * ny
        vs = d * 0.5 * (nx * nx - ny * ny)
        ft = coef[k, 1] * vs
        force[k, 0] = -coef[k, 0] * vn * nx + ft * ny
        force[k, 1] = -coef[k, 0] * vn * ny - ft * nx
        torque[k, 0] = coef[k, 4] * ft + coef[k, 2] * vs
        torque[k, 1] = coef[k, 5] * ft - coef[k, 2] * vs
    return force, torque


def unit_affine_velocity(positions: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """(3N,) the imposed flow at unit rate: U_inf = (y, 0), Omega_inf = -1/2 [gamma_dot0 a]."""
    n = radii.shape[0]
    u = np.zeros(3 * n)
    u[0::3] = positions[:, 1]
    u[2::3] = -0.5
    return u


def stresslet_forces(
    u_na: np.ndarray, rate: float, ly: float, form0: PairForm, radii_sum: np.ndarray
) -> np.ndarray:
    """(E, 2) the pair forces f^JO by i on j whose dipole (a1 + a2) n (x) f^JO is J&O's stresslet.

    ``u_na`` (3N,) non-affine velocities (U - rate U_inf-hat, Omega - rate Omega_inf-hat),
    ``form0`` the pair forms at the contact distance (:func:`contact_distance_forms`) with
    ``active`` the pairs to include, ``radii_sum`` (E,) a1 + a2: f^JO = -R(a1 + a2) V +
    rate G~:E (laws, block comment). The stress of pair k is -(1/A) sym((a1 + a2) n (x)
    f^JO_k), as :func:`virial` of the branch vectors (a1 + a2) n.
    """
    f = resistive_forces(u_na, 0.0, ly, form0).force
    if rate != 0.0:
        f = f + rate * strain_drive(form0.coef, form0.normal, radii_sum, form0.active)[0]
    return f
