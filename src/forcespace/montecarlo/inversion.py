"""The pair potential that reproduces the measured g2: inverse Monte Carlo (METHODS.md 11).

Why: V2 = -ln(g2/g2bar) is a potential of mean force, the pair potential only at zero
density (METHODS.md 11.1). At the density of the tiling vertices the Monte Carlo of V2
does not give g2 back. By Henderson's theorem (Phys. Lett. A 49, 197 (1974)) the pair
potential that does, at the data's density and box, is unique up to a constant; this
module finds it by iteration.

The potential family. A starting table V0 on the g2 bins (``start``: the potential of
mean force -ln g2, the paper's V2, or zero, the ideal gas), with the seed's hard core and
Fermi cut-off F_c, is corrected by a smooth sum of basis functions,

    V_lambda(h) = V0(h) + F_c(|h|) sum_b lambda_b phi_b(h),
    phi_b(h) = Lambda((r - r_k)/dr) Lambda((theta - theta_j)/dtheta),   b = (k, j),

with the hat function Lambda(x) = max(0, 1 - |x|), radial nodes r_k = r_min, r_min + dr,
..., r_max, and angular nodes theta_j = j dtheta, dtheta = pi/n_theta, taken modulo pi
(so V(h) = V(-h), as it must for a pair potential). The energy is linear in lambda,
U = U0 + sum_b lambda_b T_b with the conjugate observables T_b = sum_{i<j} F_c phi_b(h_ij)
(every periodic image), which are read off each sampled frame's fine pair histogram.

The updates (at fixed N_v and box, the NVT ensemble of the data's tiling box):

* ``"imc"``, inverse Monte Carlo (Lyubartsev & Laaksonen, Phys. Rev. E 52, 3730 (1995)),
  the Newton step of the relative entropy (Shell, J. Chem. Phys. 129, 144108 (2008)):
  d<T_a>/d lambda_b = -C_ab with C = Cov(T) (kT = 1), so

      Delta lambda = C^-1 (<T> - T*),

  where T*_b = (N(N-1)/(2A)) int g2_data(h) F_c phi_b(h) d^2h is the target. C is the
  frames' sample covariance shrunk towards its diagonal by the Schaefer-Strimmer
  estimator (Stat. Appl. Genet. Mol. Biol. 4, 32 (2005)), so it is well conditioned
  with fewer frames than basis functions.
* ``"ibi"``, iterative Boltzmann inversion (Reith, Puetz, Mueller-Plathe, J. Comput.
  Chem. 24, 1624 (2003)) in the same basis: Delta lambda_b = alpha ln(<T_b>/T*_b), the
  diagonal (ideal-gas) approximation of C.

Every step is capped at ``max_step`` (the largest |Delta lambda|, a trust region); with
``backtrack``, a step that raises the chi2, or whose chain did not converge, is taken
back and halved, and the chain goes on from the configuration of the last accepted
sample. Why the start and the trust region
matter on tiling data (docs/theory.md): the target g2 has a clustering peak of height
30-170 and 6-12 excess neighbours within |h| < 3, and potentials near it sit at a
collapse of the vertex gas; any attractive start (the PMF, even 0.1 times it) collapses
at once and a collapsed chain does not dissolve when the potential is weakened, while
small Newton steps from the ideal gas approach the target from the fluid side.

Each iteration is judged by the chi2 of the sampled g2
against the data's on the comparison bins (:func:`~forcespace.montecarlo.compare.g2_chi2`,
errors of both: the data's frame-to-frame standard errors, the Monte Carlo's block
bootstrap), and the iteration stops as soon as chi2/dof <= ``chi2_target``, not after a
fixed count. The best potential seen is returned.

The matched range is r_min <= |h| <= r_max (default 0.1-5: the data's g2 is 1 within
its errors beyond |h| ~ 3, and the clustering peak, which holds most of the structure,
lies inside 0.5). Inside r_min the potential is the start's with the core ``core``: the
paper's V_HC (h_HC = 0.02) or a hard disk of diameter r_min.

The defaults are the protocol measured on the demo's data (docs/theory.md, section 3):
the ideal-gas start, steps of at most 0.3 kT, backtracking, 0.2-wide radial hats. The
paper-literal inversion does not exist (the paper uses the bare V2: ``n_iterations = 0``);
``start = "pmf"``, ``backtrack = False``, ``max_step = 1`` is the textbook IMC, which
the planted-potential tests use.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from scipy import sparse

from forcespace.errors import ParameterError
from forcespace.montecarlo.box import box_area
from forcespace.montecarlo.compare import comparison_bins, sampled_g2_chi2
from forcespace.montecarlo.sample import MonteCarloParams, MonteCarloRun, monte_carlo
from forcespace.montecarlo.updates import ibi_step, newton_step
from forcespace.montecarlo.updates import shrunk_covariance as shrunk_covariance
from forcespace.params import Params, require_choice, require_positive, require_range
from forcespace.potential.invert import PotentialParams, potential_from_v2
from forcespace.potential.model import EffectivePotential, fermi_cutoff
from forcespace.progress import ProgressCallback, report
from forcespace.results import Provenance, Result

if TYPE_CHECKING:
    from forcespace.correlation.histogram import HeightFrameLike

METHODS = ("imc", "ibi")
STARTS = ("pmf", "bare", "ideal")
WORSE = 1.05  # a chi2 this much above the last accepted one takes the step back


@dataclasses.dataclass(frozen=True)
class RefineParams(Params):
    """How the bare potential is inverted into one that reproduces g2 (stage ``refine``).

    ``n_iterations = 0`` is the paper's literal choice: the bare V2 = -ln(g2/g2bar)
    goes through unchanged. Otherwise at most ``n_iterations`` updates by ``method``
    (module docstring), each sampled by ``n_sweeps`` NVT sweeps at the data's own box
    (N_v, sigma_box and the mean tiling area of the point), stopping once the chi2 per
    comparison bin is at most ``chi2_target``.
    """

    STAGE: ClassVar[str] = "refine"

    n_iterations: int = 16  # most updates; 0 = the bare potential (the paper's)
    method: str = "imc"  # "imc" (Newton, inverse Monte Carlo) or "ibi"
    chi2_target: float = 1.5  # stop when chi2/dof of g2 is at most this
    alpha: float = 0.3  # IBI damping
    r_min: float = 0.1  # matched range of |h| [force_scale]
    r_max: float = 5.0
    basis_dr: float = 0.2  # radial node spacing of the correction [force_scale]
    basis_n_theta: int = 8  # angular nodes on [0, pi)
    rebin: int = 2  # comparison bins: the g2 bins merged rebin x rebin
    min_counts: int = 20  # data pairs a comparison bin needs
    max_step: float = 0.3  # largest |Delta lambda| of one update [kT]
    backtrack: bool = True  # take back (halved) a step that raised chi2 or broke the chain
    start: str = "ideal"  # first guess: "pmf" (-ln g2), "bare" (the paper's V2), "ideal" (V = 0)
    core: str = "paper"  # inside r_min: "hard_disk" (diameter r_min) or "paper" (V2 + V_HC)
    jump_fraction: float = 0.5  # jump moves per vertex and sweep (see MonteCarloParams)
    n_sweeps: int = 400  # production sweeps per iteration
    n_tune_sweeps: int = 100  # tuning/equilibration sweeps per iteration
    n_saved_frames: int = 200  # frames per iteration for <T>, Cov(T) and the MC g2
    record_every: int = 5
    n_blocks: int = 10  # blocks of the Monte Carlo's bootstrap error
    seed: int = 0

    def validate(self) -> None:
        require_range("n_iterations", self.n_iterations, 0, None)
        require_choice("method", self.method, METHODS)
        require_positive("chi2_target", self.chi2_target)
        require_range("alpha", self.alpha, 0.0, 1.0, lo_open=True)
        require_range("r_min", self.r_min, 0.0, None)
        require_range("r_max", self.r_max, self.r_min, None, lo_open=True)
        require_positive("basis_dr", self.basis_dr)
        require_range("basis_n_theta", self.basis_n_theta, 1, None)
        require_range("rebin", self.rebin, 1, None)
        require_range("min_counts", self.min_counts, 0, None)
        require_positive("max_step", self.max_step)
        require_choice("core", self.core, ("hard_disk", "paper"))
        require_choice("start", self.start, STARTS)
        require_range("jump_fraction", self.jump_fraction, 0.0, 10.0)
        require_range("n_sweeps", self.n_sweeps, 1, None)
        require_range("n_tune_sweeps", self.n_tune_sweeps, 0, None)
        require_range("n_saved_frames", self.n_saved_frames, 4, None)
        require_range("record_every", self.record_every, 1, None)
        require_range("n_blocks", self.n_blocks, 2, None)


@dataclasses.dataclass(frozen=True)
class InversionHistory(Result):
    """Convergence of the inversion, one entry per sampled potential (iteration 0: bare).

    ``chi2`` (n,) chi2 per comparison bin of the sampled g2 against the data's, over
    ``n_bins`` bins; ``transposed_chi2`` and ``mirrored_chi2`` against the data with
    h_x <-> h_y swapped and with h_y -> -h_y; ``step`` (n,) the largest |Delta lambda|
    applied after that sample (0 for the last); ``du_dmu``/``du_dmu_err`` (n,) the
    sampled <dU/dmu> at the data's box (METHODS.md 6.3 B); ``best`` the index of the
    potential returned (the lowest chi2 among the samples whose chain converged, if any
    did); ``converged`` whether its chain converged and its chi2 met ``chi2_target``.
    ``chain_converged`` (n,) each sample's :attr:`MonteCarloRun.converged` (energy n_eff
    and drift), ``energy_drift`` (n,) its drift z-score: a collapsing chain can pass
    through a g2 like the data's without being at equilibrium (docs/theory.md).
    ``coefficients`` (n, n_basis) the lambda of each sampled potential
    (:func:`iteration_potential` rebuilds it).
    ``g_data``, ``g_sampled``, ``g_sampled_err`` (n_bins,) are the comparison of the best
    potential.
    """

    SCHEMA_VERSION: ClassVar[int] = 2

    method: str
    chi2: np.ndarray
    transposed_chi2: np.ndarray
    mirrored_chi2: np.ndarray
    step: np.ndarray
    du_dmu: np.ndarray
    du_dmu_err: np.ndarray
    vertex_acceptance: np.ndarray
    n_bins: int
    n_basis: int
    chi2_target: float
    best: int
    converged: bool
    n_v: int
    sigma: float
    mu: float  # the data's box parameter the inversion ran at
    g_data: np.ndarray
    g_data_err: np.ndarray
    g_sampled: np.ndarray
    g_sampled_err: np.ndarray
    chain_converged: np.ndarray
    energy_drift: np.ndarray
    coefficients: np.ndarray
    provenance: Provenance = dataclasses.field(default_factory=Provenance)

    @property
    def f_p_star_implied(self) -> tuple[float, float]:
        """(f_p*, error) for which the data's own box is the minimum of f (METHODS.md 6.3 B).

        Stationarity of F(A) = N f A - N ln A + eps(A) at A_d = A(mu_d):
        f = 1/A_d - <dU/dmu>/(N A'(mu_d)), from the best potential's sample. It is the
        vertex gas's pressure per vertex, beta P / N_v, at the data's density.
        """
        from forcespace.freeenergy.mechanical import box_f_p_star

        k = self.best
        du, err = float(self.du_dmu[k]), float(self.du_dmu_err[k])
        return box_f_p_star(du, err, self.n_v, self.mu, self.sigma)


@dataclasses.dataclass(frozen=True)
class PolarBasis:
    """The correction's basis on the fine g2 bins (module docstring).

    ``values`` (n_basis, nx*nx) sparse: F_c phi_b at every fine bin centre (the
    observables' weights); ``shape`` (n_basis, nx*nx) sparse: phi_b alone (what is
    added to V2, which :func:`~forcespace.potential.invert.potential_from_v2` then
    multiplies by F_c).
    """

    values: sparse.csr_matrix
    shape: sparse.csr_matrix
    n_basis: int


def polar_basis(
    x_edges: np.ndarray, params: RefineParams, h_co: float, steepness: float
) -> PolarBasis:
    """The hats phi_(k, j) of the module docstring evaluated at the bin centres."""
    xe = np.asarray(x_edges, dtype=float)
    c = 0.5 * (xe[1:] + xe[:-1])
    hx, hy = np.meshgrid(c, c, indexing="ij")
    r = np.hypot(hx, hy).ravel()
    theta = np.mod(np.arctan2(hy, hx).ravel(), np.pi)
    n_r = math.floor((params.r_max - params.r_min) / params.basis_dr + 1e-9) + 1
    nodes_r = params.r_min + params.basis_dr * np.arange(n_r)
    n_t = params.basis_n_theta
    d_theta = np.pi / n_t
    rows, cols, vals = [], [], []
    fine = np.arange(r.size)
    for k, rk in enumerate(nodes_r):
        wr = np.maximum(0.0, 1.0 - np.abs(r - rk) / params.basis_dr)
        for j in range(n_t):
            d = np.abs(np.mod(theta - j * d_theta + 0.5 * np.pi, np.pi) - 0.5 * np.pi)
            w = wr * np.maximum(0.0, 1.0 - d / d_theta)
            hit = w > 0
            rows.append(np.full(int(hit.sum()), k * n_t + j))
            cols.append(fine[hit])
            vals.append(w[hit])
    n_basis = n_r * n_t
    shape = sparse.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
        shape=(n_basis, r.size),
    )
    values = shape.multiply(fermi_cutoff(r, h_co, steepness)[None, :]).tocsr()
    return PolarBasis(values=values, shape=shape, n_basis=n_basis)


def data_configuration(frames: Iterable[HeightFrameLike], n_v: int, seed: int = 0) -> np.ndarray:
    """Fractional coordinates (n_v, 2) of the data's own vertices, to start a chain.

    Takes the frame whose N_v is closest to ``n_v`` (frames: objects with ``heights``
    (N, 2) and ``lattice`` (2, 2), columns = periods), maps it to s = lattice^-1 h
    (mod 1), and drops or adds (uniformly random) vertices to reach ``n_v``. Mapped
    affinely into the Monte Carlo's box M(mu) it keeps the data's topology and
    density, not its exact shape (the data's box has N1 != 0).
    """
    frames = list(frames)
    if not frames:
        raise ParameterError("data_configuration needs at least one frame")
    pick = min(frames, key=lambda f: abs(np.asarray(f.heights).shape[0] - n_v))
    lattice = np.asarray(pick.lattice, dtype=float)
    s = np.linalg.solve(lattice, np.asarray(pick.heights, dtype=float).T).T
    s = s - np.floor(s)
    rng = np.random.default_rng(seed)
    if s.shape[0] >= n_v:
        return np.ascontiguousarray(s[rng.permutation(s.shape[0])[:n_v]])
    return np.vstack([s, rng.random((n_v - s.shape[0], 2))])


def pmf_start(potential: EffectivePotential, target: Any, r_min: float) -> np.ndarray:
    """The inversion's first guess on the g2 bins: the full potential of mean force.

    V2 = -ln(g2/g2bar) keeps only the anisotropy of -ln g2; the radial part
    R(r) = -ln g2bar(r) (the annular mean of -ln g2 - V2) is added back, held at its
    value at r_min inside r_min, so that the start is -ln g2 on the matched range (the
    standard start of IBI and IMC, METHODS.md 11.2) and the paper's V2 plus a constant
    inside it. Bins without data keep V2.
    """
    from forcespace.potential.invert import annulus_index

    xe = np.asarray(potential.x_edges, dtype=float)
    width = float(xe[1] - xe[0])
    g = np.asarray(target.g2, dtype=float)
    g = 0.5 * (g + g[::-1, ::-1])
    v2 = np.asarray(potential.v2, dtype=float)
    with np.errstate(divide="ignore"):
        radial_bins = np.where(g > 0, -np.log(np.where(g > 0, g, 1.0)) - v2, np.nan)
    index = annulus_index(xe, xe, width)
    ok = np.isfinite(radial_bins)
    sums = np.bincount(index.ravel(), weights=np.where(ok, radial_bins, 0.0).ravel())
    n = np.bincount(index.ravel(), weights=ok.ravel().astype(float))
    radial = np.where(n > 0, sums / np.maximum(n, 1.0), 0.0)
    ring = math.floor(r_min / width)
    radial[: ring + 1] = radial[min(ring, radial.size - 1)]
    return v2 + radial[index]


def potential_params_of(potential: EffectivePotential) -> PotentialParams:
    """The PotentialParams a potential was made with (the defaults if it holds none)."""
    found = potential.params
    return found if isinstance(found, PotentialParams) else PotentialParams()


def _basis(potential: EffectivePotential, params: RefineParams) -> PolarBasis:
    pot_params = potential_params_of(potential)
    return polar_basis(potential.x_edges, params, pot_params.h_co, pot_params.fermi_steepness)


def starting_table(potential: EffectivePotential, target: Any, params: RefineParams) -> np.ndarray:
    """V0 on the g2 bins for ``params.start``: -ln g2, the paper's V2, or zero."""
    if params.start == "pmf":
        return pmf_start(potential, target, params.r_min)
    if params.start == "bare":
        return np.asarray(potential.v2, dtype=float).copy()
    return np.zeros_like(potential.v2, dtype=float)


def _start(
    potential: EffectivePotential, target: Any, params: RefineParams, table: np.ndarray | None
) -> np.ndarray:
    if table is None:
        return starting_table(potential, target, params)
    table = np.asarray(table, dtype=float)
    if table.shape != np.shape(potential.v2):
        raise ParameterError(
            f"start_table has shape {table.shape}; the g2 bins are {np.shape(potential.v2)}"
        )
    return table.copy()


def _tabulate(
    potential: EffectivePotential, target: Any, params: RefineParams, v2: np.ndarray
) -> EffectivePotential:
    """The inversion's table ``v2`` as a potential (F_c, core and kind of ``params``)."""
    return potential_from_v2(
        potential.x_edges, potential.y_edges, v2, potential_params_of(potential),
        kind=params.method, target_g2=np.asarray(target.g2, dtype=float),
        provenance=Provenance.make("refine", params),
        disk_diameter=params.r_min if params.core == "hard_disk" else 0.0,
    )  # fmt: skip


def iteration_potential(
    potential: EffectivePotential,
    target: Any,
    params: RefineParams,
    history: InversionHistory,
    k: int,
    start_table: np.ndarray | None = None,
) -> EffectivePotential:
    """The potential the inversion sampled at step ``k`` (the same inputs as it had)."""
    if not 0 <= k < history.coefficients.shape[0]:
        raise ParameterError(f"iteration {k} outside 0..{history.coefficients.shape[0] - 1}")
    basis = _basis(potential, params)
    start = _start(potential, target, params, start_table)
    lam = np.asarray(history.coefficients[k], dtype=float)
    return _tabulate(potential, target, params, start + (basis.shape.T @ lam).reshape(start.shape))


@dataclasses.dataclass(frozen=True)
class _Sample:
    frames_t: np.ndarray  # (F, n_basis) conjugate observables per frame
    chi2: Any  # G2Chi2
    du_dmu: float
    du_dmu_err: float
    acceptance: float
    final_s: np.ndarray
    chain_converged: bool  # the chain's energy reached n_eff and did not drift
    energy_drift: float


def _sample(
    potential: EffectivePotential,
    mc: MonteCarloParams,
    target: Any,
    bins: Any,
    basis: PolarBasis,
    params: RefineParams,
    initial_s: np.ndarray | None,
    seed: int,
) -> _Sample:
    """One NVT run; its frames' observables T, its g2 chi2 and its <dU/dmu>."""
    from forcespace.stats import block_average

    run: MonteCarloRun = monte_carlo(potential, mc.replace(seed=seed), initial_s=initial_s)
    chi2, counts = sampled_g2_chi2(run, target, bins, params.n_blocks, seed)
    frames_t = 0.5 * (basis.values @ counts.reshape(counts.shape[0], -1).T).T
    d = np.asarray(run.du_dmu, dtype=float)
    if d.size >= 2 * params.n_blocks:
        du, du_err = block_average(d, params.n_blocks)
    else:
        du, du_err = float(d.mean()), math.nan
    return _Sample(
        frames_t, chi2, du, du_err, float(run.vertex_acceptance), run.final_s,
        bool(run.converged), float(run.energy_drift),
    )  # fmt: skip


def invert_potential(
    potential: EffectivePotential,
    target: Any,
    mc_params: MonteCarloParams,
    params: RefineParams | None = None,
    progress: ProgressCallback | None = None,
    initial_s: np.ndarray | None = None,
    start_table: np.ndarray | None = None,
) -> tuple[EffectivePotential, InversionHistory]:
    """Invert ``target`` (a PairCorrelation) starting from ``potential`` (kind "data").

    ``mc_params`` fixes N_v, sigma and the box (``mu_init``) of the NVT runs, which
    should be the data's own; its sweep counts are replaced by ``params``'. Each
    iteration continues the previous chain (``initial_s`` starts the first). Returns the
    potential with the lowest chi2 and the history. ``start_table`` (V0 on the g2 bins)
    replaces ``params.start`` for experiments with other first guesses
    (``scripts/inversion_paths.py``); the refine stage always uses ``params.start``.
    """
    params = RefineParams() if params is None else params
    if potential.v2.size == 0:
        raise ParameterError("the inversion needs a potential made from g2 (kind 'data')")
    mc = _inversion_mc(mc_params, params)
    bins = comparison_bins(target, params.rebin, params.r_min, params.r_max, params.min_counts)
    basis = _basis(potential, params)
    target_t = _target_observables(potential, target, basis, mc)
    start = _start(potential, target, params, start_table)
    v2 = start.copy()

    def tabulated(v2: np.ndarray) -> EffectivePotential:
        return _tabulate(potential, target, params, v2)

    current = tabulated(v2)
    lam = np.zeros(basis.n_basis)
    coefficients: list[np.ndarray] = []
    s = initial_s
    samples: list[_Sample] = []
    steps: list[float] = []
    accepted_lam, accepted_chi2, accepted_s, last_step = lam.copy(), math.inf, s, None
    best, best_chi2, best_k, best_trusted = current, math.inf, 0, False
    seeds = np.random.SeedSequence([mc_params.seed, 7]).generate_state(params.n_iterations + 1)
    for k in range(params.n_iterations + 1):
        sample = _sample(current, mc, target, bins, basis, params, s, int(seeds[k]))
        samples.append(sample)
        coefficients.append(lam.copy())
        s = sample.final_s
        chi2 = sample.chi2.chi2_per_dof
        report(progress, k, params.n_iterations, f"{params.method} chi2/dof {chi2:.3g}")
        # a chain that did not equilibrate (a collapse under way) is no answer, however
        # close its time average came to the data: it can be neither best nor the end
        trusted = sample.chain_converged
        if (trusted, -chi2) > (best_trusted, -best_chi2):
            best, best_chi2, best_k, best_trusted = current, chi2, k, trusted
        if (trusted and chi2 <= params.chi2_target) or k == params.n_iterations:
            steps.append(0.0)
            break
        worse = chi2 > WORSE * accepted_chi2 or not trusted
        if params.backtrack and worse and last_step is not None:
            # the last step made it worse or its chain did not equilibrate: take it
            # back, halved, and go on from the accepted sample's configuration (a
            # collapsed one need not dissolve when the potential is weakened)
            last_step = 0.5 * last_step
            delta = last_step
            lam = accepted_lam.copy()
            s = accepted_s
        else:
            accepted_lam, accepted_chi2, accepted_s = lam.copy(), chi2, sample.final_s
            delta = _step(sample, target_t, params)
            last_step = delta
        steps.append(float(np.max(np.abs(delta))) if delta.size else 0.0)
        lam = lam + delta
        current = tabulated(start + (basis.shape.T @ lam).reshape(start.shape))
    converged = bool(best_trusted and best_chi2 <= params.chi2_target)
    history = _history(samples, steps, coefficients, basis, mc, params, best_k, converged)
    return best, history


def _inversion_mc(mc_params: MonteCarloParams, params: RefineParams) -> MonteCarloParams:
    """The inversion's NVT runs: ``mc_params`` (N_v, sigma, box) with ``params``' sweeps."""
    return mc_params.replace(
        ensemble="nvt", n_sweeps=params.n_sweeps, n_tune_sweeps=params.n_tune_sweeps,
        record_every=params.record_every,
        n_saved_frames=min(params.n_saved_frames, params.n_sweeps),
        jump_fraction=params.jump_fraction,
    )  # fmt: skip


def _target_observables(
    potential: EffectivePotential, target: Any, basis: PolarBasis, mc: MonteCarloParams
) -> np.ndarray:
    """T*_b: the data's g2 as pair counts per bin (N_v (N_v - 1)/A per cell), in the basis."""
    n = mc.n_vertices
    area = box_area(mc.mu_init, mc.sigma)
    cell = float(potential.x_edges[1] - potential.x_edges[0]) ** 2
    g_target = np.asarray(target.g2, dtype=float)
    return 0.5 * basis.values @ (g_target.ravel() * n * (n - 1) / area * cell)


def _step(sample: _Sample, target_t: np.ndarray, params: RefineParams) -> np.ndarray:
    """The method's step (IMC Newton or IBI), scaled down to at most ``params.max_step``."""
    if params.method == "imc":
        delta = newton_step(sample.frames_t, target_t)
    else:
        delta = ibi_step(sample.frames_t, target_t, params.alpha)
    largest = float(np.max(np.abs(delta))) if delta.size else 0.0
    if largest > params.max_step:
        delta = delta * (params.max_step / largest)
    return delta


def _history(
    samples: list[_Sample],
    steps: list[float],
    coefficients: list[np.ndarray],
    basis: PolarBasis,
    mc: MonteCarloParams,
    params: RefineParams,
    best_k: int,
    converged: bool,
) -> InversionHistory:
    """The :class:`InversionHistory` of the iterations' samples (g2 of sample ``best_k``)."""
    chosen = samples[best_k].chi2
    return InversionHistory(
        method=params.method,
        chi2=np.array([x.chi2.chi2_per_dof for x in samples]),
        transposed_chi2=np.array([x.chi2.transposed for x in samples]),
        mirrored_chi2=np.array([x.chi2.mirrored for x in samples]),
        step=np.array(steps),
        du_dmu=np.array([x.du_dmu for x in samples]),
        du_dmu_err=np.array([x.du_dmu_err for x in samples]),
        vertex_acceptance=np.array([x.acceptance for x in samples]),
        n_bins=int(chosen.n_bins),
        n_basis=int(basis.n_basis),
        chi2_target=float(params.chi2_target),
        best=int(best_k),
        converged=converged,
        chain_converged=np.array([x.chain_converged for x in samples]),
        energy_drift=np.array([x.energy_drift for x in samples]),
        coefficients=np.array(coefficients),
        n_v=int(mc.n_vertices),
        sigma=float(mc.sigma),
        mu=float(mc.mu_init),
        g_data=chosen.g_data,
        g_data_err=chosen.g_data_err,
        g_sampled=chosen.g_sampled,
        g_sampled_err=chosen.g_sampled_err,
        provenance=Provenance.make("refine", params, seed=mc.seed),
    )
