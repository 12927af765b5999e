"""Stage 3: the pair correlation g2(h) of tiling vertices in force space.

Seed Eq. 4, with METHODS.md 00 decision 8:

    g2(h) = < A / (N_v (N_v - 1)) sum_i sum_{j != i} delta(h - (h_j - h_i)) >_frames,

over ordered pairs and every periodic image through each frame's true height
lattice (:mod:`forcespace.correlation.histogram`), normalised per frame with that
frame's A and N_v and then averaged (:mod:`forcespace.correlation.normalize`).
Integer counts are kept, so partial results over disjoint frame sets merge
exactly (:func:`merge`).

Besides the 2D map on the square window |h_x|, |h_y| <= h_max, the result holds the
radial g2(|h|) on its own fine bins near 0, the SI clustering fit
(:mod:`forcespace.correlation.clustering`) and the lobe angles
(:mod:`forcespace.correlation.lobes`).

>>> import numpy as np
>>> from types import SimpleNamespace
>>> rng = np.random.default_rng(1)
>>> frames = [SimpleNamespace(heights=rng.random((200, 2)) * 20.0, lattice=20.0 * np.eye(2))
...           for _ in range(4)]
>>> params = CorrelationParams(h_max=3.0, radial_max=3.0, lobe_r_max=3.0, n_bootstrap=0)
>>> corr = pair_correlation(frames, params, n_threads=1)
>>> corr.counts.shape, corr.n_frames, round(float(corr.g2.mean()), 1)
((60, 60), 4, 1.0)
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Sized

import numpy as np

from forcespace.correlation.clustering import ClusteringFit, fit_clustering
from forcespace.correlation.histogram import Binning, HeightFrameLike, count_frame, frame_arrays
from forcespace.correlation.lobes import LobeAngles, lobe_angles
from forcespace.correlation.normalize import frame_average, mean_and_error, pair_weight
from forcespace.errors import ParameterError
from forcespace.params import Params, require_positive, require_range
from forcespace.progress import ProgressCallback, report
from forcespace.results import Provenance, Result

__all__ = ["CorrelationParams", "PairCorrelation", "merge", "pair_correlation"]


def _n_bins(name: str, length: float, width: float) -> int:
    n = round(length / width)
    if n < 1 or abs(n * width - length) > 1e-9 * max(length, 1.0):
        raise ParameterError(f"{name}: {length} is not a whole number of bins of width {width}")
    return int(n)


@dataclasses.dataclass(frozen=True)
class CorrelationParams(Params):
    """Binning and analysis choices of stage 3 (lengths in force-space units).

    The default window h_max = 12 covers the potential's cut-off h_CO = 10 plus its
    Fermi tail (METHODS.md 5.1, 8). Images are counted exactly, so h_max may exceed
    half the cell (the cost then grows with the number of images in the window).
    """

    STAGE = "correlation"

    h_max: float = 12.0  # half-width of the square window |h_x|, |h_y| <= h_max
    bin_width: float = 0.1  # Cartesian bin width (2 h_max must be a multiple)
    radial_max: float = 12.0  # end of the radial histogram
    radial_fine_max: float = 0.5  # fine radial bins on [0, radial_fine_max]
    radial_fine_width: float = 0.005  # fine radial bin width (clustering width ~ 0.06)
    radial_bin_width: float = 0.05  # radial bin width beyond radial_fine_max
    fit_h_max: float = 0.5  # radial bins up to here enter the clustering fit
    lobe_r_min: float = 1.0  # annulus of the lobe-angle profile: inner radius
    lobe_r_max: float = 5.0  # outer radius (<= radial_max)
    lobe_bins: int = 90  # folded angular bins on [0, 180) deg
    lobe_harmonics: int = 4  # Fourier harmonics m = 1..M in 2 theta for smoothing
    n_bootstrap: int = 200  # frame resamples for lobe-angle and fit errors (0: none)
    seed: int = 0  # seed of the bootstrap resampling

    def validate(self) -> None:
        """Check ranges and that every window is a whole number of bins."""
        for name in ("h_max", "bin_width", "radial_max", "radial_fine_width"):
            require_positive(name, getattr(self, name))
        require_positive("radial_bin_width", self.radial_bin_width)
        require_range("radial_fine_max", self.radial_fine_max, 0.0, self.radial_max, lo_open=True)
        require_range("fit_h_max", self.fit_h_max, 0.0, self.radial_max, lo_open=True)
        require_range("lobe_r_min", self.lobe_r_min, 0.0, None)
        require_range("lobe_r_max", self.lobe_r_max, self.lobe_r_min, self.radial_max, lo_open=True)
        require_range("lobe_bins", self.lobe_bins, 4, None)
        require_range("lobe_harmonics", self.lobe_harmonics, 1, (self.lobe_bins - 1) // 2)
        require_range("n_bootstrap", self.n_bootstrap, 0, None)
        self.binning()

    def binning(self) -> Binning:
        """The bin geometry these parameters describe."""
        nx = _n_bins("bin_width", 2.0 * self.h_max, self.bin_width)
        n_fine = _n_bins("radial_fine_width", self.radial_fine_max, self.radial_fine_width)
        coarse = self.radial_max - self.radial_fine_max
        n_coarse = 0 if coarse <= 0 else _n_bins("radial_bin_width", coarse, self.radial_bin_width)
        return Binning(
            h_max=float(self.h_max),
            nx=nx,
            r_fine=float(self.radial_fine_max),
            n_fine=n_fine,
            r_max=float(self.radial_max),
            n_coarse=n_coarse,
            r_in=float(self.lobe_r_min),
            r_out=float(self.lobe_r_max),
            n_theta=int(self.lobe_bins),
        )


@dataclasses.dataclass(frozen=True)
class PairCorrelation(Result):
    """g2 of one state point: counts, normalised maps, radial profile, clustering, lobes.

    F frames, nx x ny Cartesian bins, n_r radial and n_theta angular bins. All
    lengths are in the units of the heights [force scale].
    """

    params: CorrelationParams
    x_edges: np.ndarray  # (nx + 1,) bin edges of h_x
    y_edges: np.ndarray  # (ny + 1,) bin edges of h_y
    counts: np.ndarray  # (nx, ny) int64, ordered pairs summed over frames
    g2: np.ndarray  # (nx, ny) frame average of the per-frame normalised g2
    g2_err: np.ndarray  # (nx, ny) standard error of that mean (frame-to-frame)
    g2_frame_sum: np.ndarray  # (nx, ny) sum over frames of g2_f (for merging)
    g2_frame_sq_sum: np.ndarray  # (nx, ny) sum over frames of g2_f^2 (for merging)
    n_frames: int
    mean_n_v: float  # mean number of vertices N_v
    mean_area: float  # mean tiling area A [force scale^2]
    n_v: np.ndarray  # (F,) int64, N_v of each frame
    area: np.ndarray  # (F,) A of each frame [force scale^2]
    r_edges: np.ndarray  # (n_r + 1,) radial edges, fine near 0
    radial_counts: np.ndarray  # (F, n_r) int64, ordered pairs per frame and annulus
    g2_radial: np.ndarray  # (n_r,) radial g2(|h|) (seed SI, angular mean)
    g2_radial_err: np.ndarray  # (n_r,)
    angular_counts: np.ndarray  # (F, n_theta) int64, folded directions on the lobe annulus
    clustering: ClusteringFit
    lobes: LobeAngles
    provenance: Provenance = dataclasses.field(default_factory=Provenance)

    SCHEMA_VERSION = 1

    @property
    def x_centres(self) -> np.ndarray:
        """Bin centres of h_x (nx,)."""
        return 0.5 * (self.x_edges[1:] + self.x_edges[:-1])

    @property
    def y_centres(self) -> np.ndarray:
        """Bin centres of h_y (ny,)."""
        return 0.5 * (self.y_edges[1:] + self.y_edges[:-1])

    @property
    def r_centres(self) -> np.ndarray:
        """Radial bin centres (n_r,)."""
        return 0.5 * (self.r_edges[1:] + self.r_edges[:-1])


def _conclude(
    params: CorrelationParams,
    counts: np.ndarray,
    g2_sum: np.ndarray,
    g2_sq_sum: np.ndarray,
    n_v: np.ndarray,
    area: np.ndarray,
    radial_counts: np.ndarray,
    angular_counts: np.ndarray,
    provenance: Provenance,
) -> PairCorrelation:
    """Turn accumulated counts into the normalised result (all derived fields)."""
    binning = params.binning()
    n_frames = int(n_v.size)
    weights = pair_weight(n_v, area)
    edges = binning.x_edges
    poisson = np.sqrt(counts) * float(weights.mean()) / binning.cell_area
    g2, g2_err = mean_and_error(g2_sum, g2_sq_sum, n_frames, poisson)
    r_edges = binning.r_edges
    annuli = np.pi * np.diff(r_edges**2)
    g2_r, g2_r_err = frame_average(radial_counts, weights, annuli)
    clustering = fit_clustering(
        r_edges,
        g2_r,
        g2_r_err,
        params.fit_h_max,
        _radial_resamples(radial_counts, weights, annuli, params),
    )
    lobes = lobe_angles(
        angular_counts,
        weights,
        binning.theta_edges,
        binning.r_in,
        binning.r_out,
        params.lobe_harmonics,
        params.n_bootstrap,
        params.seed,
    )
    return PairCorrelation(
        params=params,
        x_edges=edges,
        y_edges=edges.copy(),
        counts=counts,
        g2=g2,
        g2_err=g2_err,
        g2_frame_sum=g2_sum,
        g2_frame_sq_sum=g2_sq_sum,
        n_frames=n_frames,
        mean_n_v=float(n_v.mean()),
        mean_area=float(area.mean()),
        n_v=n_v,
        area=area,
        r_edges=r_edges,
        radial_counts=radial_counts,
        g2_radial=g2_r,
        g2_radial_err=g2_r_err,
        angular_counts=angular_counts,
        clustering=clustering,
        lobes=lobes,
        provenance=provenance,
    )


def _radial_resamples(
    radial_counts: np.ndarray, weights: np.ndarray, annuli: np.ndarray, params: CorrelationParams
) -> np.ndarray | None:
    """Frame-bootstrap replicas (B, n_r) of the radial g2 (seed ``params.seed + 1``)."""
    n_frames = radial_counts.shape[0]
    if params.n_bootstrap < 2 or n_frames < 2:
        return None
    rng = np.random.default_rng(params.seed + 1)
    per_frame = radial_counts * weights[:, None] / annuli[None, :]
    picks = rng.integers(0, n_frames, size=(params.n_bootstrap, n_frames))
    return np.stack([per_frame[p].mean(axis=0) for p in picks])


def _default_threads(n_threads: int | None) -> int:
    if n_threads is not None:
        if n_threads < 1:
            raise ParameterError(f"n_threads={n_threads} must be >= 1")
        return int(n_threads)
    import numba

    return int(numba.get_num_threads())


def pair_correlation(
    frames: Iterable[HeightFrameLike],
    params: CorrelationParams | None = None,
    progress: ProgressCallback | None = None,
    *,
    n_threads: int | None = None,
    upstream: tuple[str, ...] = (),
) -> PairCorrelation:
    """g2 of a sequence of height frames (objects with ``.heights`` and ``.lattice``).

    ``frames``: e.g. :class:`forcespace.tiling.ForceTiling` values or Monte Carlo
    configurations, any iterable (a generator is consumed one frame at a time);
    ``heights`` (N_v, 2) and ``lattice`` (2, 2, columns = the true periods
    Gamma(a_1), Gamma(a_2)) in one force scale. ``n_threads``: numba threads for
    the pair loop (default: numba's current setting); it does not change the
    result. ``upstream``: content keys recorded in the provenance.
    Raises :class:`DataFormatError` for a malformed frame (naming its index) and
    :class:`ParameterError` for an empty sequence.
    """
    params = CorrelationParams() if params is None else params
    total = len(frames) if isinstance(frames, Sized) else 0
    binning = params.binning()
    threads = _default_threads(n_threads)
    cell = binning.cell_area
    counts = np.zeros((binning.nx, binning.nx), dtype=np.int64)
    g2_sum = np.zeros(counts.shape)
    g2_sq_sum = np.zeros(counts.shape)
    n_v: list[int] = []
    area: list[float] = []
    radial: list[np.ndarray] = []
    angular: list[np.ndarray] = []
    for f, frame in enumerate(frames):
        heights, lattice = frame_arrays(frame, f)
        fc = count_frame(heights, lattice, binning, threads)
        counts += fc.counts
        g2_f = fc.counts * (float(pair_weight(fc.n_v, fc.area)) / cell)
        g2_sum += g2_f
        g2_sq_sum += g2_f * g2_f
        n_v.append(fc.n_v)
        area.append(fc.area)
        radial.append(fc.radial)
        angular.append(fc.angular)
        report(progress, f + 1, max(total, f + 1), f"N_v {fc.n_v}")
    if not n_v:
        raise ParameterError("frames: at least one height frame is needed")
    provenance = Provenance.make("correlation", params, upstream=upstream)
    return _conclude(
        params,
        counts,
        g2_sum,
        g2_sq_sum,
        np.array(n_v, dtype=np.int64),
        np.array(area),
        np.array(radial, dtype=np.int64),
        np.array(angular, dtype=np.int64),
        provenance,
    )


def merge(*parts: PairCorrelation) -> PairCorrelation:
    """Combine results over disjoint frame sets as if computed in one pass.

    Counts and per-frame arrays are exact (integers, concatenation); the frame sums
    of g2_f add up to rounding. All parts must share the same parameters.

    >>> import numpy as np
    >>> from types import SimpleNamespace
    >>> rng = np.random.default_rng(0)
    >>> fr = [SimpleNamespace(heights=rng.random((50, 2)) * 8, lattice=8 * np.eye(2))
    ...       for _ in range(2)]
    >>> p = CorrelationParams(h_max=2.0, radial_max=2.0, lobe_r_max=2.0, n_bootstrap=0)
    >>> whole = pair_correlation(fr, p, n_threads=1)
    >>> one, two = (pair_correlation(part, p, n_threads=1) for part in (fr[:1], fr[1:]))
    >>> both = merge(one, two)
    >>> bool(np.array_equal(whole.counts, both.counts)), both.n_frames
    (True, 2)
    """
    if not parts:
        raise ParameterError("merge: at least one PairCorrelation is needed")
    params = parts[0].params
    for k, part in enumerate(parts[1:], start=1):
        if part.params != params:
            raise ParameterError(f"merge: part {k} has different CorrelationParams")
    upstream = tuple(key for part in parts for key in part.provenance.upstream)
    return _conclude(
        params,
        sum((p.counts for p in parts[1:]), parts[0].counts.copy()),
        sum((p.g2_frame_sum for p in parts[1:]), parts[0].g2_frame_sum.copy()),
        sum((p.g2_frame_sq_sum for p in parts[1:]), parts[0].g2_frame_sq_sum.copy()),
        np.concatenate([p.n_v for p in parts]),
        np.concatenate([p.area for p in parts]),
        np.concatenate([p.radial_counts for p in parts]),
        np.concatenate([p.angular_counts for p in parts]),
        Provenance.make("correlation", params, upstream=upstream),
    )
