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
from forcespace.suspension.forces import Evaluation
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
from forcespace.suspension.state import Model, State
from forcespace.suspension.step import Simulator, simulator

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
    sim = simulator(model, solver, params.integrator)
    rng = np.random.default_rng(params.seed)
    ck = Path(checkpoint) if checkpoint is not None else None
    state, acc = _start(params, sim, rng, ck)
    total = params.total_strain
    next_ck = (math.floor(state.strain / params.checkpoint_interval) + 1) * (
        params.checkpoint_interval
    )
    watch: FlowWatch | None = None
    while True:
        snap_due = len(acc.snaps) < params.n_snapshots and state.strain >= (
            params.equilibration_strain + len(acc.snaps) * params.snapshot_strain_interval
        )
        record = state.step % params.record_interval == 0
        ev = sim.evaluate(state, check_residual=record)
        acc.check_overlap(state, ev, params, model.kn, overlap_error_factor)
        if watch is None and params.stress_controlled:
            watch = FlowWatch.start(
                state.strain, state.time, state.step, ev.shear_rate, **(jam_limits or {})
            )
        if record:
            acc.record(state, ev, model.sigma_code, progress, total)
        if snap_due:
            acc.snapshot(state, ev, params, ck)
        if len(acc.snaps) >= params.n_snapshots and state.strain >= total:
            break
        state = sim.step(state, ev)
        if watch is not None:
            watch = watch.update(state.strain, state.time, state.step)
        if ck is not None and state.strain >= next_ck:
            _save_checkpoint(ck, params, state, acc, rng)
            next_ck += params.checkpoint_interval
    prov = Provenance.make("suspension", params, seed=params.seed)
    return Trajectory(
        params=params,
        snapshots=tuple(acc.snaps),
        rheology=rheology_from_rows(acc.rows, acc.parts, prov),
        kn=model.kn,
        max_overlap=float(acc.max_overlap),
        overlap_ok=bool(acc.max_overlap <= params.max_overlap),
        solver=solver,
        provenance=prov,
    )


@dataclasses.dataclass
class _Accumulated:
    """What a run has gathered so far: rheology rows and stress parts, snapshots, the
    largest overlap (all checkpointed), and whether the overlap warning was given (not
    checkpointed: a resumed run warns again)."""

    rows: list
    parts: list
    snaps: list
    max_overlap: float = 0.0
    warned: bool = False

    def check_overlap(
        self, state: State, ev: Evaluation, params: SuspensionParams, kn: float, factor: float
    ) -> None:
        """Keep the largest overlap; end the run past ``factor`` x ``params.max_overlap``
        (:func:`~forcespace.suspension.faults.check_overlap`), warn once above it."""
        self.max_overlap = max(self.max_overlap, ev.max_overlap)
        check_overlap(ev.max_overlap, params.max_overlap, kn, state.strain, factor)
        if self.max_overlap > params.max_overlap and not self.warned:
            warnings.warn(
                f"largest overlap {self.max_overlap:.4f} a exceeds "
                f"max_overlap={params.max_overlap}: increase kn",
                RuntimeWarning,
                stacklevel=3,
            )
            self.warned = True

    def record(
        self,
        state: State,
        ev: Evaluation,
        target: float,
        progress: ProgressCallback | None,
        total: float,
    ) -> None:
        """Append the rheology row of ``ev`` and report the progress."""
        row, part = rheology_row(state, ev, target)
        self.rows.append(row)
        self.parts.append(part)
        eta = (part[:, 1].sum()) / ev.shear_rate if ev.shear_rate != 0 else math.inf
        report(
            progress,
            round(1000 * min(state.strain, total)),
            round(1000 * total),
            f"strain {state.strain:.3f}/{total:.3f}, rate {ev.shear_rate:.4g}, eta_r {eta:.4g}",
        )

    def snapshot(
        self, state: State, ev: Evaluation, params: SuspensionParams, ck: Path | None
    ) -> None:
        """Append the snapshot of ``ev`` (and write it beside the checkpoint)."""
        snap = make_snapshot(state, ev, params.sigma if params.stress_controlled else None)
        if ck is not None:
            snap.save(_snapshot_path(ck, len(self.snaps)))
        self.snaps.append(snap)


def _start(
    params: SuspensionParams, sim: Simulator, rng: np.random.Generator, ck: Path | None
) -> tuple[State, _Accumulated]:
    """The checkpoint's state and accumulations (and RNG state), or a random start."""
    if ck is not None and ck.exists():
        state, rows, parts, snaps, rng_state, max_ov = _load_checkpoint(ck, params)
        rng.bit_generator.state = rng_state
        return state, _Accumulated(rows, parts, snaps, max_ov)
    x, radii, side = random_configuration(params.n_particles, params.phi, rng)
    return sim.init(x, radii, (side, side)), _Accumulated([], [], [])


def _snapshot_path(ck: Path, index: int) -> Path:
    return ck.with_name(ck.name + ".snapshots") / f"snapshot_{index:05d}.h5"


def _save_checkpoint(
    ck: Path,
    params: SuspensionParams,
    state: State,
    acc: _Accumulated,
    rng: np.random.Generator,
) -> None:
    """Write the complete state atomically (temporary file, then os.replace)."""
    ck.parent.mkdir(parents=True, exist_ok=True)
    payload = {f"state_{k}": getattr(state, k) for k in _STATE_ARRAYS}
    payload.update({f"state_{k}": np.array(getattr(state, k)) for k in _STATE_SCALARS})
    payload["state_box"] = np.array(state.box)
    payload["rows"] = np.array(acc.rows, dtype=np.float64)
    payload["parts"] = np.array(acc.parts, dtype=np.float64)
    payload["n_snapshots"] = np.array(len(acc.snaps))
    payload["max_overlap"] = np.array(acc.max_overlap)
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
