"""A whole run: snapshots, time series, HDF5 round trip, checkpoints, parameter errors."""

from __future__ import annotations

import numpy as np
import pytest

from forcespace.errors import ParameterError
from forcespace.suspension.params import SuspensionParams, automatic_kn
from forcespace.suspension.run import Trajectory, simulate

SMALL = dict(
    n_particles=40,
    phi=0.7,
    sigma=10.0,
    equilibration_strain=0.1,
    n_snapshots=3,
    snapshot_strain_interval=0.02,
    disp_max=2e-3,
    record_interval=5,
    checkpoint_interval=0.03,
)


class _Kill(Exception):
    pass


def _kill_after(calls):
    count = [0]

    def progress(done, total, info):
        count[0] += 1
        if count[0] > calls:
            raise _Kill

    return progress


def test_run_records_snapshots_and_rheology(tmp_path):
    traj = simulate(SuspensionParams(**SMALL))
    assert len(traj.snapshots) == 3
    strains = [s.strain for s in traj.snapshots]
    assert strains[0] >= 0.1 and np.all(np.diff(strains) > 0.018)
    rh = traj.rheology
    assert np.nanmax(rh.stress_error) < 1e-12
    assert np.all(np.isfinite(rh.eta_r)) and np.all(rh.eta_r > 1.0)
    assert traj.kn == pytest.approx(2000.0)
    path = traj.save(tmp_path / "traj.h5")
    back = Trajectory.load(path)
    assert back.params == traj.params
    assert np.array_equal(back.snapshots[1].force_contact, traj.snapshots[1].force_contact)
    assert np.array_equal(back.rheology.sigma_parts, rh.sigma_parts)


def test_checkpoint_resume_is_bit_for_bit(tmp_path):
    params = SuspensionParams(**SMALL)
    reference = simulate(params)
    ck = tmp_path / "run.ckpt"
    with pytest.raises(_Kill):
        simulate(params, progress=_kill_after(12), checkpoint=ck)
    assert ck.exists()
    with pytest.raises(_Kill):  # killed again, later, on the resumed run
        simulate(params, progress=_kill_after(5), checkpoint=ck)
    resumed = simulate(params, checkpoint=ck)
    a, b = reference.rheology, resumed.rheology
    assert np.array_equal(a.strain, b.strain)
    assert np.array_equal(a.sigma_parts, b.sigma_parts)
    for sa, sb in zip(reference.snapshots, resumed.snapshots, strict=True):
        assert np.array_equal(sa.positions, sb.positions)
        assert np.array_equal(sa.force_contact, sb.force_contact)
        assert np.array_equal(sa.drag_force, sb.drag_force)


def test_checkpoint_of_other_params_is_refused(tmp_path):
    from forcespace.errors import DataFormatError

    ck = tmp_path / "run.ckpt"
    with pytest.raises(_Kill):
        simulate(SuspensionParams(**SMALL), progress=_kill_after(12), checkpoint=ck)
    with pytest.raises(DataFormatError, match="other parameters"):
        simulate(SuspensionParams(**{**SMALL, "sigma": 20.0}), checkpoint=ck)


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("phi", 0.95, "phi"),
        ("phi", 0.0, "phi"),
        ("sigma", 0.0, "sigma"),
        ("sigma", -1.0, "sigma"),
        ("n_particles", 1, "n_particles"),
        ("mu_f", -0.1, "mu_f"),
        ("solver", "cg", "solver"),
    ],
)
def test_bad_parameters_raise(field, value, match):
    with pytest.raises(ParameterError, match=match):
        SuspensionParams(**{field: value})


def test_automatic_kn_interpolates_reference_values():
    assert automatic_kn(1.0) == pytest.approx(1000.0)
    assert automatic_kn(10.0) == pytest.approx(2000.0)
    assert automatic_kn(100.0) == pytest.approx(10000.0)
    assert 1000.0 < automatic_kn(3.0) < 2000.0
    assert SuspensionParams(sigma=10.0, kn=500.0).resolved_kn() == 500.0


def test_predictor_corrector_agrees_with_euler():
    """Same start, same disp_max: Heun and Euler give the same viscosity to 1%."""
    eta = {}
    for integ in ("euler", "predictor_corrector"):
        traj = simulate(SuspensionParams(**{**SMALL, "n_snapshots": 1, "integrator": integ}))
        assert np.nanmax(traj.rheology.stress_error) < 1e-12
        eta[integ] = traj.rheology.mean_eta_r(0.05)
    assert eta["predictor_corrector"] == pytest.approx(eta["euler"], rel=0.01)


def test_steps_per_strain_does_not_depend_on_the_record_interval():
    """The same run recorded every step and every 5 steps: the counts agree up to the
    rows' granularity, and every-step rows give exactly (steps - 1) / strain span."""
    every = simulate(SuspensionParams(**{**SMALL, "record_interval": 1}))
    fifth = simulate(SuspensionParams(**SMALL))
    strain = every.rheology.strain
    late = strain[strain >= 0.05]
    assert every.steps_per_strain(0.05) == pytest.approx(
        np.diff(late).size / float(late[-1] - late[0]), rel=1e-12
    )
    assert fifth.steps_per_strain(0.05) == pytest.approx(every.steps_per_strain(0.05), rel=0.05)
    assert np.isnan(every.steps_per_strain(1e3))
