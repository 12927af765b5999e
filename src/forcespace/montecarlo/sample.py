"""Metropolis Monte Carlo of the vertex gas in the fluctuating tiling box (seed SI; METHODS.md 5.3).

The seed's ensemble (its Eq. 6, beta = 1):

    Z = (1/N!) int dA exp(-N f_p* A) A^N int d^{2N}s exp(-U(M(mu) s)),

sampled with single-vertex Gaussian moves and, in the ``"npt"`` ensemble,
``box_moves_per_sweep`` affine box moves every ``box_move_every`` sweeps (a sweep is
N vertex moves), uniform in mu or in ln A (``box_variable``), with the acceptance
rule and Jacobians of :mod:`forcespace.montecarlo.moves`. The ``"nvt"`` ensemble
keeps mu fixed (for the mechanical route of METHODS.md 6.3 B, which reads the
recorded ``du_dmu``). Step widths are tuned towards ``target_acceptance`` during
the ``n_tune_sweeps`` first sweeps only (nothing is recorded then; the box width is
updated once per ``box_tune_window`` box moves, and moves made while the energy is
infinite, e.g. from a random start with overlapping hard disks, are not counted),
so that the production chain satisfies detailed balance.

Box-move defaults: 4 moves every sweep (the old default, the seed's "every tenth
MC step", was one move every 10 sweeps). Measured at N = 300, sigma = 15,
f_p* = 6.5e-4, mu_init = 0.3572, 200 tuning and 2000 production sweeps recorded
every sweep (tau_mu in sweeps; moves per sweep 0.1 / 1 / 2 / 4 / 8):

* ideal gas: tau_mu = 107 / 3.7 / 2.3 / 1.2 / 1.2 (n_eff_mu = 19 at the old default);
* soft Gaussian V = 0.5 exp(-h^2/8), cut-off 8: tau_mu = 245 / 3.3 / 2.3 / 1.3 / 1.2;
  at the old default mu was still drifting through production (n_eff_mu = 8, range
  0.270-0.337 against the equilibrium 0.282 +- 0.005), and the time per sweep grows
  1 : 1.1 : 1.3 : 1.8 from 1 to 8 moves, so 4 moves give the most independent
  samples per second. Moves uniform in ln A did as well as moves in mu (tau 1.2).
* the same Gaussian at N = 3000 (1000 sweeps after 100, recorded every 10): the old
  default left mu drifting from 0.357 to 0.186 through production (range
  0.186-0.348, tau_mu = 31 records); the new one equilibrates mu in the tuning
  sweeps (range 0.1856-0.1891, tau_mu = 1 record) at twice the time per sweep (a box
  move costs a quarter of a sweep there).

A box move keeps the cells and recomputes only their geometry (:func:`box_grid`)
unless the basis or the cell size has drifted too far, and sums each pair once, so
it costs about half a vertex sweep at N = 300 (less at larger N). Affine box moves
cannot decorrelate mu when the potential is stiff on the scale of the moves (hard
disks: any compression makes an overlap); ``converged`` and ``n_eff_mu`` say so.

Every run reports sampling diagnostics (METHODS.md 11.3; :mod:`forcespace.stats`,
:mod:`forcespace.montecarlo.diagnostics`):
the statistical inefficiencies ``tau_energy``, ``tau_mu`` (g = 1 + 2 sum C(t), in
recorded samples), ``n_eff_* = n / g``, the detected ``equilibration_start`` of the
energy, drift z-scores (mean of the last third minus the first, over the standard
error from each third's own g) and ``converged``.

Random numbers come from ``numpy.random.default_rng(seed)`` only: the same
parameters give the same run, bit for bit.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import ClassVar, Literal

import numpy as np
from numba import njit

from forcespace import paper
from forcespace.errors import ParameterError
from forcespace.geometry.box import lagrange_gauss_reduce
from forcespace.montecarlo.box import box_area, box_derivative_map, tiling_box
from forcespace.montecarlo.cells import (
    CellGeometry,
    CellGrid,
    build_grid,
    half_offsets,
    pair_energy_sum,
    regrow,
)

# the diagnostics' functions stay importable from here (forcespace.freeenergy.npt, ...)
from forcespace.montecarlo.diagnostics import drift_z as drift_z
from forcespace.montecarlo.diagnostics import inefficiency as inefficiency
from forcespace.montecarlo.diagnostics import mean_energy_z as mean_energy_z
from forcespace.montecarlo.diagnostics import sampling_diagnostics
from forcespace.montecarlo.energy import grid_sums, pair_factor
from forcespace.montecarlo.moves import (
    OVERFLOW,
    VertexDraws,
    box_move_log_ratio,
    tuned_step,
    vertex_moves,
)
from forcespace.params import Params, require_choice, require_positive, require_range
from forcespace.potential.model import EffectivePotential
from forcespace.progress import ProgressCallback, report
from forcespace.results import Provenance, Result

BOX_VARIABLES = ("mu", "log_area")


@dataclasses.dataclass(frozen=True)
class MonteCarloParams(Params):
    """Parameters of a vertex-gas Monte Carlo run (METHODS.md 5.3, decisions 10-11)."""

    STAGE = "montecarlo"
    # sigma_box is the documented key of sigma (the field keeps its name: it is in the
    # content keys of results; forcespace.params)
    ALIASES: ClassVar[Mapping[str, str]] = {"sigma_box": "sigma"}

    n_vertices: int = paper.N_V  # N_v
    sigma: float = paper.SIGMA_BOX  # sigma_box = Gamma_yy = -Gamma_xx [force units]
    f_p_star: float = paper.F_P_STAR  # the seed's "pressure" [1/force units^2]
    mu_init: float = paper.IDEAL_GAS_MU_STAR  # initial (NVT: fixed) box parameter mu
    ensemble: Literal["npt", "nvt"] = "npt"
    n_sweeps: int = 1000  # production sweeps (one sweep = N_v vertex moves)
    n_tune_sweeps: int = 100  # tuning / equilibration sweeps before recording
    box_move_every: int = 1  # box moves every this many sweeps (NPT)
    box_moves_per_sweep: int = 4  # box moves each time (NPT; see the module docstring)
    box_variable: Literal["mu", "log_area"] = "mu"  # the variable a box move is uniform in
    box_tune_window: int = 20  # box moves per width update during the tuning sweeps
    vertex_step: float = 0.1  # initial Gaussian step per component [force units]
    mu_step: float = 0.005  # initial box-move half-width in mu (converted for log_area)
    target_acceptance: float = 0.4  # for the step tuning (vertex and box moves)
    mu_min: float = 0.0  # box moves outside (mu_min, mu_max) are rejected
    mu_max: float = 1.0
    pair_counting: Literal["once", "seed_double"] = "once"
    record_every: int = 10  # record mu, A, U, dU/dmu every this many sweeps
    n_saved_frames: int = 10  # configurations saved, evenly spaced over production
    cells_per_cutoff: int = 5  # cell-list resolution (cells per cut-off length)
    jump_fraction: float = 0.0  # jump moves (uniform anywhere) per sweep, per vertex
    min_n_eff: float = 20.0  # effective samples (energy; and mu in NPT) for ``converged``
    max_drift: float = 4.0  # largest |drift z-score| (first against last third) for ``converged``
    seed: int = 0

    def validate(self) -> None:
        require_range("n_vertices", self.n_vertices, 1, None)
        require_positive("sigma", self.sigma)
        require_range("f_p_star", self.f_p_star, 0.0, None)
        require_range("mu_min", self.mu_min, 0.0, 1.0, hi_open=True)
        require_range("mu_max", self.mu_max, self.mu_min, 1.0, lo_open=True)
        require_range("mu_init", self.mu_init, self.mu_min, self.mu_max, lo_open=True, hi_open=True)
        require_choice("ensemble", self.ensemble, ("npt", "nvt"))
        require_range("n_sweeps", self.n_sweeps, 1, None)
        require_range("n_tune_sweeps", self.n_tune_sweeps, 0, None)
        require_range("box_move_every", self.box_move_every, 1, None)
        require_range("box_moves_per_sweep", self.box_moves_per_sweep, 1, None)
        require_choice("box_variable", self.box_variable, BOX_VARIABLES)
        require_range("box_tune_window", self.box_tune_window, 1, None)
        require_positive("vertex_step", self.vertex_step)
        require_positive("mu_step", self.mu_step)
        require_range(
            "target_acceptance", self.target_acceptance, 0.0, 1.0, lo_open=True, hi_open=True
        )
        require_choice("pair_counting", self.pair_counting, ("once", "seed_double"))
        require_range("record_every", self.record_every, 1, None)
        require_range("n_saved_frames", self.n_saved_frames, 0, None)
        require_range("cells_per_cutoff", self.cells_per_cutoff, 1, 8)
        require_range("jump_fraction", self.jump_fraction, 0.0, 10.0)
        require_range("min_n_eff", self.min_n_eff, 0.0, None)
        require_positive("max_drift", self.max_drift)


@dataclasses.dataclass(frozen=True)
class HeightFrame:
    """A sampled configuration as a height frame: ``heights`` (N, 2), ``lattice`` (2, 2) columns."""

    heights: np.ndarray
    lattice: np.ndarray


@dataclasses.dataclass(frozen=True)
class MonteCarloRun(Result):
    """Time series and configurations of one Monte Carlo run.

    Recorded every ``params.record_every`` production sweeps (``sweep``, (n_rec,)):
    ``mu``, ``area`` = A(mu) [force units^2], ``energy`` U (with the pair-counting
    factor, without N f_p* A), ``du_dmu`` (METHODS.md 6.3 B; recorded in both
    ensembles). Acceptance rates are over production; ``vertex_step`` is the tuned
    vertex width, ``box_step`` the tuned box half-width in the move's own variable
    (``params.box_variable``) and ``mu_step`` the same expressed in mu (at
    ``final_mu``). ``heights`` (n_saved, N, 2) and ``lattices`` (n_saved, 2, 2)
    (columns Gamma_x, Gamma_y) hold saved configurations at ``saved_sweeps``;
    ``final_s`` (N, 2) and ``final_mu`` the last state; ``start`` is ``"given"``
    when ``initial_s`` started the chain, else ``"random"``.

    Sampling diagnostics (module docstring; NaN where undefined, e.g. ``tau_mu`` in
    NVT or an infinite energy): ``tau_energy``, ``tau_mu`` statistical
    inefficiencies in recorded samples (a constant mu in NPT, no box move accepted,
    counts as tau = n); ``n_eff_energy``, ``n_eff_mu`` = n / tau;
    ``equilibration_start`` the record index where the energy's equilibrated region
    starts (-1 if undefined); ``energy_drift``, ``mu_drift`` z-scores; ``converged``
    when the n_eff (energy, and mu in NPT) reach ``params.min_n_eff`` and the drifts
    stay within ``params.max_drift``.
    """

    SCHEMA_VERSION: ClassVar[int] = 1

    params: MonteCarloParams
    sweep: np.ndarray
    mu: np.ndarray
    area: np.ndarray
    energy: np.ndarray
    du_dmu: np.ndarray
    vertex_acceptance: float
    box_acceptance: float
    vertex_step: float
    mu_step: float
    heights: np.ndarray
    lattices: np.ndarray
    saved_sweeps: np.ndarray
    final_s: np.ndarray
    final_mu: float
    box_step: float = math.nan
    start: str = "random"
    tau_energy: float = math.nan
    tau_mu: float = math.nan
    n_eff_energy: float = math.nan
    n_eff_mu: float = math.nan
    equilibration_start: int = -1
    energy_drift: float = math.nan
    mu_drift: float = math.nan
    converged: bool = False
    # the sampled g2 against the data's (NVT at the data's box; set by the study's mc
    # stage, forcespace.montecarlo.compare.sampled_g2_chi2): chi2 per comparison bin
    # over g2_chi2_bins bins, and against the data transposed / mirrored (NaN: not run)
    g2_chi2: float = math.nan
    g2_chi2_bins: int = 0
    g2_chi2_transposed: float = math.nan
    g2_chi2_mirrored: float = math.nan
    jump_acceptance: float = math.nan  # acceptance of the jump moves (NaN: none made)
    # a second chain from another start (the study's mc stage: a random gas beside the
    # data's own vertices): z of the difference of the two mean energies per vertex,
    # each with its autocorrelation-corrected error (|z| > 3: the chains disagree)
    starts_energy_z: float = math.nan
    provenance: Provenance = dataclasses.field(default_factory=Provenance)

    def frames(self) -> list[HeightFrame]:
        """The saved configurations as height frames (for the stage-3 g2 code)."""
        return [HeightFrame(h, m) for h, m in zip(self.heights, self.lattices)]


@dataclasses.dataclass
class _State:
    grid: CellGrid
    mu: float
    energy: float
    jumps_accepted: int = 0


def _sweep(
    state: _State, potential: EffectivePotential, params: MonteCarloParams,
    rng: np.random.Generator, step: float, factor: float,
) -> int:  # fmt: skip
    """N Gaussian vertex moves (random picks), then ``jump_fraction`` N jump moves.

    A jump move puts the vertex at a uniformly random point of the cell (a symmetric
    proposal, accepted with min{1, exp(-c dE)}): it decorrelates a clustered or
    dense gas that Gaussian steps of the tuned width (a small fraction of the
    spacing) explore only by slow diffusion. Returns the accepted Gaussian moves
    (which the step tuning reads); ``state.jumps_accepted`` counts the jumps.
    """
    n = params.n_vertices
    accepted = _moves(
        state, potential, rng.integers(0, n, size=n), rng.standard_normal((n, 2)),
        rng.random(n), step, factor,
    )  # fmt: skip
    n_jump = round(params.jump_fraction * n)
    if n_jump:
        picks = rng.integers(0, n, size=n_jump)
        cell = rng.random((n_jump, 2)) @ state.grid.reduced.T  # R u: uniform in the cell
        state.jumps_accepted += _moves(
            state, potential, picks, cell / step, rng.random(n_jump), step, factor
        )
    return accepted


def _moves(
    state: _State, potential: EffectivePotential, picks: np.ndarray, normals: np.ndarray,
    uniforms: np.ndarray, step: float, factor: float,
) -> int:  # fmt: skip
    """The moves dh = step * normals of ``picks``; grows the cells on overflow and resumes."""
    kargs = potential.kernel_args()
    draws = VertexDraws(picks, normals, uniforms, step)
    start, accepted = 0, 0
    while True:
        g = state.grid
        out = vertex_moves(g.t, g.geometry(), g.store(), g.reduced_inv, kargs, draws, factor, start)
        accepted += out.n_accepted
        start = out.next_move
        state.energy += out.delta_energy
        if out.status != OVERFLOW:
            break
        state.grid = regrow(g)
    if not math.isfinite(state.energy):
        state.energy = factor * grid_sums(state.grid, potential)[0]
    return accepted


def _cell_count(cutoff: float, plane: float, n_vertices: int, per_cutoff: int) -> int:
    """The cell count :func:`~forcespace.montecarlo.cells.build_grid` picks along one axis."""
    if cutoff <= 0:
        return 1
    n = max(1, math.floor(plane * per_cutoff / cutoff))
    return min(n, max(1, 2 * math.isqrt(n_vertices) + 1))


@njit(cache=True)
def _cell_offsets(reduced, n_a, n_b, k_a, k_b, cutoff):  # pragma: no cover - compiled
    """:func:`~forcespace.montecarlo.cells.cell_offsets`, compiled (same set, same order)."""
    c00, c01 = reduced[0, 0] / n_a, reduced[0, 1] / n_b
    c10, c11 = reduced[1, 0] / n_a, reduced[1, 1] / n_b
    out = np.empty(((2 * k_a + 1) * (2 * k_b + 1), 2), dtype=np.int64)
    corner_a = (-1.0, 1.0, 1.0, -1.0)
    corner_b = (-1.0, -1.0, 1.0, 1.0)
    m = 0
    for da in range(-k_a, k_a + 1):
        for db in range(-k_b, k_b + 1):
            keep = abs(da) <= 1 and abs(db) <= 1
            if not keep:
                dist = np.inf
                for k in range(4):
                    j = (k + 1) % 4
                    px = c00 * (da + corner_a[k]) + c01 * (db + corner_b[k])
                    py = c10 * (da + corner_a[k]) + c11 * (db + corner_b[k])
                    dx = c00 * (da + corner_a[j]) + c01 * (db + corner_b[j]) - px
                    dy = c10 * (da + corner_a[j]) + c11 * (db + corner_b[j]) - py
                    dd = dx * dx + dy * dy
                    lam = 0.0 if dd == 0.0 else min(1.0, max(0.0, -(px * dx + py * dy) / dd))
                    dist = min(dist, math.hypot(px + lam * dx, py + lam * dy))
                keep = dist < cutoff
            if keep:
                out[m, 0] = da
                out[m, 1] = db
                m += 1
    return out[:m].copy()


def box_grid(grid: CellGrid, matrix: np.ndarray, per_cutoff: int) -> CellGrid:
    """The same fractional configuration in the box ``matrix`` (an affine box move).

    The grid's unimodular matrix U is kept while R = matrix U stays as good a basis as
    the Lagrange-Gauss reduced one (smallest lattice-plane spacing within 10%; in the
    seed's family |Gamma_x| = |Gamma_y|, so the reduction hesitates between two
    equivalent bases at every mu). Then the reduced coordinates t = U^-1 s and the
    cell contents are unchanged: the cells are kept (while their counts stay within
    25% of those :func:`~forcespace.montecarlo.cells.build_grid` would choose), only
    the geometry (reach k_a, k_b and the offsets) is recomputed, and the arrays are
    shared with ``grid`` (one of the two is discarded after the move). Otherwise the
    grid is built afresh. Any basis and cell counts give the same pairs.
    """
    matrix = np.asarray(matrix, dtype=np.float64)
    reduced = matrix @ grid.unimodular.astype(np.float64)
    d_a, d_b = _planes(reduced)
    best = min(_planes(lagrange_gauss_reduce(matrix)[0]))
    n = grid.t.shape[0]
    n_a, n_b = grid.n_a, grid.n_b
    best_a = _cell_count(grid.cutoff, d_a, n, per_cutoff)
    best_b = _cell_count(grid.cutoff, d_b, n, per_cutoff)
    if (
        min(d_a, d_b) < 0.9 * best
        or abs(n_a - best_a) > best_a // 4
        or abs(n_b - best_b) > best_b // 4
    ):
        return build_grid(grid.s, matrix, grid.cutoff, per_cutoff, grid.cell_id.shape[1])
    k_a = math.ceil(grid.cutoff * n_a / d_a) if grid.cutoff > 0 else 0
    k_b = math.ceil(grid.cutoff * n_b / d_b) if grid.cutoff > 0 else 0
    return dataclasses.replace(
        grid, matrix=matrix, reduced=reduced, reduced_inv=np.linalg.inv(reduced), k_a=k_a,
        k_b=k_b, offsets=_cell_offsets(reduced, n_a, n_b, k_a, k_b, grid.cutoff),
    )  # fmt: skip


def _grid_energy(grid: CellGrid, potential: EffectivePotential) -> float:
    """Total energy at c = 1, each pair once (half-shell offsets)."""
    if potential.cutoff <= 0 or grid.t.shape[0] == 0:
        return 0.0
    geometry = CellGeometry(grid.reduced, grid.n_a, grid.n_b, half_offsets(grid.offsets))
    return float(pair_energy_sum(geometry, grid.store(), grid.t, potential.kernel_args()))


def _box_move(
    state: _State, potential: EffectivePotential, params: MonteCarloParams,
    rng: np.random.Generator, width: float, factor: float,
) -> bool:  # fmt: skip
    u = rng.uniform(-width, width)
    log_u = math.log(rng.random() + 1e-300)
    a_old = box_area(state.mu, params.sigma)
    if params.box_variable == "mu":
        mu_new = state.mu + u
    else:
        mu_new = 1.0 / math.sqrt(1.0 + a_old * math.exp(u) / params.sigma**2)
    if not params.mu_min < mu_new < params.mu_max:
        return False
    grid_new = box_grid(state.grid, tiling_box(mu_new, params.sigma), params.cells_per_cutoff)
    e_new = factor * _grid_energy(grid_new, potential)
    a_new = box_area(mu_new, params.sigma)
    delta = box_move_log_ratio(
        e_new - state.energy, params.n_vertices, params.f_p_star, a_old, a_new, state.mu,
        mu_new, params.box_variable,
    )  # fmt: skip
    if log_u < delta:
        state.grid, state.mu, state.energy = grid_new, mu_new, e_new
        return True
    return False


def _mu_per_box_unit(mu: float, variable: str) -> float:
    """|d mu / d(box variable)|: 1 for mu, mu (1 - mu^2)/2 for ln A."""
    return 1.0 if variable == "mu" else 0.5 * mu * (1.0 - mu * mu)


def monte_carlo(
    potential: EffectivePotential,
    params: MonteCarloParams | None = None,
    progress: ProgressCallback | None = None,
    initial_s: np.ndarray | None = None,
) -> MonteCarloRun:
    """Sample the vertex gas with ``potential`` (see the module docstring).

    ``initial_s`` (N, 2) fractional coordinates start the chain (default: uniform
    random). Progress is reported once per recorded sample.

    >>> from forcespace.potential.analytic import zero_potential
    >>> run = monte_carlo(zero_potential(), MonteCarloParams(n_vertices=20, n_sweeps=50,
    ...                   n_tune_sweeps=10, box_move_every=1, record_every=5))
    >>> run.mu.shape, float(run.energy.max()), run.start, run.tau_energy
    ((10,), 0.0, 'random', 1.0)
    """
    params = MonteCarloParams() if params is None else params
    rng = np.random.default_rng(params.seed)
    n = params.n_vertices
    state, factor = _initial_state(potential, params, rng, initial_s)
    npt = params.ensemble == "npt"
    step = params.vertex_step
    width = params.mu_step / _mu_per_box_unit(params.mu_init, params.box_variable)
    width_max = 0.5 / _mu_per_box_unit(0.5, params.box_variable)  # 0.5 in mu, 2.7 in ln A
    total = params.n_tune_sweeps + params.n_sweeps
    recorder = _Recorder(params)
    counts = _Counts()
    for sweep in range(1, total + 1):
        tuning = sweep <= params.n_tune_sweeps
        step_max = 0.5 * min(_plane_distances(state.grid))
        accepted = _sweep(state, potential, params, rng, min(step, step_max), factor)
        if tuning:
            step = tuned_step(step, accepted / n, params.target_acceptance, 1e-5, step_max)
        else:
            counts.vertex += accepted
        if npt and sweep % params.box_move_every == 0:
            width = _box_moves(
                state, potential, params, rng, width, width_max, factor, tuning, counts
            )
        if tuning:
            continue
        recorder.production_sweep(
            state, potential, params, factor, sweep - params.n_tune_sweeps, progress
        )
    return _run_result(params, state, recorder, counts, step, width, initial_s is None, total)


def _initial_state(
    potential: EffectivePotential, params: MonteCarloParams, rng: np.random.Generator,
    initial_s: np.ndarray | None,
) -> tuple[_State, float]:  # fmt: skip
    """The chain's first state (at ``mu_init``, from ``initial_s`` or uniform random) and c."""
    n = params.n_vertices
    if initial_s is None:
        s0 = rng.random((n, 2))
    else:
        s0 = np.asarray(initial_s, dtype=np.float64)
        if s0.shape != (n, 2):
            raise ParameterError(f"initial_s must have shape ({n}, 2), got {s0.shape}")
        s0 = s0 - np.floor(s0)
    factor = pair_factor(params.pair_counting)
    grid = build_grid(
        s0, tiling_box(params.mu_init, params.sigma), potential.cutoff, params.cells_per_cutoff
    )
    return _State(grid, params.mu_init, factor * grid_sums(grid, potential)[0]), factor


