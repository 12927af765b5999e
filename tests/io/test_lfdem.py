"""The LF_DEM reader against the real sample frames (shared/lfdem-sample) and broken files."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from forcespace.errors import DataFormatError
from forcespace.io.lfdem import load_lfdem, read_lfdem, read_lfdem_parameters, read_lfdem_table
from forcespace.tiling.build import TilingParams, build_tiling, build_tilings
from sample_paths import LFDEM_INT as INT
from sample_paths import LFDEM_PAR as PAR
from sample_paths import LFDEM_SAMPLE as SAMPLE
from sample_paths import requires_lfdem_sample

pytestmark = requires_lfdem_sample


@functools.lru_cache(maxsize=2)
def _run(repair: bool = True):
    return load_lfdem(PAR, INT, repair_signs=repair)


def test_header_and_frames():
    run = _run()
    assert run.header.n_particles == 500 and run.header.lx == 52.321
    assert len(run.snapshots) == 3
    s = run.snapshots[1]
    assert s.strain == 3.1 and s.sigma == 10.0 and s.shear_rate == 0.0410359
    assert s.le_offset == pytest.approx(5.2321)
    assert run.snapshots[0].le_offset == 0.0  # shear disp 52.321 = L_x
    frac = s.cell.fractional(s.positions)  # the snapshot's centred (sheared) cell
    assert np.all((frac >= -0.5) & (frac < 0.5))
    assert np.all(np.abs(s.positions[:, 1]) <= 52.321 / 2)
    assert s.radii.min() == 1.0 and s.radii.max() == 1.4
    assert np.all(s.pair_i < s.pair_j)
    assert len(read_lfdem(PAR, INT)) == 3


def test_branch_vectors_match_normals_and_gaps():
    """Branch vectors from positions + integer shifts agree with n (2 + xi)(a_i + a_j)/2."""
    for s in _run().snapshots:
        r = s.branch_vectors
        dist = (2 + s.gap) * (s.radii[s.pair_i] + s.radii[s.pair_j]) / 2
        assert np.max(np.abs(np.hypot(*r.T) - dist)) < 3e-4  # 6 printed digits of x ~ 25
        assert np.max(np.abs(r / np.hypot(*r.T)[:, None] * dist[:, None] - r)) < 3e-4


def test_recovered_drag_equals_stokes_drag():
    """b_i = -sum_j f_(j->i) equals -a_i (U_i - U_inf) to the files' printed precision."""
    run = _run()
    for s, err, err_max in zip(run.snapshots, run.drag_error, run.drag_error_max):
        body = np.zeros((s.n_particles, 2))
        np.subtract.at(body, s.pair_j, s.pair_force)
        np.add.at(body, s.pair_i, s.pair_force)
        slope = np.sum(body * s.drag_force) / np.sum(s.drag_force**2)
        assert slope == pytest.approx(1.0, abs=1e-4)
        assert err < 1e-4 and err_max < 3e-3
        np.testing.assert_allclose(body, s.drag_force, atol=3e-3 * np.abs(s.drag_force).max())


def test_attractive_contact_sign_is_repaired():
    """Frame 2 holds a barely touching stuck contact (xi = -9e-7) whose dashpot makes it
    attractive (F_cn = -0.0025 F0, printed as +0.0025): without the repair its two
    particles miss the Stokes drag by 2 F_cn (50x the printing noise); with it they don't."""
    fixed, raw = _run(True), _run(False)
    assert sum(fixed.n_repaired) >= 1 and sum(raw.n_repaired) == 0
    k = int(np.argmax(fixed.n_repaired))
    assert raw.drag_error_max[k] > 20 * fixed.drag_error_max[k]
    assert raw.drag_error[k] == pytest.approx(fixed.drag_error[k], rel=0.2)  # the rest is unchanged


