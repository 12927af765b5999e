"""A whole stage-1 run: equilibrate, record snapshots, keep the rheology; checkpoints.

``simulate(params)`` builds a random configuration from ``params.seed``, shears it
(stress or rate control, METHODS.md 2.8) for ``equilibration_strain``, then records
``n_snapshots`` snapshots spaced by ``snapshot_strain_interval``. With a
``checkpoint`` path, the complete state (positions, Lees-Edwards offset, Verlet list,
tangential springs, time series, RNG state) is written atomically every
``checkpoint_interval`` strain, and an existing checkpoint is resumed: a run killed
at any moment and restarted ends bit for bit identical to an uninterrupted one.

Faults (:mod:`forcespace.suspension.faults`): a stress-controlled run that stops
flowing ends with :class:`~forcespace.errors.ShearJammedError`, one whose overlaps
pass ``overlap_error_factor`` x ``max_overlap`` with
:class:`~forcespace.errors.ContactOverlapError` (naming k_n and a value to try); an
overlap above ``max_overlap`` alone is a warning and ``overlap_ok = False``.

>>> from forcespace.suspension.params import SuspensionParams
>>> p = SuspensionParams(n_particles=40, phi=0.5, sigma=10.0, equilibration_strain=0.002,
...                      n_snapshots=1, disp_max=2e-3)
>>> traj = simulate(p)
>>> len(traj.snapshots), bool(traj.rheology.stress_error.max() < 1e-9)
(1, True)
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import tempfile
import warnings
from pathlib import Path

import numpy as np

from forcespace.errors import DataFormatError
from forcespace.progress import ProgressCallback, report
from forcespace.results import Provenance, Result
from forcespace.suspension.faults import OVERLAP_ERROR_FACTOR, FlowWatch, check_overlap
from forcespace.suspension.initial import random_configuration
from forcespace.suspension.params import SuspensionParams
from forcespace.suspension.resistance import resolve_solver
from forcespace.suspension.rheology import (
    Rheology,
    make_snapshot,
    rheology_from_rows,
    rheology_row,
)
from forcespace.suspension.snapshot import Snapshot
from forcespace.suspension.step import Engine, Model, State, initial_state, step_forward

__all__ = ["Trajectory", "simulate"]

_STATE_ARRAYS = (
    "positions",
    "radii",
    "pair_i",
    "pair_j",
    "shift",
    "xi_t",
    "contact_state",
    "disp_na",
)
_STATE_SCALARS = ("le_offset", "time", "strain", "step", "strain_rebuild", "dt_last")


@dataclasses.dataclass(frozen=True)
class Trajectory(Result):
    """Stage-1 result: the parameters, the snapshots and the rheology time series."""

    params: SuspensionParams
    snapshots: tuple[Snapshot, ...]
    rheology: Rheology
    kn: float  # normal stiffness used [F0/a]
    max_overlap: float  # largest overlap seen over the run [a]
    overlap_ok: bool  # max_overlap <= params.max_overlap
    solver: str  # linear-solver back-end used
    provenance: Provenance = dataclasses.field(default_factory=Provenance)

    SCHEMA_VERSION = 1

    def steps_per_strain(self, strain_min: float = 0.0) -> float:
        """Time steps per unit strain over the recorded rows at strain >= ``strain_min``.

        One row every ``record_interval`` steps, so (rows - 1) record_interval steps span
        the strain from the first to the last of them; nan with fewer than two rows.
        """
        strain = self.rheology.strain[self.rheology.strain >= strain_min]
        if strain.size < 2 or strain[-1] <= strain[0]:
            return math.nan
        return (strain.size - 1) * self.params.record_interval / float(strain[-1] - strain[0])


def simulate(
    params: SuspensionParams,
    progress: ProgressCallback | None = None,
    checkpoint: str | Path | None = None,
    *,
    overlap_error_factor: float = OVERLAP_ERROR_FACTOR,
    jam_limits: dict[str, float] | None = None,
) -> Trajectory:
    """Run the simulator (module docstring); ``checkpoint`` enables checkpoint/resume.

    ``overlap_error_factor``: an overlap above this many times ``params.max_overlap``
    ends the run; ``jam_limits``: fields of :class:`~forcespace.suspension.faults.FlowWatch`
    that replace the shear-jam defaults (``expected_strain``, ``min_advance``,
    ``window_steps``, ``min_net_strain``). Neither changes a run that does not fail.
    """
    model = Model.from_params(params)
    solver = resolve_solver(params.solver, params.n_particles)
    rng = np.random.default_rng(params.seed)
    ck = Path(checkpoint) if checkpoint is not None else None
    if ck is not None and ck.exists():
        state, rows, parts, snaps, rng_state, max_ov = _load_checkpoint(ck, params)
        rng.bit_generator.state = rng_state
    else:
        x, radii, side = random_configuration(params.n_particles, params.phi, rng)
        state = initial_state(x, radii, (side, side), model)
        rows, parts, snaps, max_ov = [], [], [], 0.0
    engine = Engine(model, solver)
    target = model.sigma_code
    total = params.total_strain
    n_snap = params.n_snapshots
    next_ck = (math.floor(state.strain / params.checkpoint_interval) + 1) * (
        params.checkpoint_interval
    )
    warned = False
    watch: FlowWatch | None = None
    while True:
        snap_due = len(snaps) < n_snap and state.strain >= (
            params.equilibration_strain + len(snaps) * params.snapshot_strain_interval
        )
        record = state.step % params.record_interval == 0
        ev = engine.evaluate(state, check_residual=record)
        max_ov = max(max_ov, ev.max_overlap)
        check_overlap(
            ev.max_overlap, params.max_overlap, model.kn, state.strain, overlap_error_factor
        )
        if watch is None and params.stress_controlled:
            watch = FlowWatch.start(
                state.strain, state.time, state.step, ev.shear_rate, **(jam_limits or {})
            )
        if max_ov > params.max_overlap and not warned:
            warnings.warn(
                f"largest overlap {max_ov:.4f} a exceeds max_overlap={params.max_overlap}: "
                "increase kn",
                RuntimeWarning,
                stacklevel=2,
            )
            warned = True
        if record:
            row, part = rheology_row(state, ev, target)
            rows.append(row)
            parts.append(part)
            eta = (part[:, 1].sum()) / ev.shear_rate if ev.shear_rate != 0 else math.inf
            report(
                progress,
                round(1000 * min(state.strain, total)),
                round(1000 * total),
                f"strain {state.strain:.3f}/{total:.3f}, rate {ev.shear_rate:.4g}, eta_r {eta:.4g}",
            )
        if snap_due:
            snap = make_snapshot(state, ev, params.sigma if params.stress_controlled else None)
            if ck is not None:
                snap.save(_snapshot_path(ck, len(snaps)))
            snaps.append(snap)
        if len(snaps) >= n_snap and state.strain >= total:
            break
        state = step_forward(state, ev, engine, params.integrator)
        if watch is not None:
            watch = watch.update(state.strain, state.time, state.step)
        if ck is not None and state.strain >= next_ck:
            _save_checkpoint(ck, params, state, rows, parts, len(snaps), rng, max_ov)
            next_ck += params.checkpoint_interval
    prov = Provenance.make("suspension", params, seed=params.seed)
    return Trajectory(
        params=params,
        snapshots=tuple(snaps),
        rheology=rheology_from_rows(rows, parts, prov),
        kn=model.kn,
        max_overlap=float(max_ov),
        overlap_ok=bool(max_ov <= params.max_overlap),
        solver=solver,
        provenance=prov,
    )


def _snapshot_path(ck: Path, index: int) -> Path:
    return ck.with_name(ck.name + ".snapshots") / f"snapshot_{index:05d}.h5"


def _save_checkpoint(
    ck: Path,
    params: SuspensionParams,
    state: State,
    rows: list,
    parts: list,
    n_snaps: int,
    rng: np.random.Generator,
    max_ov: float,
) -> None:
    """Write the complete state atomically (temporary file, then os.replace)."""
    ck.parent.mkdir(parents=True, exist_ok=True)
    payload = {f"state_{k}": getattr(state, k) for k in _STATE_ARRAYS}
    payload.update({f"state_{k}": np.array(getattr(state, k)) for k in _STATE_SCALARS})
    payload["state_box"] = np.array(state.box)
    payload["rows"] = np.array(rows, dtype=np.float64)
    payload["parts"] = np.array(parts, dtype=np.float64)
    payload["n_snapshots"] = np.array(n_snaps)
    payload["max_overlap"] = np.array(max_ov)
    payload["params"] = np.array(params.canonical_json())
    payload["rng_state"] = np.array(json.dumps(rng.bit_generator.state))
    fd, tmp = tempfile.mkstemp(prefix=f".{ck.name}.", suffix=".tmp", dir=ck.parent)
    os.close(fd)
    try:
        with open(tmp, "wb") as handle:
            np.savez(handle, **payload)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, ck)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _load_checkpoint(ck: Path, params: SuspensionParams):
    """Read a checkpoint written by :func:`_save_checkpoint` (checks it matches ``params``)."""
    try:
        with np.load(ck, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (OSError, ValueError) as exc:
        raise DataFormatError(f"{ck}: not a readable checkpoint ({exc})") from exc
    if str(data["params"]) != params.canonical_json():
        raise DataFormatError(f"{ck}: checkpoint was written for other parameters")
    kwargs = {k: data[f"state_{k}"] for k in _STATE_ARRAYS}
    for k in _STATE_SCALARS:
        if f"state_{k}" not in data:  # a field added since the checkpoint: its default
            continue
        v = data[f"state_{k}"]
        kwargs[k] = int(v) if k == "step" else float(v)
    kwargs["box"] = tuple(float(v) for v in data["state_box"])
    state = State(**kwargs)
    n_snaps = int(data["n_snapshots"])
    snaps = [Snapshot.load(_snapshot_path(ck, k)) for k in range(n_snaps)]
    rows = [list(r) for r in data["rows"]]
    parts = list(data["parts"])
    return state, rows, parts, snaps, json.loads(str(data["rng_state"])), float(data["max_overlap"])
