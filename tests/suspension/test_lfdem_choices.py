"""LF_DEM's two lubrication choices (issue 17 item 5b) and LF_DEM's mu estimator (5c).

* ``lubrication_stress = "stresslet"``: the kernel's dipole form (a1 + a2) n (x) f^JO
  equals Jeffrey & Onishi's stresslet written from their tensors (laws.py), and on real
  LF_DEM output it rebuilds the imposed sigma_xy where the dipole does not;
* ``lubrication_distance = "radii_sum"``: two disks under squeeze-only lubrication carry
  the analytic pair force -X d (n.E.n)/(1 + 2X/a), d = r (centre) or a1 + a2, so the two
  choices differ by exactly r/(a1 + a2); on real LF_DEM output it reproduces the
  lubrication forces LF_DEM wrote to the file's precision;
* the defaults change no content key;
* ``mu_strain`` is the strain-weighted mean of the per-row sigma_xy/P.
"""

from __future__ import annotations

import hashlib
import json
import math

import numpy as np
import pytest

from forcespace.suspension import kernels, laws
from forcespace.suspension.params import SuspensionParams
from forcespace.suspension.state import Model, initial_state
from forcespace.suspension.step import simulator
from forcespace.suspension.summary import SummaryParams, mean_of_ratios, summarize
from forcespace.units import SIGMA0
from sample_paths import LFDEM_INT as INT
from sample_paths import LFDEM_PAR as PAR
from sample_paths import requires_lfdem_sample

from .conftest import fake_trajectory


@pytest.mark.parametrize("a1, a2", [(1.0, 1.0), (1.0, 1.4), (1.4, 1.0), (1.0, 3.0)])
@pytest.mark.parametrize("tangential", [True, False])
def test_stresslet_kernel_equals_jeffrey_onishi_tensors(a1, a2, tangential) -> None:
    rng = np.random.default_rng(7)
    for _ in range(5):
        xi = rng.uniform(0.001, 0.5)
        angle = rng.uniform(0.0, 2 * math.pi)
        n = np.array([[math.cos(angle), math.sin(angle)]])
        r = (a1 + a2) * (1 + xi / 2)
        c_n = 1.0 / (xi + 1e-3)
        c_l = max(math.log(c_n), 0.0)
        coef = np.array([laws.lubrication_form(a1, a2, r, c_n, c_l, tangential)])
        radii = np.array([a1, a2])
        pi, pj, free = np.array([0]), np.array([1]), np.array([True])
        coef0 = kernels.contact_distance_forms(
            coef, np.array([xi]), radii, pi, pj, free, 1e-3, tangential
        )
        u_na = rng.normal(size=6)
        rate = rng.uniform(0.1, 2.0)
        form0 = kernels.PairForm(pi, pj, np.zeros((1, 2), np.int64), n, coef0, free)
        f = kernels.stresslet_forces(u_na, rate, 50.0, form0, np.array([a1 + a2]))
        ours = kernels.virial(n * (a1 + a2), f, 1.0)
        dv = (u_na[3] - u_na[0], u_na[4] - u_na[1])
        theirs = laws.jeffrey_onishi_stresslet(
            a1, a2, c_n, c_l, (n[0, 0], n[0, 1]), dv, u_na[2], u_na[5], rate, tangential
        )
        np.testing.assert_allclose(ours, theirs, rtol=1e-11, atol=1e-11 * np.abs(theirs).max())


def _two_disks(xi: float, **kw):
    """Two unit disks at reduced gap xi along (1, 1)/sqrt 2 (n.E.n = 1/2), squeeze only."""
    p = SuspensionParams(
        n_particles=2, phi=0.01, control="rate", lubrication="normal", solver="splu", **kw
    )
    m = Model.from_params(p)
    r = 2.0 + xi
    x = np.array([[0.0, 0.0], [r / math.sqrt(2), r / math.sqrt(2)]])
    return initial_state(x, np.ones(2), (30.0, 30.0), m), m, p


def _unit_rate_normal_force(state, p) -> float:
    """The normal lubrication force of U_H: f(rate 2) - f(rate 1) (linear in the rate)."""
    evs = [
        simulator(Model.from_params(p.replace(shear_rate=g)), "splu").evaluate(state)
        for g in (1.0, 2.0)
    ]
    k = np.flatnonzero(evs[0].active)
    assert k.size == 1
    return float(((evs[1].f_lub - evs[0].f_lub) * evs[0].normal).sum(axis=1)[k[0]])


@pytest.mark.parametrize("xi", [0.002, 0.05, 0.2, 0.45])
def test_affine_drive_distance_scales_the_pair_force_by_r_over_radii_sum(xi) -> None:
    r, r0 = 2.0 + xi, 2.0
    x_sq = 0.25 / (xi + 1e-3)  # X = a g1(1)/(xi + delta), a = 1
    forces = {}
    for distance, d in (("centre", r), ("radii_sum", r0)):
        state, _, p = _two_disks(xi, lubrication_distance=distance)
        f = _unit_rate_normal_force(state, p)
        # by 1 on 2: f = -X (d n.E.n + v_n), v_n = 2 f/a the disks' non-affine squeeze rate
        assert f == pytest.approx(-x_sq * d * 0.5 / (1.0 + 2.0 * x_sq), rel=1e-10)
        forces[distance] = f
    assert forces["centre"] / forces["radii_sum"] == pytest.approx(r / r0, rel=1e-10)


