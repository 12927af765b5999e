"""The simulator's frozen values: the model and the dynamical state with its Verlet list.

:class:`Model` holds the numbers of the force laws (METHODS.md 2.3-2.6) and of the
control (2.8) in code units; :class:`State` is the complete dynamical state, enough to
continue a run bit for bit. :func:`initial_state` starts one at rest,
:func:`rebuild` renews its Verlet list (carrying the tangential springs of lasting
contacts) and :func:`pair_terms` gives its per-pair geometry and forces. The step
that moves a state is :mod:`forcespace.suspension.step`.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from forcespace.errors import ParameterError
from forcespace.geometry.lees_edwards import sheared_box_cell
from forcespace.geometry.neighbors import neighbor_pairs
from forcespace.suspension import kernels
from forcespace.suspension.kernels import PairLaw, PairTerms
from forcespace.suspension.params import SuspensionParams
from forcespace.suspension.snapshot import ContactState
from forcespace.units import SIGMA0

# ContactState.NONE as a plain int: numpy compares an int8 array with it 6x faster
# than with the IntEnum member (8 us per comparison at E ~ 600)
NO_CONTACT = int(ContactState.NONE)


@dataclasses.dataclass(frozen=True)
class Model:
    """The numbers of the force laws and of the control, in code units."""

    kn: float
    kt: float
    mu_f: float
    t_c: float
    delta: float
    gap_max: float
    debye: float
    tangential: bool
    sigma_code: float  # imposed sigma_xy [F0/a^2] (nan in rate control)
    shear_rate: float  # imposed rate (nan in stress control)
    disp_max: float
    skin: float
    implicit_springs: bool = False
    stresslet: bool = False  # lubrication_stress == "stresslet"
    radii_sum: bool = False  # lubrication_distance == "radii_sum"

    @classmethod
    def from_params(cls, p: SuspensionParams) -> Model:
        """Model of a parameter set (k_n resolved, sigma converted to F0/a^2)."""
        kn = p.resolved_kn()
        return cls(
            kn=kn,
            kt=p.kt_ratio * kn,
            mu_f=p.mu_f,
            t_c=p.contact_relaxation_time,
            delta=p.lub_regularization,
            gap_max=p.lub_max_gap,
            debye=p.lambda_repulsion,
            tangential=p.lubrication == "tangential",
            sigma_code=p.sigma * SIGMA0 if p.stress_controlled else math.nan,
            shear_rate=math.nan if p.stress_controlled else float(p.shear_rate),
            disp_max=p.disp_max,
            skin=p.skin,
            implicit_springs=p.springs == "implicit",
            stresslet=p.lubrication_stress == "stresslet",
            radii_sum=p.lubrication_distance == "radii_sum",
        )

    def pair_law(self) -> PairLaw:
        """The force-law constants the compiled kernels read."""
        return PairLaw(
            self.kn, self.kt, self.mu_f, self.t_c, self.delta, self.gap_max, self.debye,
            self.tangential,
        )  # fmt: skip

    def list_cutoff(self, a_max: float) -> float:
        """Verlet-list cutoff: the largest interaction range (1 + gap_max/2)(2 a_max) + skin."""
        return (1.0 + 0.5 * self.gap_max) * 2.0 * a_max + self.skin


@dataclasses.dataclass(frozen=True)
class State:
    """Complete dynamical state (with the Verlet list), enough to continue bit for bit."""

    positions: np.ndarray  # (N, 2) [a], not wrapped between list rebuilds
    radii: np.ndarray  # (N,)
    box: tuple[float, float]  # (L_x, L_y)
    le_offset: float  # in [0, L_x)
    time: float
    strain: float
    step: int
    pair_i: np.ndarray  # (E,) int64
    pair_j: np.ndarray  # (E,) int64
    shift: np.ndarray  # (E, 2) int64
    xi_t: np.ndarray  # (E, 2) tangential stretch [a]
    contact_state: np.ndarray  # (E,) int8 ContactState
    disp_na: np.ndarray  # (N, 2) non-affine displacement since the last rebuild [a]
    strain_rebuild: float  # strain at the last rebuild
    dt_last: float = 0.0  # disp_max / v_max of the last step (implicit springs' dt_s)

    @property
    def cell_matrix(self) -> np.ndarray:
        """(2, 2) cell with columns a1, a2 (Lees-Edwards, geometry.lees_edwards)."""
        return sheared_box_cell(self.box[0], self.box[1], self.le_offset).matrix


def build_pairs(
    positions: np.ndarray, radii: np.ndarray, box: tuple[float, float], offset: float, model: Model
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Wrap positions into the centred cell and build the Verlet list.

    Returns (wrapped positions, i, j, shift) with pairs closer than their own range
    (1 + gap_max/2)(a_i + a_j) + skin.
    """
    cell = sheared_box_cell(box[0], box[1], offset)
    wrapped, _ = cell.wrap_with_shift(positions, centred=True)
    r_cut = model.list_cutoff(float(radii.max()))
    if r_cut >= cell.inscribed_radius:  # no self-images, one image per pair
        raise ParameterError(
            f"cell (L_x={box[0]:.3g}, L_y={box[1]:.3g}) too small for the interaction range "
            f"{r_cut:.3g}: increase n_particles"
        )
    nl = neighbor_pairs(wrapped, cell, r_cut)
    dist = nl.distance
    keep = dist < (1.0 + 0.5 * model.gap_max) * (radii[nl.i] + radii[nl.j]) + model.skin
    return (
        np.ascontiguousarray(wrapped),
        np.ascontiguousarray(nl.i[keep]),
        np.ascontiguousarray(nl.j[keep]),
        np.ascontiguousarray(nl.shift[keep]),
    )