def test_tilings_of_the_sample():
    """Planar, one component, N_v/N in 1.3-1.5, box = virial to 1e-12, Gamma_yy/(L sigma_xy) ~ 1."""
    tiles = build_tilings(_run().snapshots, TilingParams())
    for t in tiles:
        assert t.n_crossings == 0 and t.n_dropped_components == 0
        assert 1.3 < t.n_v / t.n_particles < 1.5
        assert t.period_error < 1e-12 and t.closure_error < 1e-12 and t.balance_error < 1e-12
        assert abs(t.stress_ratio - 1.0) < 0.05
        assert 0.0 < t.drag_correction < 0.2 and abs(t.torque_asymmetry) < 0.05
        assert 0.3 < t.mu < 0.8
    assert np.mean([t.sigma for t in tiles]) == pytest.approx(15.0, rel=1e-12)
    raw = build_tiling(_run().snapshots[0], TilingParams(scale="fixed"))
    lsig = raw.box_size[1] * 10 / (6 * math.pi)
    assert raw.sigma / lsig == pytest.approx(raw.stress_ratio, rel=1e-12)


def _write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


def _broken(tmp_path, which, old, new, count=1):
    src = PAR if which == "par" else INT
    text = src.read_text().replace(old, new, count)
    return _write(tmp_path, src.name, text)


def test_malformed_lines_name_file_and_line(tmp_path):
    lines = PAR.read_text().splitlines()
    lines[25] = lines[25].rsplit(" ", 3)[0]  # too few columns
    bad = _write(tmp_path, "par_bad.dat", "\n".join(lines))
    with pytest.raises(DataFormatError, match=r"par_bad\.dat:26: .*columns"):
        load_lfdem(bad, INT)
    lines = INT.read_text().splitlines()
    lines[30] = lines[30].replace("0", "x", 1)
    bad = _write(tmp_path, "int_bad.dat", "\n".join(lines))
    with pytest.raises(DataFormatError, match=r"int_bad\.dat:31: non-numeric"):
        load_lfdem(PAR, bad)


def test_header_checks(tmp_path):
    with pytest.raises(DataFormatError, match="differs"):
        load_lfdem(PAR, _broken(tmp_path, "int", "# Lx 52.321", "# Lx 52.4"))
    with pytest.raises(DataFormatError, match="column 12"):
        load_lfdem(
            PAR,
            _broken(
                tmp_path,
                "int",
                "#12: norm of the normal part of the contact",
                "#12: something else entirely, of the",
            ),
        )
    with pytest.raises(DataFormatError, match="n_particles=500 differs"):
        load_lfdem(_broken(tmp_path, "par", "# np 500", "# np 501"), INT)
    lines = PAR.read_text().splitlines()
    del lines[25]
    with pytest.raises(DataFormatError, match=r"499 particle lines, header np=500"):
        load_lfdem(_write(tmp_path, "par_short.dat", "\n".join(lines)), INT)
    with pytest.raises(DataFormatError, match="2D"):
        load_lfdem(_broken(tmp_path, "par", "# Ly 0", "# Ly 3"), INT)
    with pytest.raises(DataFormatError, match="cannot read"):
        load_lfdem(tmp_path / "missing.dat", INT)


def test_parameters_and_tables(tmp_path):
    params = read_lfdem_parameters(SAMPLE / "parameters.txt")
    assert params["kn"] == "2000r" and params["lub_max_gap"] == "0.5"
    st = _write(
        tmp_path, "st_x.dat", "#1: time\n#2: strain\n#3-4: stress (xx, xy)\n1 2 3 4\n5 6 7 8\n"
    )
    names, data = read_lfdem_table(st)
    assert names == ("time", "strain", "stress (xx, xy)", "stress (xx, xy)")
    assert data.shape == (2, 4)
    with pytest.raises(DataFormatError, match=r"st_y\.dat:3"):
        read_lfdem_table(_write(tmp_path, "st_y.dat", "#1: t\n1 2\n1\n"))