@pytest.mark.parametrize("xi", [0.01, 0.3])
def test_stresslet_is_the_dipole_at_the_radii_sum(xi) -> None:
    """With the J&O tensors (radii_sum) the stresslet is the pair-force dipole times r0/r."""
    r, r0 = 2.0 + xi, 2.0
    lub = {}
    for stress in ("dipole", "stresslet"):
        state, m, _ = _two_disks(xi, lubrication_distance="radii_sum", lubrication_stress=stress)
        ev = simulator(m, "splu").evaluate(state)
        lub[stress] = ev.stress_unit_rate[1] - SIGMA0  # less the solvent
    assert lub["stresslet"] / lub["dipole"] == pytest.approx(r0 / r, rel=1e-10)


def test_defaults_are_lfdem_and_old_results_keep_their_choices(tmp_path) -> None:
    """The defaults are LF_DEM's choices and enter every key; forcespace's former ones
    keep the key they had before the fields existed (commit bb1e9c5) only through the
    stored files: a file written before the fields existed is read with the old values."""
    import h5py

    from forcespace.io.hdf5 import _attrs_digest, load_result, save_result

    p = SuspensionParams()
    assert (p.lubrication_stress, p.lubrication_distance) == ("stresslet", "radii_sum")
    assert set(SuspensionParams.KEY_NEUTRAL) <= set(p.to_dict())
    old = p.replace(lubrication_stress="dipole", lubrication_distance="centre")
    assert old.to_dict()["lubrication_distance"] == "centre"  # no longer the default
    for q in (p, old):
        assert SuspensionParams.from_mapping(q.to_dict()) == q
    before_fields = {k: v for k, v in old.to_dict().items() if k not in p.KEY_NEUTRAL}
    digest = hashlib.sha256(
        json.dumps(before_fields, sort_keys=True, separators=(",", ":")).encode()
    ).hexdigest()
    assert digest == "356a2bee56a8adf5e8e8ce7c24ff61a0d230044e0e695bf355333eaf3347c91c"
    path = save_result(p, tmp_path / "params.h5")
    with h5py.File(path, "a") as handle:  # as written before the two fields existed
        for name in SuspensionParams.KEY_NEUTRAL:
            del handle.attrs[name]
        handle.attrs["__attrs_sha256__"] = _attrs_digest(handle)
    assert load_result(path, SuspensionParams) == old


@pytest.mark.parametrize("combo", [("stresslet", "centre"), ("dipole", "radii_sum")])
def test_each_choice_keeps_force_balance(combo, dense_state) -> None:
    """R U = F still holds, and the stress control still imposes sigma_xy."""
    state, _, p = dense_state
    p = p.replace(lubrication_stress=combo[0], lubrication_distance=combo[1])
    m = Model.from_params(p)
    ev = simulator(m, "splu").evaluate(state, check_residual=True)
    assert ev.residual < 1e-9
    total = ev.stress.total[1]
    assert total == pytest.approx(p.sigma * SIGMA0, rel=1e-9)


# --- on real LF_DEM output -----------------------------------------------------------------


def _frame(s):
    br = s.branch_vectors
    r = np.linalg.norm(br, axis=1)
    nv = br / r[:, None]
    free = (s.contact_state == 0) & (s.gap < 0.5)
    coef = np.zeros((r.size, 6))
    for k in np.flatnonzero(free):
        c_n = 1.0 / (s.gap[k] + 1e-3)
        coef[k] = laws.lubrication_form(
            s.radii[s.pair_i[k]], s.radii[s.pair_j[k]], r[k], c_n, max(math.log(c_n), 0.0), True
        )
    u = np.column_stack((s.velocities, s.angular_velocities))
    u_na = u.copy()
    u_na[:, 0] -= s.shear_rate * s.positions[:, 1]
    u_na[:, 2] += 0.5 * s.shear_rate
    return br, nv, free, coef, u.ravel(), u_na.ravel()