@dataclasses.dataclass
class _Counts:
    """Accepted moves: over production (vertex, box, box tries) and in the box-width window."""

    vertex: int = 0
    box: int = 0
    box_tries: int = 0
    window: int = 0
    window_tries: int = 0


def _box_moves(
    state: _State, potential: EffectivePotential, params: MonteCarloParams,
    rng: np.random.Generator, width: float, width_max: float, factor: float, tuning: bool,
    counts: _Counts,
) -> float:  # fmt: skip
    """``box_moves_per_sweep`` box moves; the width, tuned once per window while ``tuning``."""
    for _ in range(params.box_moves_per_sweep):
        finite = math.isfinite(state.energy)
        ok = _box_move(state, potential, params, rng, width, factor)
        if not tuning:
            counts.box += ok
            counts.box_tries += 1
        elif finite:  # a move from an infinite energy says nothing about the width
            counts.window += ok
            counts.window_tries += 1
            if counts.window_tries >= params.box_tune_window:
                rate = counts.window / counts.window_tries
                width = tuned_step(width, rate, params.target_acceptance, 1e-6, width_max)
                counts.window = counts.window_tries = 0
    return width


class _Recorder:
    """The production record: the series every ``record_every`` sweeps, the saved frames."""

    def __init__(self, params: MonteCarloParams) -> None:
        self.n_rec = params.n_sweeps // params.record_every
        self.rec = {k: np.zeros(self.n_rec) for k in ("mu", "area", "energy", "du_dmu")}
        self.sweep = np.zeros(self.n_rec, dtype=np.int64)
        n_save = min(params.n_saved_frames, params.n_sweeps)
        self.save_at = set((np.arange(1, n_save + 1) * params.n_sweeps) // max(n_save, 1))
        self.heights: list[np.ndarray] = []
        self.lattices: list[np.ndarray] = []
        self.saved_sweeps: list[int] = []
        self.k = 0

    def production_sweep(
        self, state: _State, potential: EffectivePotential, params: MonteCarloParams,
        factor: float, prod: int, progress: ProgressCallback | None,
    ) -> None:  # fmt: skip
        """After production sweep ``prod``: record (energy recomputed afresh) and save."""
        if prod % params.record_every == 0 and self.k < self.n_rec:
            e, w = grid_sums(state.grid, potential, box_derivative_map(state.mu))
            state.energy = factor * e
            self.rec["mu"][self.k] = state.mu
            self.rec["area"][self.k] = box_area(state.mu, params.sigma)
            self.rec["energy"][self.k] = state.energy
            self.rec["du_dmu"][self.k] = factor * w
            self.sweep[self.k] = prod
            self.k += 1
            report(progress, prod, params.n_sweeps, f"mu {state.mu:.4f}, U {state.energy:.4g}")
        if prod in self.save_at:
            self.heights.append(state.grid.heights)
            self.lattices.append(tiling_box(state.mu, params.sigma))
            self.saved_sweeps.append(prod)


def _run_result(
    params: MonteCarloParams, state: _State, recorder: _Recorder, counts: _Counts, step: float,
    width: float, random_start: bool, total: int,
) -> MonteCarloRun:  # fmt: skip
    """The :class:`MonteCarloRun` of a finished chain, with its sampling diagnostics."""
    n = params.n_vertices
    rec = recorder.rec
    npt = params.ensemble == "npt"
    diagnostics = sampling_diagnostics(
        rec["energy"], rec["mu"], npt, params.min_n_eff, params.max_drift
    )
    return MonteCarloRun(
        params=params,
        sweep=recorder.sweep,
        mu=rec["mu"],
        area=rec["area"],
        energy=rec["energy"],
        du_dmu=rec["du_dmu"],
        vertex_acceptance=counts.vertex / (n * params.n_sweeps),
        box_acceptance=counts.box / counts.box_tries if counts.box_tries else math.nan,
        vertex_step=float(min(step, 0.5 * min(_plane_distances(state.grid)))),
        mu_step=float(width * _mu_per_box_unit(state.mu, params.box_variable)),
        heights=np.array(recorder.heights).reshape(len(recorder.heights), n, 2),
        lattices=np.array(recorder.lattices).reshape(len(recorder.lattices), 2, 2),
        saved_sweeps=np.array(recorder.saved_sweeps, dtype=np.int64),
        final_s=state.grid.s,
        final_mu=float(state.mu),
        box_step=float(width),
        start="random" if random_start else "given",
        jump_acceptance=_jump_acceptance(state.jumps_accepted, params, total),
        provenance=Provenance.make("montecarlo", params, seed=params.seed),
        **diagnostics,  # type: ignore[arg-type]
    )


def _planes(r: np.ndarray) -> tuple[float, float]:
    """Lattice-plane spacings (d_a, d_b) of the basis ``r`` (columns)."""
    area = abs(float(np.linalg.det(r)))
    return area / float(np.hypot(*r[:, 1])), area / float(np.hypot(*r[:, 0]))


def _jump_acceptance(accepted: int, params: MonteCarloParams, sweeps: int) -> float:
    """Accepted over attempted jump moves, tuning sweeps included (NaN: none made)."""
    tries = round(params.jump_fraction * params.n_vertices) * sweeps
    return accepted / tries if tries else math.nan


def _plane_distances(grid: CellGrid) -> tuple[float, float]:
    return _planes(grid.reduced)
