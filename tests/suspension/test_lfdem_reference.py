"""Our pair laws against real LF_DEM output (shared/lfdem-sample, N = 500, phi = 0.76).

Given LF_DEM's own positions and velocities, the lubrication forces of every
non-contact pair computed by forcespace must match the ones LF_DEM wrote: this
checks the Jeffrey-Onishi signs (squeeze, shear and the rotation couplings Y^B, Y^C),
the tangent convention and the Lees-Edwards image velocities on data we did not make.
LF_DEM evaluates the strain part at the contact distance (an O(xi) difference,
METHODS.md 2.4), hence the percent-level scatter.
"""

from __future__ import annotations

import numpy as np
import pytest

from forcespace.suspension import kernels, laws
from sample_paths import LFDEM_INT as INT
from sample_paths import LFDEM_PAR as PAR
from sample_paths import requires_lfdem_sample


def _frame_geometry(s):
    """(velocity vector (3N,), pair distances, unit normals, radii of i, radii of j)."""
    u = np.column_stack((s.velocities, s.angular_velocities)).ravel()
    br = s.branch_vectors
    r = np.linalg.norm(br, axis=1)
    return u, r, br / r[:, None], s.radii[s.pair_i], s.radii[s.pair_j]


@requires_lfdem_sample
def test_lubrication_matches_lfdem_output():
    from forcespace.io.lfdem import load_lfdem

    run = load_lfdem(PAR, INT)
    for s in run.snapshots:
        u, r, nv, ai, aj = _frame_geometry(s)
        xi = 2 * r / (ai + aj) - 2
        free = s.contact_state == 0
        coef = np.zeros((r.size, 6))
        for k in np.flatnonzero(free):
            c_n = 1.0 / (xi[k] + 1e-3)
            coef[k] = laws.lubrication_form(ai[k], aj[k], r[k], c_n, max(np.log(c_n), 0.0), True)
        form = kernels.PairForm(s.pair_i, s.pair_j, s.pair_shift, nv, coef, free)
        f = kernels.resistive_forces(u, s.shear_rate, s.box_size[1], form).force
        ref = s.force_lubrication
        m = free & (np.linalg.norm(ref, axis=1) > 1e-6)
        assert m.sum() > 300
        tv = np.column_stack((-nv[:, 1], nv[:, 0]))
        for basis in (nv, tv):
            ours = (f * basis).sum(axis=1)[m]
            theirs = (ref * basis).sum(axis=1)[m]
            slope = np.dot(ours, theirs) / np.dot(theirs, theirs)
            assert slope == pytest.approx(1.0, abs=0.02)
            assert np.corrcoef(ours, theirs)[0, 1] > 0.995
        fn_ours = (f * nv).sum(axis=1)[m]
        fn_ref = (ref * nv).sum(axis=1)[m]
        assert np.median(np.abs(fn_ours - fn_ref) / np.abs(fn_ref)) < 0.05


@requires_lfdem_sample
def test_normal_contact_force_matches_lfdem_output():
    """Spring k_n abar |h| plus normal dashpot 4 k_n t_c (k_n = 2000) against LF_DEM's F_cn."""
    from forcespace.io.lfdem import load_lfdem

    run = load_lfdem(PAR, INT)
    for s in run.snapshots:
        u, r, nv, ai, aj = _frame_geometry(s)
        c = s.contact_state != 0
        coef = np.zeros((r.size, 6))
        for k in np.flatnonzero(c):
            coef[k] = laws.lubrication_form(ai[k], aj[k], r[k], 4 * 2000 * 1e-3, np.log(1e3), True)
        form = kernels.PairForm(s.pair_i, s.pair_j, s.pair_shift, nv, coef, c)
        f = kernels.resistive_forces(u, s.shear_rate, s.box_size[1], form).force
        spring = np.array(
            [laws.normal_spring(2000.0, a, b, x) for a, b, x in zip(ai, aj, r - ai - aj)]
        )
        ours = (spring + (f * nv).sum(axis=1))[c]
        ref = (s.force_contact * nv).sum(axis=1)[c]
        assert np.dot(ours, ref) / np.dot(ref, ref) == pytest.approx(1.0, abs=0.005)
        assert np.median(np.abs(ours - ref) / np.abs(ref)) < 0.02