@requires_lfdem_sample
def test_radii_sum_reproduces_lfdem_lubrication_forces() -> None:
    from forcespace.io.lfdem import load_lfdem

    for s in load_lfdem(PAR, INT).snapshots:
        _, nv, free, coef, u, u_na = _frame(s)
        form = kernels.PairForm(s.pair_i, s.pair_j, s.pair_shift, nv, coef, free)
        coef0 = kernels.contact_distance_forms(
            coef, s.gap, s.radii, s.pair_i, s.pair_j, free, 1e-3, True
        )
        r0 = s.radii[s.pair_i] + s.radii[s.pair_j]
        ly = float(s.box_size[1])
        centre = kernels.resistive_forces(u, s.shear_rate, ly, form).force
        radii_sum = kernels.stresslet_forces(u_na, s.shear_rate, ly, form._replace(coef=coef0), r0)
        ref = s.force_lubrication
        m = free & (np.linalg.norm(ref, axis=1) > 1e-6)
        tv = np.column_stack((-nv[:, 1], nv[:, 0]))
        for basis in (nv, tv):
            theirs = (ref * basis).sum(axis=1)[m]
            err = {
                name: np.median(np.abs((f * basis).sum(axis=1)[m] - theirs) / np.abs(theirs))
                for name, f in (("centre", centre), ("radii_sum", radii_sum))
            }
            assert err["radii_sum"] < 1e-4  # the file's six digits
            assert err["centre"] > 1e-2  # the O(xi) difference of the strain drive


@requires_lfdem_sample
def test_stresslet_rebuilds_lfdem_imposed_stress() -> None:
    """LF_DEM holds sigma_xy = 10 sigma0: its stress is the stresslet, not the dipole."""
    from forcespace.io.lfdem import load_lfdem

    for s in load_lfdem(PAR, INT).snapshots:
        br, nv, free, _, _, u_na = _frame(s)
        area = float(s.box_size[0] * s.box_size[1])
        f_lub = s.force_lubrication
        rest = kernels.virial(br, s.force_contact + s.force_repulsion, area)[1]
        rest += s.shear_rate * SIGMA0
        dipole = kernels.virial(br, np.where(free[:, None], f_lub, 0.0), area)[1]
        w = u_na.reshape(-1, 3)
        stresslet = 0.0
        for k in np.flatnonzero(free):
            i, j = s.pair_i[k], s.pair_j[k]
            c_n = 1.0 / (s.gap[k] + 1e-3)
            dv = (w[j, 0] - w[i, 0], w[j, 1] - w[i, 1])
            stresslet += laws.jeffrey_onishi_stresslet(
                s.radii[i], s.radii[j], c_n, max(math.log(c_n), 0.0), tuple(nv[k]), dv,
                w[i, 2], w[j, 2], s.shear_rate,
            )[1]  # fmt: skip
        with_stresslet = (rest + stresslet / area) / SIGMA0
        with_dipole = (rest + dipole) / SIGMA0
        assert with_stresslet == pytest.approx(s.sigma, rel=5e-4)
        assert with_dipole - s.sigma > 4 * abs(with_stresslet - s.sigma)


# --- mu estimators (item 5c) ---------------------------------------------------------------


def test_mean_of_ratios_is_not_the_ratio_of_means() -> None:
    a = [np.array([1.0, 1.0, 1.0, 1.0])]
    b = [np.array([1.0, 3.0, 1.0, 3.0])]
    w = [np.array([1.0, 1.0, 1.0, 1.0])]
    mean, _ = mean_of_ratios(a, b, w, 2)
    assert mean == pytest.approx((1 + 1 / 3) / 2)
    assert np.sum(a[0]) / np.sum(b[0]) == pytest.approx(0.5)
    weighted, _ = mean_of_ratios(a, b, [np.array([3.0, 1.0, 3.0, 1.0])], 2)
    assert weighted == pytest.approx((3 + 1 / 3) / 4)


def test_summary_offers_both_mu_estimators() -> None:
    rng = np.random.default_rng(3)
    t = 40
    rate = rng.uniform(0.05, 0.2, t)
    dt = rng.uniform(0.5, 1.5, t)
    sxy = np.full(t, 10.0)  # stress control
    press = rng.uniform(15.0, 30.0, t)
    params = SummaryParams(n_blocks=4, window="fixed")  # every row: equilibration strain 0
    out = summarize([fake_trajectory(rate, dt, sxy, press)], params)
    assert out.mu == pytest.approx(np.sum(sxy * dt) / np.sum(press * dt), rel=1e-12)
    strain = rate * dt
    assert out.mu_strain == pytest.approx(np.sum(sxy / press * strain) / np.sum(strain), rel=1e-12)
    assert out.mu_strain != pytest.approx(out.mu, rel=1e-3)
    assert 0 < out.mu_strain_err < 0.1 * out.mu_strain


def test_a_run_with_lfdem_choices_holds_the_imposed_stress() -> None:
    from forcespace.suspension.run import simulate

    p = SuspensionParams(
        n_particles=40, phi=0.74, sigma=10.0, equilibration_strain=0.02, n_snapshots=1,
        record_interval=5, solver="splu", lubrication_stress="stresslet",
        lubrication_distance="radii_sum",
    )  # fmt: skip
    t = simulate(p)
    assert t.rheology.strain[-1] > 0.0
    assert np.nanmax(t.rheology.stress_error) < 1e-8
    assert np.nanmax(t.rheology.residual) < 1e-8
    assert t.params.to_dict()["lubrication_stress"] == "stresslet"
