"""The snapshot: one instant of a sheared suspension, all that stage 2 needs.

Conventions (METHODS.md 00, decisions 1 and 5):

* x is the flow direction, y the gradient direction, simple shear
  U_inf(x) = (shear_rate * y, 0), Omega_inf = -shear_rate/2 (about z);
* stored positions lie in the centred cell, y in [-L_y/2, L_y/2), so the imposed
  flow vanishes at y = 0 (as LF_DEM's ``origin_zero_flow``);
* the cell has lattice vectors a1 = (L_x, 0), a2 = (le_offset, L_y), le_offset in
  [0, L_x) (the Lees-Edwards offset);
* each interacting pair (i, j), i < j, is stored once with its integer image shift
  n = (n1, n2): the branch vector is r_ij = x_j + n1 a1 + n2 a2 - x_i;
* pair forces are forces **by i on j** (f_{i->j}); the force on i is -f_{i->j};
* ``drag_force`` is the one-body Stokes drag on each particle,
  -a_i (U_i - U_inf(x_i)) in code units, and ``drag_torque`` the one-body
  rotational drag -(4/3) a_i^3 (Omega_i - Omega_inf). Force balance of particle i
  reads  sum_j f_{j->i} + drag_force_i = 0  (lubrication is a pair force).

Units: lengths [a], forces [F0], velocities [gamma_dot0 a], rates [gamma_dot0],
stresses [sigma0].
"""

from __future__ import annotations

import dataclasses
from enum import IntEnum

import numpy as np

from forcespace.geometry.box import PeriodicCell
from forcespace.geometry.lees_edwards import sheared_box_cell
from forcespace.results import Result


class ContactState(IntEnum):
    """State of an interacting pair (LF_DEM's codes)."""

    NONE = 0
    FRICTIONLESS = 1
    STICKING = 2
    SLIDING = 3


@dataclasses.dataclass(frozen=True)
class Snapshot(Result):
    """One configuration with its pair forces split by component.

    Shapes: N particles, E interacting pairs.
    """

    positions: np.ndarray  # (N, 2) [a], centred cell
    radii: np.ndarray  # (N,) [a]
    velocities: np.ndarray  # (N, 2) [gamma_dot0 a], total (affine + non-affine)
    angular_velocities: np.ndarray  # (N,) [gamma_dot0], about z
    box_size: np.ndarray  # (2,) (L_x, L_y) [a]
    le_offset: float  # Lees-Edwards offset of a2 along x, in [0, L_x) [a]
    strain: float  # cumulated strain
    time: float  # [1/gamma_dot0]
    shear_rate: float  # [gamma_dot0]
    sigma: float  # imposed shear stress [sigma0] (nan in rate control)
    pair_i: np.ndarray  # (E,) int64, i < j
    pair_j: np.ndarray  # (E,) int64
    pair_shift: np.ndarray  # (E, 2) int64, image of j
    gap: np.ndarray  # (E,) reduced gap xi = 2 r/(a_i + a_j) - 2
    contact_state: np.ndarray  # (E,) int8, ContactState
    force_contact: np.ndarray  # (E, 2) [F0] spring + dashpot, by i on j
    force_repulsion: np.ndarray  # (E, 2) [F0] by i on j
    force_lubrication: np.ndarray  # (E, 2) [F0] by i on j
    drag_force: np.ndarray  # (N, 2) [F0] one-body Stokes drag
    drag_torque: np.ndarray  # (N,) [F0 a] one-body rotational drag

    SCHEMA_VERSION = 1

    @property
    def n_particles(self) -> int:
        """Number of particles N."""
        return int(self.radii.shape[0])

    @property
    def cell(self) -> PeriodicCell:
        """The Lees-Edwards cell (a1 = (L_x, 0), a2 = (le_offset, L_y))."""
        return sheared_box_cell(float(self.box_size[0]), float(self.box_size[1]), self.le_offset)

    @property
    def branch_vectors(self) -> np.ndarray:
        """(E, 2) r_ij = x_j + n1 a1 + n2 a2 - x_i [a]."""
        shift = self.pair_shift @ self.cell.matrix.T
        return self.positions[self.pair_j] + shift - self.positions[self.pair_i]

    @property
    def pair_force(self) -> np.ndarray:
        """(E, 2) total pair force by i on j [F0]."""
        return self.force_contact + self.force_repulsion + self.force_lubrication