def initial_state(
    positions: np.ndarray, radii: np.ndarray, box: tuple[float, float], model: Model
) -> State:
    """A state at rest (t = 0, strain 0, offset 0) with a fresh Verlet list."""
    pos, pi, pj, sh = build_pairs(positions, radii, box, 0.0, model)
    e = pi.shape[0]
    return State(
        positions=pos,
        radii=np.asarray(radii, dtype=np.float64),
        box=(float(box[0]), float(box[1])),
        le_offset=0.0,
        time=0.0,
        strain=0.0,
        step=0,
        pair_i=pi,
        pair_j=pj,
        shift=sh,
        xi_t=np.zeros((e, 2)),
        contact_state=np.zeros(e, dtype=np.int8),
        disp_na=np.zeros_like(pos),
        strain_rebuild=0.0,
    )


def pair_terms(state: State, model: Model) -> PairTerms:
    """Per-pair geometry, resistance coefficients and spring/repulsion forces of ``state``.

    The one call of :func:`forcespace.suspension.kernels.pair_terms` with the model's
    :class:`~forcespace.suspension.kernels.PairLaw`.
    """
    return kernels.pair_terms(
        state.positions, state.radii, state.pair_i, state.pair_j, state.shift,
        state.cell_matrix, state.xi_t, model.pair_law(),
    )  # fmt: skip


def rebuild(state: State, model: Model) -> State:
    """New Verlet list from wrapped positions; carries xi_t and states of lasting pairs."""
    cell = sheared_box_cell(state.box[0], state.box[1], state.le_offset)
    _, wrap = cell.wrap_with_shift(state.positions, centred=True)
    pos, pi, pj, sh = build_pairs(state.positions, state.radii, state.box, state.le_offset, model)
    xi_t = np.zeros((pi.shape[0], 2))
    cstate = np.zeros(pi.shape[0], dtype=np.int8)
    old = np.flatnonzero(state.contact_state != NO_CONTACT)
    if old.size:
        oi, oj = state.pair_i[old], state.pair_j[old]
        osh = state.shift[old] + wrap[oj] - wrap[oi]
        lookup = {
            (int(a), int(b), int(c), int(d)): k
            for k, (a, b, c, d) in enumerate(zip(oi, oj, osh[:, 0], osh[:, 1]))
        }
        for k in range(pi.shape[0]):
            hit = lookup.get((int(pi[k]), int(pj[k]), int(sh[k, 0]), int(sh[k, 1])))
            if hit is not None:
                xi_t[k] = state.xi_t[old[hit]]
                cstate[k] = state.contact_state[old[hit]]
    return dataclasses.replace(
        state,
        positions=pos,
        pair_i=pi,
        pair_j=pj,
        shift=sh,
        xi_t=xi_t,
        contact_state=cstate,
        disp_na=np.zeros_like(pos),
        strain_rebuild=state.strain,
    )
