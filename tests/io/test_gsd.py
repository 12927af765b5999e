"""GSD writer: box tilt, positions, diameters, types, logs, append, atomicity."""

from __future__ import annotations

from pathlib import Path

import gsd.hoomd
import numpy as np
import pytest

from forcespace.errors import DataFormatError, ParameterError
from forcespace.io.gsd import read_gsd_positions, write_gsd
from forcespace.suspension.snapshot import Snapshot


def make_snapshot(
    rng: np.random.Generator, n: int = 20, offset: float = 3.0, strain: float = 0.1
) -> Snapshot:
    """A synthetic snapshot (no pairs) in a 12 x 10 Lees-Edwards cell."""
    lx, ly = 12.0, 10.0
    radii = np.where(np.arange(n) % 3 == 0, 1.4, 1.0)
    zeros2 = np.zeros((0, 2))
    return Snapshot(
        positions=rng.uniform(-0.5, 0.5, size=(n, 2)) * [lx, ly],
        radii=radii,
        velocities=rng.normal(size=(n, 2)),
        angular_velocities=rng.normal(size=n),
        box_size=np.array([lx, ly]),
        le_offset=offset,
        strain=strain,
        time=2.0 * strain,
        shear_rate=0.5,
        sigma=10.0,
        pair_i=np.zeros(0, dtype=np.int64),
        pair_j=np.zeros(0, dtype=np.int64),
        pair_shift=np.zeros((0, 2), dtype=np.int64),
        gap=np.zeros(0),
        contact_state=np.zeros(0, dtype=np.int8),
        force_contact=zeros2,
        force_repulsion=zeros2,
        force_lubrication=zeros2,
        drag_force=np.zeros((n, 2)),
        drag_torque=np.zeros(n),
    )


def test_round_trip_box_particles_and_logs(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    snaps = [make_snapshot(rng, offset=o, strain=s) for o, s in [(3.0, 0.1), (15.0, 0.2)]]
    path = write_gsd(snaps, tmp_path / "traj.gsd")
    positions = read_gsd_positions(path)
    assert len(positions) == 2
    with gsd.hoomd.open(path, "r") as traj:
        for frame, snap, pos in zip(traj, snaps, positions):
            cell = snap.cell
            assert frame.configuration.dimensions == 2
            lx, ly, lz, xy, xz, yz = frame.configuration.box
            assert (lx, ly, lz, xz, yz) == (12.0, 10.0, 1.0, 0.0, 0.0)
            assert xy * ly == pytest.approx(cell.a2[0], rel=1e-6)  # 3.0 and 15 mod 12 = 3.0
            # same points modulo the lattice, inside the centred cell
            s = cell.fractional(pos)
            assert np.all(s >= -0.5 - 1e-6) and np.all(s < 0.5 + 1e-6)
            d = cell.fractional(pos - snap.positions)
            np.testing.assert_allclose(d, np.rint(d), atol=1e-5)
            assert np.all(frame.particles.position[:, 2] == 0.0)
            np.testing.assert_allclose(frame.particles.diameter, 2 * snap.radii)
            assert frame.particles.types == ["small", "large"]
            np.testing.assert_array_equal(frame.particles.typeid, (snap.radii > 1.2).astype(int))
            np.testing.assert_allclose(frame.particles.velocity[:, :2], snap.velocities, rtol=1e-6)
            assert frame.log["strain"][0] == snap.strain
            assert frame.log["shear_rate"][0] == 0.5 and frame.log["sigma"][0] == 10.0
    # with the offset wrapped, both frames have the same tilt
    assert xy == pytest.approx(0.3)


def test_append_continues_steps(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    path = tmp_path / "traj.gsd"
    write_gsd(make_snapshot(rng), path)
    write_gsd([make_snapshot(rng), make_snapshot(rng)], path, append=True)
    with gsd.hoomd.open(path, "r") as traj:
        assert [int(f.configuration.step) for f in traj] == [0, 1, 2]
    write_gsd(make_snapshot(rng), path)  # no append: replaced
    assert len(read_gsd_positions(path)) == 1


def test_failed_write_leaves_no_file(tmp_path: Path) -> None:
    path = tmp_path / "traj.gsd"
    with pytest.raises(ParameterError, match=r"snapshots\[1\]"):
        write_gsd([make_snapshot(np.random.default_rng(2)), "not a snapshot"], path)
    with pytest.raises(ParameterError, match="empty"):
        write_gsd([], path)
    assert list(tmp_path.iterdir()) == []


def test_reading_bad_files_names_them(tmp_path: Path) -> None:
    with pytest.raises(DataFormatError, match=r"missing\.gsd"):
        read_gsd_positions(tmp_path / "missing.gsd")
    bad = tmp_path / "bad.gsd"
    bad.write_text("not gsd")
    with pytest.raises(DataFormatError, match=r"bad\.gsd"):
        read_gsd_positions(bad)
