"""GSD (HOOMD schema, gsd 5.x) trajectories of snapshots, for viewing in OVITO.

Mapping of a :class:`~forcespace.suspension.snapshot.Snapshot` onto one GSD frame:

* ``configuration/dimensions = 2``; ``configuration/box = [L_x, L_y, 1, xy, 0, 0]``
  with tilt xy = le_offset / L_y, so HOOMD's a2 = (xy L_y, L_y) = (le_offset, L_y)
  is the Lees-Edwards lattice vector (:mod:`forcespace.geometry.lees_edwards`);
* ``particles/position`` (N, 3): the positions wrapped into the centred cell
  (fractional coordinates in [-1/2, 1/2), HOOMD's convention), z = 0;
* ``particles/diameter`` = 2 radius; ``particles/types = ["small", "large"]``, typeid 1
  for radii above the midpoint of the smallest and largest radius;
* ``particles/velocity`` (N, 3), z = 0; ``log/particles/angular_velocity`` (N,);
* ``log/strain``, ``log/shear_rate``, ``log/sigma``, ``log/time``, ``log/le_offset``
  (shape (1,) each); ``configuration/step`` = the frame number.

Float data is stored in single precision (what OVITO and HOOMD write). Files are
written atomically: to a temporary name in the same folder, then :func:`os.replace`
(appending copies the existing file first).
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterable
from pathlib import Path

import gsd.hoomd
import numpy as np

from forcespace.errors import DataFormatError, ParameterError
from forcespace.suspension.snapshot import Snapshot

__all__ = ["read_gsd_positions", "write_gsd"]

TYPES = ("small", "large")


def _frame(snapshot: Snapshot, step: int) -> gsd.hoomd.Frame:
    """One GSD frame of a snapshot (see the module docstring for the mapping)."""
    lx, ly = (float(v) for v in snapshot.box_size)
    cell = snapshot.cell
    xy = float(cell.a2[0]) / ly  # le_offset reduced to [0, L_x) by the LE cell
    n = snapshot.n_particles
    wrapped = cell.wrap(np.asarray(snapshot.positions, dtype=np.float64), centred=True)
    radii = np.asarray(snapshot.radii, dtype=np.float64)
    mid = 0.5 * (radii.min() + radii.max()) if n else 0.0
    typeid = (radii > mid).astype(np.uint32) if n and radii.max() > radii.min() else None

    frame = gsd.hoomd.Frame()
    frame.configuration.step = int(step)
    frame.configuration.dimensions = 2
    frame.configuration.box = np.array([lx, ly, 1.0, xy, 0.0, 0.0])
    frame.particles.N = n
    frame.particles.types = list(TYPES)
    frame.particles.typeid = typeid if typeid is not None else np.zeros(n, dtype=np.uint32)
    position = np.zeros((n, 3), dtype=np.float32)
    position[:, :2] = wrapped
    frame.particles.position = position
    frame.particles.diameter = (2.0 * radii).astype(np.float32)
    velocity = np.zeros((n, 3), dtype=np.float32)
    velocity[:, :2] = np.asarray(snapshot.velocities, dtype=np.float64)
    frame.particles.velocity = velocity
    frame.log = {
        "strain": np.array([snapshot.strain], dtype=np.float64),
        "shear_rate": np.array([snapshot.shear_rate], dtype=np.float64),
        "sigma": np.array([snapshot.sigma], dtype=np.float64),
        "time": np.array([snapshot.time], dtype=np.float64),
        "le_offset": np.array([float(cell.a2[0])], dtype=np.float64),
        "particles/angular_velocity": np.asarray(snapshot.angular_velocities, dtype=np.float32),
    }
    return frame


def write_gsd(
    snapshots: Iterable[Snapshot] | Snapshot, path: str | Path, *, append: bool = False
) -> Path:
    """Write snapshots as a GSD trajectory at ``path`` (atomically); return the path.

    With ``append=True`` and an existing file, the frames are added after its last
    frame (steps continue from its last step + 1); otherwise the file is replaced.
    """
    frames = [snapshots] if isinstance(snapshots, Snapshot) else list(snapshots)
    if not frames:
        raise ParameterError("snapshots is empty: nothing to write")
    for k, snap in enumerate(frames):
        if not isinstance(snap, Snapshot):
            raise ParameterError(f"snapshots[{k}] is a {type(snap).__name__}, not a Snapshot")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        first_step = 0
        if append and path.exists():
            shutil.copyfile(path, tmp_name)
            mode = "r+"
            try:
                with gsd.hoomd.open(tmp_name, "r") as old:
                    if len(old):
                        first_step = int(old[-1].configuration.step) + 1
            except (RuntimeError, OSError, KeyError) as exc:
                raise DataFormatError(f"{path}: not a readable GSD file ({exc})") from exc
        else:
            mode = "w"
        with gsd.hoomd.open(tmp_name, mode) as traj:
            for k, snap in enumerate(frames):
                traj.append(_frame(snap, first_step + k))
        os.replace(tmp_name, path)
    except BaseException:
        Path(tmp_name).unlink(missing_ok=True)
        raise
    return path


def read_gsd_positions(path: str | Path) -> list[np.ndarray]:
    """The (N, 2) float64 positions of every frame of a GSD file (z dropped)."""
    path = Path(path)
    if not path.is_file():
        raise DataFormatError(f"{path}: no such GSD file")
    try:
        with gsd.hoomd.open(path, "r") as traj:
            return [np.asarray(f.particles.position[:, :2], dtype=np.float64) for f in traj]
    except (RuntimeError, OSError, KeyError) as exc:
        raise DataFormatError(f"{path}: not a readable GSD file ({exc})") from exc
