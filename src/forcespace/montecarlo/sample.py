"""Metropolis Monte Carlo of the vertex gas in the fluctuating tiling box (seed SI; METHODS.md 5.3).

The seed's ensemble (its Eq. 6, beta = 1):

    Z = (1/N!) int dA exp(-N f_p* A) A^N int d^{2N}s exp(-U(M(mu) s)),

sampled with single-vertex Gaussian moves and, in the ``"npt"`` ensemble, affine
box moves in mu every ``box_move_every`` sweeps (a sweep is N vertex moves), with
the acceptance rule and Jacobians of :mod:`forcespace.montecarlo.moves`. The
``"nvt"`` ensemble keeps mu fixed (for the mechanical route of METHODS.md 6.3 B,
which reads the recorded ``du_dmu``). Step widths are tuned towards
``target_acceptance`` during the ``n_tune_sweeps`` first sweeps only (nothing is
recorded then), so that the production chain satisfies detailed balance.

Random numbers come from ``numpy.random.default_rng(seed)`` only: the same
parameters give the same run, bit for bit.
"""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar, Literal

import numpy as np

from forcespace.errors import ParameterError
from forcespace.montecarlo.box import box_area, box_derivative_map, mu_of_area, tiling_box
from forcespace.montecarlo.cells import CellGrid, build_grid, regrow
from forcespace.montecarlo.energy import grid_sums, pair_factor
from forcespace.montecarlo.moves import OVERFLOW, box_move_log_ratio, tuned_step, vertex_moves
from forcespace.params import Params, require_choice, require_positive, require_range
from forcespace.potential.model import EffectivePotential
from forcespace.progress import ProgressCallback, report
from forcespace.results import Provenance, Result

IDEAL_GAS_MU_STAR = mu_of_area(1.0 / 6.5e-4, 15.0)  # 0.3572 (METHODS.md 5.2)


@dataclasses.dataclass(frozen=True)
class MonteCarloParams(Params):
    """Parameters of a vertex-gas Monte Carlo run (METHODS.md 5.3, decisions 10-11)."""

    STAGE = "montecarlo"

    n_vertices: int = 3000  # N_v
    sigma: float = 15.0  # Gamma_yy = -Gamma_xx [force units]
    f_p_star: float = 6.5e-4  # the seed's "pressure" [1/force units^2]
    mu_init: float = 0.3572  # initial (NVT: fixed) box parameter mu
    ensemble: Literal["npt", "nvt"] = "npt"
    n_sweeps: int = 1000  # production sweeps (one sweep = N_v vertex moves)
    n_tune_sweeps: int = 100  # tuning / equilibration sweeps before recording
    box_move_every: int = 10  # a box move every this many sweeps (NPT)
    vertex_step: float = 0.1  # initial Gaussian step per component [force units]
    mu_step: float = 0.005  # initial box-move half-width in mu
    target_acceptance: float = 0.4  # for the step tuning (vertex and box moves)
    mu_min: float = 0.0  # box moves outside (mu_min, mu_max) are rejected
    mu_max: float = 1.0
    pair_counting: Literal["once", "seed_double"] = "once"
    record_every: int = 10  # record mu, A, U, dU/dmu every this many sweeps
    n_saved_frames: int = 10  # configurations saved, evenly spaced over production
    cells_per_cutoff: int = 5  # cell-list resolution (cells per cut-off length)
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
        require_positive("vertex_step", self.vertex_step)
        require_positive("mu_step", self.mu_step)
        require_range(
            "target_acceptance", self.target_acceptance, 0.0, 1.0, lo_open=True, hi_open=True
        )
        require_choice("pair_counting", self.pair_counting, ("once", "seed_double"))
        require_range("record_every", self.record_every, 1, None)
        require_range("n_saved_frames", self.n_saved_frames, 0, None)
        require_range("cells_per_cutoff", self.cells_per_cutoff, 1, 8)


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
    ensembles). Acceptance rates are over production; ``vertex_step`` and ``mu_step``
    are the tuned widths used in production. ``heights`` (n_saved, N, 2) and
    ``lattices`` (n_saved, 2, 2) (columns Gamma_x, Gamma_y) hold saved configurations
    at ``saved_sweeps``; ``final_s`` (N, 2) and ``final_mu`` the last state.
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
    provenance: Provenance = dataclasses.field(default_factory=Provenance)

    def frames(self) -> list[HeightFrame]:
        """The saved configurations as height frames (for the stage-3 g2 code)."""
        return [HeightFrame(h, m) for h, m in zip(self.heights, self.lattices)]


@dataclasses.dataclass
class _State:
    grid: CellGrid
    mu: float
    energy: float


def _sweep(
    state: _State, potential: EffectivePotential, params: MonteCarloParams,
    rng: np.random.Generator, step: float, factor: float,
) -> int:  # fmt: skip
    """N vertex moves (random picks); grows the cells on overflow and resumes."""
    n = params.n_vertices
    picks = rng.integers(0, n, size=n)
    normals = rng.standard_normal((n, 2))
    uniforms = rng.random(n)
    kargs = potential.kernel_args()
    start, accepted = 0, 0
    while True:
        g = state.grid
        n_acc, start, d_e, status = vertex_moves(
            g.t, g.geometry(), g.store(), g.reduced_inv, kargs, picks, normals, uniforms,
            step, factor, start,
        )  # fmt: skip
        accepted += n_acc
        state.energy += d_e
        if status != OVERFLOW:
            break
        state.grid = regrow(g)
    if not math.isfinite(state.energy):
        state.energy = factor * grid_sums(state.grid, potential)[0]
    return accepted


