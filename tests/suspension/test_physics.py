"""Physics of whole runs (slow): control consistency, rate independence, shear thickening.

Sizes are cut to fit CI's budget (2 cores); the docstring of each test says what it runs.
Statistical tolerances use block means over strain windows.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from forcespace.suspension.params import SuspensionParams
from forcespace.suspension.run import simulate
from sample_paths import LFDEM_INT, LFDEM_PAR, requires_lfdem_sample

pytestmark = pytest.mark.slow


def _blocks(rh, start, width):
    """Time-weighted block means of (sigma_xy, rate, mu) over strain windows."""
    out = []
    edges = np.arange(start, rh.strain[-1] + 1e-12, width)
    for a, b in itertools.pairwise(edges):
        m = (rh.strain >= a) & (rh.strain < b)
        if m.sum() < 3:
            continue
        w = rh.dt[m]
        out.append(
            (
                np.sum(rh.sigma_xy[m] * w) / w.sum(),
                np.sum(rh.shear_rate[m] * w) / w.sum(),
                np.sum(rh.mu[m] * w) / w.sum(),
            )
        )
    return np.array(out)


def test_rate_control_reproduces_stress_control():
    """N = 100, phi = 0.72, sigma = 5: a rate-controlled run at the mean rate of a
    stress-controlled run has the imposed mean stress within 3 standard errors."""
    common = dict(
        n_particles=100,
        phi=0.72,
        sigma=5.0,
        equilibration_strain=2.5,
        n_snapshots=0,
        record_interval=5,
        disp_max=2e-3,
        seed=4,
    )
    stress = simulate(SuspensionParams(**common))
    b = _blocks(stress.rheology, 0.5, 0.25)
    rate = float(b[:, 1].mean())
    strained = simulate(SuspensionParams(**common, control="rate", shear_rate=rate))
    c = _blocks(strained.rheology, 0.5, 0.25)
    mean = c[:, 0].mean()
    err = c[:, 0].std(ddof=1) / np.sqrt(len(c)) + 5.0 * b[:, 1].std(ddof=1) / rate / np.sqrt(len(b))
    assert abs(mean - 5.0) < 3.0 * err + 0.02 * 5.0


def test_frictionless_suspension_is_rate_independent():
    """mu_f = 0, N = 100, phi = 0.74, sigma = 50 and 200 sigma0 (>> sigma0, k_n/sigma fixed):
    the same relative viscosity within 3% (measured: 0.2%)."""
    eta = []
    for sigma in (50.0, 200.0):
        p = SuspensionParams(
            n_particles=100,
            phi=0.74,
            sigma=sigma,
            mu_f=0.0,
            kn=100.0 * sigma,
            equilibration_strain=1.5,
            n_snapshots=0,
            record_interval=5,
            disp_max=2e-3,
            seed=5,
        )
        traj = simulate(p)
        assert traj.rheology.n_frictional.max() == 0
        eta.append(traj.rheology.mean_eta_r(0.5))
    assert eta[1] == pytest.approx(eta[0], rel=0.03)


def test_shear_thickening_at_phi_078():
    """N = 500, phi = 0.78, sigma = 1 and 100 sigma0, 0.6 strain each (mean over 0.3-0.6),
    disp_max = 2e-3: eta_r rises more than tenfold, mu falls, overlaps stay <= 3% a."""
    res = {}
    for sigma in (1.0, 100.0):
        p = SuspensionParams(
            n_particles=500,
            phi=0.78,
            sigma=sigma,
            equilibration_strain=0.6,
            n_snapshots=1,
            record_interval=20,
            disp_max=2e-3,
            seed=1,
        )
        traj = simulate(p)
        rh = traj.rheology
        steady = rh.strain >= 0.3
        res[sigma] = (rh.mean_eta_r(0.3), float(np.mean(rh.mu[steady])), traj.max_overlap)
    assert res[100.0][0] > 10.0 * res[1.0][0]
    assert res[100.0][1] < res[1.0][1]
    assert res[1.0][2] <= 0.03 and res[100.0][2] <= 0.03


@requires_lfdem_sample
def test_steady_state_matches_lfdem_reference_run():
    """N = 500, phi = 0.76, sigma = 10, 0.8 strain from a random start: the number of
    contacts (mean over 0.4-0.8) is within 10% of LF_DEM's steady frames (mean 466 at
    strain 3.0-3.2, shared/lfdem-sample) and eta_r within a factor 1.5 of LF_DEM's
    (10/rate: 219-244). Measured over 2 strains: eta_r 233, 253, 314 per half strain,
    465 contacts: steady within about 0.5 strain."""
    from forcespace.io.lfdem import load_lfdem

    run = load_lfdem(LFDEM_PAR, LFDEM_INT)
    ref_contacts = np.mean([(s.contact_state != 0).sum() for s in run.snapshots])
    ref_eta = np.mean([s.sigma / s.shear_rate for s in run.snapshots])
    p = SuspensionParams(n_particles=500, phi=0.76, sigma=10.0, equilibration_strain=0.8,
                         n_snapshots=1, record_interval=20, seed=7)  # fmt: skip
    traj = simulate(p)
    rh = traj.rheology
    steady = rh.strain >= 0.4
    assert rh.n_contacts[steady].mean() == pytest.approx(ref_contacts, rel=0.10)
    eta = rh.mean_eta_r(0.4)
    assert ref_eta / 1.5 < eta < 1.5 * ref_eta
    assert traj.max_overlap <= 0.03


def test_implicit_springs_keep_the_rheology_at_fewer_steps():
    """N = 200, phi = 0.76, sigma = 10, 1.5 strain after 0.5, one seed (~30 s): implicit
    springs at disp_max 2e-3 against LF_DEM's explicit springs at 1e-3. The step is no
    longer pinned by the springs' stability, so it takes well under 0.6 of the steps
    (measured 0.45 here, 0.44-0.49 at N = 500); the steady eta_r and mu agree within the
    run-to-run scatter of runs this short (eta_r within a factor 1.6, mu within 0.06)."""
    from forcespace.suspension.summary import time_weighted_mean

    out = {}
    for springs, disp in (("explicit", 1e-3), ("implicit", 2e-3)):
        p = SuspensionParams(
            n_particles=200, phi=0.76, sigma=10.0, disp_max=disp, springs=springs, seed=4,
            equilibration_strain=0.5, n_snapshots=2, snapshot_strain_interval=1.5,
            record_interval=10,
        )  # fmt: skip
        traj = simulate(p)
        rh = traj.rheology
        m = rh.strain >= 0.5
        sxy = time_weighted_mean(rh.sigma_xy[m], rh.dt[m], 5)[0]
        rate = time_weighted_mean(rh.shear_rate[m], rh.dt[m], 5)[0]
        pressure = time_weighted_mean(rh.pressure[m], rh.dt[m], 5)[0]
        out[springs] = (sxy / rate, sxy / pressure, traj.steps_per_strain(0.5))
        assert traj.overlap_ok
    (eta_e, mu_e, n_e), (eta_i, mu_i, n_i) = out["explicit"], out["implicit"]
    assert n_i < 0.6 * n_e, (n_i, n_e)
    assert abs(np.log(eta_i / eta_e)) < np.log(1.6), (eta_i, eta_e)
    assert abs(mu_i - mu_e) < 0.06, (mu_i, mu_e)
