"""The rheology time series of a run and the snapshot extraction from one evaluated step.

Stresses are in sigma0, tension positive (METHODS.md 00, decisions 4-5): the particle
pressure is P = -(sigma_xx + sigma_yy)/2, N1 = sigma_xx - sigma_yy, mu = sigma_xy/P and
the relative viscosity eta_r = sigma_xy/rate includes the solvent's 1.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from forcespace.geometry.lees_edwards import sheared_box_cell, wrap_positions_velocities
from forcespace.results import Provenance, Result
from forcespace.suspension.forces import Evaluation, StressParts
from forcespace.suspension.snapshot import Snapshot
from forcespace.suspension.state import State
from forcespace.units import SIGMA0

#: Stress parts, in the order of the (T, 4, 3) ``sigma_parts`` array.
STRESS_PARTS = tuple(f.name for f in dataclasses.fields(StressParts))

#: Scalar columns of a rheology row, in order.
COLUMNS = (
    "strain",
    "time",
    "shear_rate",
    "dt",
    "n_contacts",
    "n_frictional",
    "n_sliding",
    "max_overlap",
    "stress_error",
    "residual",
)


@dataclasses.dataclass(frozen=True)
class Rheology(Result):
    """Time series, one row every ``record_interval`` steps (T rows)."""

    strain: np.ndarray  # (T,) cumulated strain
    time: np.ndarray  # (T,) [1/gamma_dot0]
    shear_rate: np.ndarray  # (T,) [gamma_dot0]
    dt: np.ndarray  # (T,) time step [1/gamma_dot0]
    sigma_parts: np.ndarray  # (T, 4, 3) (xx, xy, yy) per part STRESS_PARTS [sigma0]
    n_contacts: np.ndarray  # (T,) int, pairs in contact
    n_frictional: np.ndarray  # (T,) int, sticking + sliding
    n_sliding: np.ndarray  # (T,) int
    max_overlap: np.ndarray  # (T,) largest overlap -h [a]
    stress_error: np.ndarray  # (T,) |sigma_xy - target|/target at that step (nan: rate control)
    residual: np.ndarray  # (T,) max|R U - F|/max|F| at that step
    provenance: Provenance = dataclasses.field(default_factory=Provenance)

    SCHEMA_VERSION = 1

    @property
    def sigma(self) -> np.ndarray:
        """(T, 3) total stress (xx, xy, yy) [sigma0]."""
        return self.sigma_parts.sum(axis=1)

    @property
    def sigma_xy(self) -> np.ndarray:
        """(T,) total shear stress [sigma0]."""
        return self.sigma[:, 1]

    @property
    def eta_r(self) -> np.ndarray:
        """(T,) relative viscosity sigma_xy / rate (solvent included)."""
        return self.sigma_xy / self.shear_rate

    @property
    def pressure(self) -> np.ndarray:
        """(T,) particle pressure P = -(sigma_xx + sigma_yy)/2 [sigma0]."""
        s = self.sigma
        return -0.5 * (s[:, 0] + s[:, 2])

    @property
    def n1(self) -> np.ndarray:
        """(T,) first normal-stress difference sigma_xx - sigma_yy [sigma0]."""
        s = self.sigma
        return s[:, 0] - s[:, 2]

    @property
    def mu(self) -> np.ndarray:
        """(T,) macroscopic friction sigma_xy / P."""
        return self.sigma_xy / self.pressure

    def part(self, name: str) -> np.ndarray:
        """(T, 3) stress of one part ('contact', 'repulsion', 'lubrication', 'solvent')."""
        return self.sigma_parts[:, STRESS_PARTS.index(name), :]

    def steady(self, strain_min: float) -> np.ndarray:
        """Boolean mask of the rows with strain >= strain_min."""
        return self.strain >= strain_min

    def mean_eta_r(self, strain_min: float) -> float:
        """Time-weighted steady viscosity: integral sigma_xy dt / integral rate dt."""
        m = self.steady(strain_min)
        w = self.dt[m]
        return float(np.sum(self.sigma_xy[m] * w) / np.sum(self.shear_rate[m] * w))


def rheology_row(state: State, ev: Evaluation, target_code: float) -> tuple[list, np.ndarray]:
    """One row (scalars in COLUMNS order, stress parts (4, 3) [sigma0]) of an evaluated state."""
    parts = ev.stress.as_array() / SIGMA0
    total_xy = float(ev.stress.total[1])
    err = abs(total_xy - target_code) / target_code if math.isfinite(target_code) else math.nan
    cs = ev.contact_state
    row = [
        state.strain,
        state.time,
        ev.shear_rate,
        ev.dt,
        int((cs != 0).sum()),
        int(((cs == 2) | (cs == 3)).sum()),
        int((cs == 3).sum()),
        ev.max_overlap,
        err,
        ev.residual,
    ]
    return row, parts


def rheology_from_rows(rows: list, parts: list, provenance: Provenance) -> Rheology:
    """Assemble the time series from accumulated rows."""
    table = np.array(rows, dtype=np.float64).reshape(-1, len(COLUMNS))
    col = {name: table[:, k] for k, name in enumerate(COLUMNS)}
    p = np.array(parts, dtype=np.float64).reshape(-1, len(STRESS_PARTS), 3)
    return Rheology(
        strain=col["strain"],
        time=col["time"],
        shear_rate=col["shear_rate"],
        dt=col["dt"],
        sigma_parts=p,
        n_contacts=col["n_contacts"].astype(np.int64),
        n_frictional=col["n_frictional"].astype(np.int64),
        n_sliding=col["n_sliding"].astype(np.int64),
        max_overlap=col["max_overlap"],
        stress_error=col["stress_error"],
        residual=col["residual"],
        provenance=provenance,
    )


def make_snapshot(state: State, ev: Evaluation, sigma: float | None) -> Snapshot:
    """The Snapshot of an evaluated state: wrapped positions, interacting pairs, forces, drag."""
    lx, ly = state.box
    cell = sheared_box_cell(lx, ly, state.le_offset)
    n = state.radii.shape[0]
    uv = ev.velocity.reshape(n, 3)
    rate = ev.shear_rate
    pos, vel, wrap = wrap_positions_velocities(state.positions, uv[:, :2], cell, rate)
    omega = uv[:, 2].copy()
    keep = ev.active
    pi, pj = state.pair_i[keep], state.pair_j[keep]
    shift = state.shift[keep] + wrap[pj] - wrap[pi]
    drag = -state.radii[:, None] * (vel - np.column_stack((rate * pos[:, 1], np.zeros(n))))
    torque = -(4.0 / 3.0) * state.radii**3 * (omega + 0.5 * rate)
    return Snapshot(
        positions=pos,
        radii=state.radii.copy(),
        velocities=vel,
        angular_velocities=omega,
        box_size=np.array([lx, ly]),
        le_offset=float(state.le_offset),
        strain=float(state.strain),
        time=float(state.time),
        shear_rate=float(rate),
        sigma=math.nan if sigma is None else float(sigma),
        pair_i=pi.astype(np.int64),
        pair_j=pj.astype(np.int64),
        pair_shift=shift.astype(np.int64),
        gap=ev.gap[keep].copy(),
        contact_state=ev.contact_state[keep].astype(np.int8),
        force_contact=(ev.f_spring + ev.f_dashpot)[keep],
        force_repulsion=ev.f_rep[keep],
        force_lubrication=ev.f_lub[keep],
        drag_force=drag,
        drag_torque=torque,
    )
