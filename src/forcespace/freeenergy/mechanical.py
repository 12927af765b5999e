"""The mechanical route to mu*: stationarity of F along the box family (METHODS.md 6.3 B).

With F(A) = N f_p* A - N ln A + eps(A) (seed Eq. 6 times N) and, at fixed scaled
coordinates s, d eps/d mu = <dU/dmu>_{NVT, mu}, the minimum dF/dmu = 0 is

    <dU/dmu>_mu = N A'(mu) [1/A(mu) - f_p*],    A' = -2 sigma^2/mu^3,

with dU/dmu = sum_pairs grad V . D h, D = M' M^-1 (recorded by the Monte Carlo as
``du_dmu``). Writing the excess "pressure" along the family as

    p_ex(mu) = <dU/dmu> / (N A'(mu))   (= (1/N) d eps/dA, smooth; 0 for an ideal gas),

the root mu* solves h(mu) = 1/A(mu) - f_p* - p_ex(mu) = 0 with dh/dmu > 0 (a root where
h falls is a maximum of f, not mu*). Fixed-box (NVT) runs at a
few nodes mu_k give p_ex(mu_k) with batch-mean errors; a weighted polynomial fit
(degree <= 2) smooths them, and the root is found by brentq inside the node range.
Its error is the fit's standard error of p_ex at mu* over |h'(mu*)|. A root outside
the node range is not extrapolated: mu* is NaN and the flag of
:func:`mechanical_estimate` says "outside the sampled mu range [lo, hi]";
:func:`bracketing_nodes` centres the nodes on a given mu (e.g. the data's own
tiling-box mu), and :func:`sample_bracketing` adds nodes on the root's side until the
root lies inside. The same fit
gives f_p* for a target mu (calibration, decision 13) and, by thermodynamic
integration (METHODS.md 6.3 C), the free energy per vertex

    f(mu) = f_p* A - ln A + int_{A(mu_0)}^{A(mu)} p_ex dA'   (up to a constant).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import cumulative_trapezoid
from scipy.optimize import brentq

from forcespace.errors import ParameterError
from forcespace.freeenergy.ideal import box_area_array, box_area_derivative_array
from forcespace.freeenergy.parallel import map_tasks
from forcespace.montecarlo.box import box_area
from forcespace.montecarlo.sample import MonteCarloParams, MonteCarloRun, monte_carlo
from forcespace.potential.model import EffectivePotential
from forcespace.progress import ProgressCallback
from forcespace.results import Provenance, Result
from forcespace.stats import block_average

FloatArray = NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class MechanicalSamples(Result):
    """<dU/dmu> at the nodes ``mu`` (m,) from NVT runs of ``n_v`` vertices.

    ``du_dmu`` and ``du_dmu_err`` (m,) [1], ``n_samples`` (m,) recorded samples,
    ``vertex_acceptance`` (m,).
    """

    SCHEMA_VERSION: ClassVar[int] = 1

    mu: FloatArray
    n_v: int
    sigma: float
    du_dmu: FloatArray
    du_dmu_err: FloatArray
    n_samples: NDArray[np.int64]
    vertex_acceptance: FloatArray
    provenance: Provenance = dataclasses.field(default_factory=Provenance)

    @property
    def p_ex(self) -> FloatArray:
        """p_ex = <dU/dmu>/(N A'(mu)) at the nodes."""
        return self.du_dmu / (self.n_v * box_area_derivative_array(self.mu, self.sigma))

    @property
    def p_ex_err(self) -> FloatArray:
        """Standard error of p_ex at the nodes."""
        return self.du_dmu_err / np.abs(self.n_v * box_area_derivative_array(self.mu, self.sigma))


def _nvt_node(
    potential: EffectivePotential, params: MonteCarloParams, n_blocks: int
) -> tuple[float, float, int, float]:
    """One NVT run: (mean dU/dmu, batch-means error, samples, vertex acceptance)."""
    run = monte_carlo(potential, params)
    d = run.du_dmu
    if d.size >= 4:
        mean, err = block_average(d, max(2, min(n_blocks, d.size // 2)))
    else:
        mean, err = float(d.mean()), math.nan
    return mean, err, int(d.size), float(run.vertex_acceptance)


def sample_mechanical(
    potential: EffectivePotential,
    mu_nodes: tuple[float, ...],
    template: MonteCarloParams,
    n_blocks: int = 10,
    progress: ProgressCallback | None = None,
    n_workers: int = 1,
    stream: int = 2,
) -> MechanicalSamples:
    """Independent NVT runs (``template`` with ensemble="nvt", mu_init = node) per node.

    Each node's chain starts from uniform random scaled coordinates with its own
    seed from ``SeedSequence([template.seed, stream])`` (the tuning sweeps equilibrate
    it), so the nodes can run on ``n_workers`` processes with identical results; nodes
    added later (:func:`sample_bracketing`) take other streams.
    """
    seeds = np.random.SeedSequence([template.seed, stream]).generate_state(len(mu_nodes))
    tasks = [
        (potential, template.replace(ensemble="nvt", mu_init=float(m), seed=int(seeds[k]),
                                     n_saved_frames=0), n_blocks)
        for k, m in enumerate(mu_nodes)
    ]  # fmt: skip
    out = map_tasks(_nvt_node, tasks, n_workers, progress, "mechanical route")
    mean, err, count, acc = (np.array(col) for col in zip(*out))
    return MechanicalSamples(
        mu=np.asarray(mu_nodes, dtype=float),
        n_v=template.n_vertices,
        sigma=template.sigma,
        du_dmu=mean.astype(float),
        du_dmu_err=err.astype(float),
        n_samples=count.astype(np.int64),
        vertex_acceptance=acc.astype(float),
    )


@dataclasses.dataclass(frozen=True)
class PexFit:
    """p_ex(mu) = q(x)/A^2 with q a weighted polynomial in x = 1/A(mu), with covariance.

    The virial expansion p_ex = -(N B_2/A^2 + 2 N^2 B_3/A^3 + ...) makes q = p_ex A^2
    a polynomial in the density-like x = 1/A; the fit keeps that structure.
    """

    coef: FloatArray  # highest power first (numpy.polyval order), in x = x_scale/A
    cov: FloatArray
    sigma: float
    x_scale: float
    mu_lo: float
    mu_hi: float

    def _x(self, mu: float | FloatArray) -> FloatArray:
        return self.x_scale / box_area_array(mu, self.sigma)

    def __call__(self, mu: float | FloatArray) -> FloatArray:
        area = box_area_array(mu, self.sigma)
        return np.polyval(self.coef, self.x_scale / area) / area**2

    def epsilon(self, mu: float | FloatArray, n_v: int) -> FloatArray:
        """eps(A) = -N int_A^inf p_ex dA' = -(N/X) Q(X/A), Q' = q, Q(0) = 0 (X = x_scale).

        Integrates from the ideal gas (A -> inf), i.e. extrapolates the virial form
        of q to x = 0 below the smallest node density.
        """
        anti = np.polyint(self.coef)
        return -n_v / self.x_scale * np.polyval(anti, self._x(mu))

    def epsilon_std(self, mu: float, n_v: int) -> float:
        """Standard error of :meth:`epsilon` at ``mu`` (fit covariance only)."""
        x = float(self._x(mu))
        deg = self.coef.size - 1
        v = np.array([x ** (deg - k + 1) / (deg - k + 1) for k in range(deg + 1)])
        return n_v / self.x_scale * math.sqrt(max(float(v @ self.cov @ v), 0.0))

    def std(self, mu: float) -> float:
        """Standard error of the fitted p_ex at ``mu``."""
        area = float(box_area_array(mu, self.sigma))
        v = (self.x_scale / area) ** np.arange(self.coef.size - 1, -1, -1)
        return math.sqrt(max(float(v @ self.cov @ v), 0.0)) / area**2


def fit_p_ex(samples: MechanicalSamples, degree: int = 2) -> PexFit:
    """Weighted least squares of q = p_ex A^2 against x = 1/A, degree min(degree, m - 1).

    Zero errors (an ideal gas: p_ex = 0 exactly) get a tiny floor; the covariance is
    the weighted-fit one, inflated by chi^2/dof when that exceeds 1.
    """
    area = box_area_array(samples.mu, samples.sigma)
    y = samples.p_ex * area**2
    e = samples.p_ex_err * area**2
    deg = int(min(degree, samples.mu.size - 1))
    e = np.maximum(e, 1e-12 * max(float(np.max(np.abs(y))), 1e-12))
    x_scale = float(area.mean())
    vand = np.vander(x_scale / area, deg + 1)
    w = 1.0 / e
    coef, *_ = np.linalg.lstsq(vand * w[:, None], y * w, rcond=None)
    cov = np.linalg.pinv((vand * w[:, None]).T @ (vand * w[:, None]))
    dof = samples.mu.size - (deg + 1)
    if dof > 0:
        chi2 = float(np.sum(((vand @ coef - y) * w) ** 2)) / dof
        cov = cov * max(chi2, 1.0)
    return PexFit(
        coef, cov, samples.sigma, x_scale, float(samples.mu.min()), float(samples.mu.max())
    )


def mechanical_mu_star(
    fit: PexFit, f_p_star: float, sigma: float, extrapolate: float = 0.0
) -> tuple[float, float]:
    """Root of h(mu) = 1/A - f_p* - p_ex(mu) in the node range (widened by ``extrapolate``).

    Returns (mu*, error); (NaN, NaN) if h has no upward zero crossing (no minimum of f)
    there.
    """
    return mechanical_estimate(fit, f_p_star, sigma, extrapolate)[:2]


def mechanical_estimate(
    fit: PexFit, f_p_star: float, sigma: float, extrapolate: float = 0.0
) -> tuple[float, float, str]:
    """(mu*, error, flag) of :func:`mechanical_mu_star`; the flag is "" when mu* is fine.

    Otherwise it says why: "outside the sampled mu range [lo, hi]" (with the side the
    minimum lies on, :func:`_outside_side`) when h has no upward zero crossing over the
    range, "extrapolated ..." when a widened range (``extrapolate`` > 0) found it beyond
    the nodes.
    """
    lo = max(fit.mu_lo - extrapolate, 1e-3)
    hi = min(fit.mu_hi + extrapolate, 0.999)

    def h(m: float) -> float:
        return _h(fit, f_p_star, sigma, m)

    grid, vals = _h_grid(fit, f_p_star, sigma, lo, hi)
    change = _upward_crossings(vals)
    nodes = f"[{fit.mu_lo:.4g}, {fit.mu_hi:.4g}]"
    if change.size == 0:
        side = "below" if _outside_side(vals) < 0 else "above"
        return math.nan, math.nan, f"outside the sampled mu range {nodes} (mu* {side})"
    k = int(change[0])
    root = grid[k] if vals[k] == 0 else float(brentq(h, grid[k], grid[k + 1], xtol=1e-12))
    d = 1e-6
    slope = (h(root + d) - h(root - d)) / (2 * d)
    err = fit.std(root) / abs(slope) if slope != 0 else math.inf
    flag = ""
    if not fit.mu_lo <= root <= fit.mu_hi:
        flag = f"extrapolated outside the sampled mu range {nodes}"
    return float(root), err, flag


def _h(fit: PexFit, f_p_star: float, sigma: float, mu: float) -> float:
    """h(mu) = 1/A(mu) - f_p* - p_ex(mu), whose root is mu* (module docstring)."""
    return 1.0 / box_area(mu, sigma) - f_p_star - float(fit(mu))


def _h_grid(
    fit: PexFit, f_p_star: float, sigma: float, lo: float, hi: float
) -> tuple[FloatArray, FloatArray]:
    """h on the 201 points of [lo, hi] where its zero crossings are looked for."""
    grid = np.linspace(lo, hi, 201)
    return grid, np.array([_h(fit, f_p_star, sigma, m) for m in grid])


def _outside_side(vals: FloatArray) -> int:
    """Where f's minimum lies when h (on increasing mu) has no upward zero crossing:
    -1 below the range if h > 0 at its low edge (h < 0 as mu -> 0, where 1/A -> 0),
    otherwise +1 above it (h < 0 at the high edge, and 1/A -> inf as mu -> 1)."""
    return -1 if vals[0] > 0 else 1


def _upward_crossings(vals: FloatArray) -> NDArray[np.intp]:
    """Indices k where h goes from <= 0 to > 0 (or from < 0 to >= 0) between k and k + 1.

    dF/dA = -N h, and A falls as mu grows, so f has a minimum where h crosses zero
    upwards in mu and a maximum where it crosses downwards; only minima are mu*.
    """
    a, b = vals[:-1], vals[1:]
    return np.flatnonzero(((a <= 0) & (b > 0)) | ((a < 0) & (b >= 0)))


def root_side(fit: PexFit, f_p_star: float, sigma: float) -> int:
    """Where the minimum of f lies against the node range: 0 inside, -1 below, +1 above.

    Upward zero crossings of h (:func:`_upward_crossings`) are looked for on the grid of
    :func:`mechanical_estimate` over [mu_lo, mu_hi]; without one, :func:`_outside_side`.
    """
    vals = _h_grid(fit, f_p_star, sigma, fit.mu_lo, fit.mu_hi)[1]
    return 0 if _upward_crossings(vals).size else _outside_side(vals)


def extension_nodes(
    samples: MechanicalSamples, side: int, step: float, n_add: int = 2
) -> tuple[float, ...]:
    """``n_add`` nodes ``step`` apart beyond the sampled range on ``side`` (-1 below, +1
    above), kept inside (0.05, 0.95) and rounded to 6 decimals.

    >>> s = MechanicalSamples(np.array([0.3, 0.35, 0.4]), 10, 15.0, *[np.zeros(3)] * 4)
    >>> extension_nodes(s, -1, 0.05), extension_nodes(s, +1, 0.1, 1)
    ((0.25, 0.2), (0.5,))
    """
    edge = float(np.min(samples.mu) if side < 0 else np.max(samples.mu))
    new = np.round(edge + side * step * np.arange(1, n_add + 1), 6)
    return tuple(float(m) for m in new if 0.05 < m < 0.95)


def sample_bracketing(
    potential: EffectivePotential,
    mu_nodes: tuple[float, ...],
    template: MonteCarloParams,
    f_p_star: float,
    degree: int = 2,
    max_rounds: int = 3,
    n_blocks: int = 10,
    progress: ProgressCallback | None = None,
    n_workers: int = 1,
) -> MechanicalSamples:
    """:func:`sample_mechanical` on ``mu_nodes``, then nodes added until the root is inside.

    The nodes must bracket the minimum they look for (issue 13): while the root of h at
    ``f_p_star`` lies outside the sampled range (:func:`root_side` of the degree-
    ``degree`` fit), two nodes are added beyond the edge on its side
    (:func:`extension_nodes`), 2^k node spacings apart in round k (so three rounds reach
    14 spacings beyond the edge), at most ``max_rounds`` times (0: the nodes as given).
    Round k's chains take seed stream 100 + k, so the first nodes' results do not change.
    """
    samples = sample_mechanical(potential, mu_nodes, template, n_blocks, progress, n_workers)
    spacing = float(np.median(np.diff(np.sort(samples.mu))))
    for k in range(max_rounds):
        side = root_side(fit_p_ex(samples, degree), f_p_star, template.sigma)
        new = extension_nodes(samples, side, spacing * 2**k) if side else ()
        if not new:
            break
        more = sample_mechanical(
            potential, new, template, n_blocks, progress, n_workers, stream=100 + k
        )
        samples = _merged(samples, more)
    return samples


def _merged(a: MechanicalSamples, b: MechanicalSamples) -> MechanicalSamples:
    """The nodes of ``a`` and ``b`` together, in increasing mu."""
    order = np.argsort(np.concatenate([a.mu, b.mu]), kind="stable")

    def join(name: str) -> np.ndarray:
        return np.concatenate([getattr(a, name), getattr(b, name)])[order]

    return dataclasses.replace(
        a, **{n: join(n) for n in ("mu", "du_dmu", "du_dmu_err", "n_samples", "vertex_acceptance")}
    )


def bracketing_nodes(mu_centre: float, half_width: float, n: int) -> tuple[float, ...]:
    """``n`` increasing nodes spanning mu_centre +- half_width, inside (0.05, 0.95).

    The span is centred on ``mu_centre`` (e.g. the data's own tiling-box mu, near
    which the root of the mechanical route lies) and cut at the bounds (so it is
    asymmetric there); nodes are rounded to 6 decimals.

    >>> bracketing_nodes(0.36, 0.06, 5)
    (0.3, 0.33, 0.36, 0.39, 0.42)
    >>> bracketing_nodes(0.08, 0.1, 3)
    (0.050001, 0.115, 0.18)
    """
    if n < 2:
        raise ParameterError(f"n={n} must be >= 2")
    if not half_width > 0:
        raise ParameterError(f"half_width={half_width} must be > 0")
    if not 0.05 < mu_centre < 0.95:
        raise ParameterError(f"mu_centre={mu_centre} must lie in (0.05, 0.95)")
    lo = max(mu_centre - half_width, 0.050001)
    hi = min(mu_centre + half_width, 0.949999)
    nodes = np.round(np.linspace(lo, hi, n), 6)
    if np.any(np.diff(nodes) <= 0):
        raise ParameterError(f"{n} nodes in [{lo}, {hi}] are not distinct at 6 decimals")
    return tuple(float(x) for x in nodes)


def box_f_p_star(
    du_dmu: float, du_dmu_err: float, n_v: int, mu: float, sigma: float
) -> tuple[float, float]:
    """(f_p*, error) making the box mu the minimum of f, from <dU/dmu> sampled there.

    f_p* = 1/A(mu) - p_ex(mu), p_ex = <dU/dmu>/(N A'(mu)) (the stationarity of this
    module's docstring at one node): the vertex gas's pressure per vertex, beta P/N_v.

    >>> box_f_p_star(0.0, 0.0, 100, 0.5, 15.0)[0] == 1.0 / box_area(0.5, 15.0)
    True
    """
    a_prime = float(box_area_derivative_array(mu, sigma))
    return (
        1.0 / box_area(mu, sigma) - du_dmu / (n_v * a_prime),
        abs(du_dmu_err / (n_v * a_prime)),
    )


def implied_f_p_star(run: MonteCarloRun) -> tuple[float, float]:
    """(f_p*, error) that makes an NVT run's box the minimum of f (METHODS.md 6.3 B).

    F(A) = N f A - N ln A + eps(A) is stationary at A = A(mu) when
    f = 1/A - <dU/dmu>/(N A'(mu)): the vertex gas's pressure per vertex, beta P/N_v
    (:func:`box_f_p_star` at the run's box, <dU/dmu> by block averages over 10 blocks).
    """

    p = run.params
    d = np.asarray(run.du_dmu, dtype=float)
    mean, err = block_average(d, 10) if d.size >= 20 else (float(d.mean()), math.nan)
    return box_f_p_star(mean, err, p.n_vertices, p.mu_init, p.sigma)


def centred_nodes(nodes: Sequence[float], mu_data: float) -> tuple[float, ...]:
    """The mechanical route's nodes moved to bracket the point's own tiling-box mu.

    ``nodes`` (e.g. the table's ``mechanical_mu``) give how many nodes and their span;
    they are centred on ``mu_data`` (where the root lies when the theory is right; a
    root outside the span is reported as such, never extrapolated).

    >>> centred_nodes((0.25, 0.35, 0.45), 0.5)
    (0.4, 0.5, 0.6)
    """
    half = 0.5 * (max(nodes) - min(nodes))
    return bracketing_nodes(mu_data, half, len(nodes))


def mechanical_f_p_star(fit: PexFit, mu_target: float, sigma: float) -> tuple[float, float]:
    """f_p* = 1/A(mu_t) - p_ex(mu_t) making mu_t the minimum, with its error."""
    return 1.0 / box_area(mu_target, sigma) - float(fit(mu_target)), fit.std(mu_target)


def mechanical_free_energy(
    fit: PexFit, mu: FloatArray, f_p_star: float, sigma: float
) -> FloatArray:
    """f(mu) per vertex by TI of p_ex over A (NaN outside the node range); min set to 0."""
    mu = np.asarray(mu, dtype=float)
    inside = (mu >= fit.mu_lo - 1e-12) & (mu <= fit.mu_hi + 1e-12)
    out = np.full(mu.shape, np.nan)
    if inside.sum() < 2:
        return out
    fine = np.linspace(fit.mu_lo, fit.mu_hi, 2001)
    area = box_area_array(fine, sigma)
    eps = cumulative_trapezoid(fit(fine), area, initial=0.0)
    f_fine = f_p_star * area - np.log(area) + eps
    out[inside] = np.interp(mu[inside], fine, f_fine)
    return out - np.nanmin(out)