def _box_move(
    state: _State, potential: EffectivePotential, params: MonteCarloParams,
    rng: np.random.Generator, width: float, factor: float,
) -> bool:  # fmt: skip
    mu_new = state.mu + rng.uniform(-width, width)
    log_u = math.log(rng.random() + 1e-300)
    if not params.mu_min < mu_new < params.mu_max:
        return False
    grid_new = build_grid(
        state.grid.s, tiling_box(mu_new, params.sigma), potential.cutoff, params.cells_per_cutoff
    )
    e_new = factor * grid_sums(grid_new, potential)[0]
    a_old, a_new = box_area(state.mu, params.sigma), box_area(mu_new, params.sigma)
    delta = box_move_log_ratio(
        e_new - state.energy, params.n_vertices, params.f_p_star, a_old, a_new, state.mu, mu_new
    )
    if log_u < delta:
        state.grid, state.mu, state.energy = grid_new, mu_new, e_new
        return True
    return False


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
    >>> run.mu.shape, float(run.energy.max())
    ((10,), 0.0)
    """
    params = MonteCarloParams() if params is None else params
    rng = np.random.default_rng(params.seed)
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
    state = _State(grid, params.mu_init, factor * grid_sums(grid, potential)[0])
    npt = params.ensemble == "npt"
    step, width = params.vertex_step, params.mu_step
    total = params.n_tune_sweeps + params.n_sweeps
    n_rec = params.n_sweeps // params.record_every
    rec = {k: np.zeros(n_rec) for k in ("mu", "area", "energy", "du_dmu")}
    rec_sweep = np.zeros(n_rec, dtype=np.int64)
    n_save = min(params.n_saved_frames, params.n_sweeps)
    save_at = set((np.arange(1, n_save + 1) * params.n_sweeps) // max(n_save, 1))
    saved_h, saved_m, saved_sweeps = [], [], []
    acc_v = acc_b = tries_b = 0
    box_window: list[bool] = []
    k_rec = 0
    for sweep in range(1, total + 1):
        tuning = sweep <= params.n_tune_sweeps
        step_max = 0.5 * min(_plane_distances(state.grid))
        accepted = _sweep(state, potential, params, rng, min(step, step_max), factor)
        if tuning:
            step = tuned_step(step, accepted / n, params.target_acceptance, 1e-5, step_max)
        else:
            acc_v += accepted
        if npt and sweep % params.box_move_every == 0:
            ok = _box_move(state, potential, params, rng, width, factor)
            if tuning:
                box_window.append(ok)
                if len(box_window) >= 5:
                    rate = sum(box_window) / len(box_window)
                    width = tuned_step(width, rate, params.target_acceptance, 1e-6, 0.5)
                    box_window.clear()
            else:
                acc_b += ok
                tries_b += 1
        if tuning:
            continue
        prod = sweep - params.n_tune_sweeps
        if prod % params.record_every == 0 and k_rec < n_rec:
            e, w = grid_sums(state.grid, potential, box_derivative_map(state.mu))
            state.energy = factor * e
            rec["mu"][k_rec] = state.mu
            rec["area"][k_rec] = box_area(state.mu, params.sigma)
            rec["energy"][k_rec] = state.energy
            rec["du_dmu"][k_rec] = factor * w
            rec_sweep[k_rec] = prod
            k_rec += 1
            report(progress, prod, params.n_sweeps, f"mu {state.mu:.4f}, U {state.energy:.4g}")
        if prod in save_at:
            saved_h.append(state.grid.heights)
            saved_m.append(tiling_box(state.mu, params.sigma))
            saved_sweeps.append(prod)
    return MonteCarloRun(
        params=params,
        sweep=rec_sweep,
        mu=rec["mu"],
        area=rec["area"],
        energy=rec["energy"],
        du_dmu=rec["du_dmu"],
        vertex_acceptance=acc_v / (n * params.n_sweeps),
        box_acceptance=acc_b / tries_b if tries_b else math.nan,
        vertex_step=float(min(step, 0.5 * min(_plane_distances(state.grid)))),
        mu_step=float(width),
        heights=np.array(saved_h).reshape(len(saved_h), n, 2),
        lattices=np.array(saved_m).reshape(len(saved_m), 2, 2),
        saved_sweeps=np.array(saved_sweeps, dtype=np.int64),
        final_s=state.grid.s,
        final_mu=float(state.mu),
        provenance=Provenance.make("montecarlo", params, seed=params.seed),
    )


def _plane_distances(grid: CellGrid) -> tuple[float, float]:
    r = grid.reduced
    area = float(np.linalg.det(r))
    return area / float(np.hypot(*r[:, 1])), area / float(np.hypot(*r[:, 0]))
