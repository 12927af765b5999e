"""Iterative Boltzmann inversion of the vertex-gas potential (METHODS.md 5.1, optional).

Bare inversion V2 = -ln(g2/g2bar) is only the low-density potential of mean force;
at the vertex density of the force tilings the sampled g2 differs from the target.
Iterative Boltzmann inversion (IBI) corrects V2 on the histogram bins,

    V2_{k+1}(h) = V2_k(h) + alpha ln[g2_k^MC(h) / g2^target(h)],

where both are well sampled (g > 0 in both), re-tabulated each time with the same hard
core and Fermi cut-off, until the rms distance between the sampled and target g2
(:func:`forcespace.montecarlo.compare.compare_g2`) stops improving or ``n_iterations``
is reached. Each iteration is one NVT (or NPT) run of ``mc_params``, seeded
``mc_params.seed + k``.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import numpy as np

from forcespace.errors import ParameterError
from forcespace.montecarlo.compare import compare_g2, sampled_pair_correlation
from forcespace.montecarlo.sample import MonteCarloParams, monte_carlo
from forcespace.potential.invert import PotentialParams, potential_from_v2
from forcespace.potential.model import EffectivePotential
from forcespace.progress import ProgressCallback, report
from forcespace.results import Provenance, Result


@dataclasses.dataclass(frozen=True)
class RefinementHistory(Result):
    """Convergence of IBI: ``distance`` and ``mirrored_distance`` (n_iter + 1,) of the
    sampled g2 from the target, for the bare potential (entry 0) and each update."""

    SCHEMA_VERSION: ClassVar[int] = 1

    distance: np.ndarray
    mirrored_distance: np.ndarray
    alpha: float
    provenance: Provenance = dataclasses.field(default_factory=Provenance)


def refine_potential(
    potential: EffectivePotential,
    target: Any,
    mc_params: MonteCarloParams,
    correlation_params: Any = None,
    n_iterations: int = 5,
    alpha: float = 0.3,
    r_max: float = 10.0,
    progress: ProgressCallback | None = None,
) -> tuple[EffectivePotential, RefinementHistory]:
    """IBI from a data potential (``kind`` "data") towards its ``target`` PairCorrelation.

    ``correlation_params`` must bin the sampled g2 exactly as the target (default: the
    target's own ``params``). Returns the best potential found and the history.
    """
    if potential.v2.size == 0:
        raise ParameterError("refine_potential needs a potential made from g2 (kind 'data')")
    if not 0 < alpha <= 1:
        raise ParameterError(f"alpha={alpha} must lie in (0, 1]")
    corr = correlation_params if correlation_params is not None else getattr(target, "params", None)
    params = potential.params if isinstance(potential.params, PotentialParams) else None
    params = params or PotentialParams()
    g_target = 0.5 * (np.asarray(target.g2) + np.asarray(target.g2)[::-1, ::-1])
    v2 = np.array(potential.v2, dtype=float)
    best, best_distance = potential, np.inf
    distances, mirrored = [], []
    current = potential
    for k in range(n_iterations + 1):
        run = monte_carlo(current, mc_params.replace(seed=mc_params.seed + k))
        sampled = sampled_pair_correlation(run, corr)
        cmp = compare_g2(target, sampled, r_max=r_max)
        distances.append(cmp.distance)
        mirrored.append(cmp.mirrored_distance)
        report(progress, k, n_iterations, f"distance {cmp.distance:.4g}")
        if cmp.distance < best_distance:
            best, best_distance = current, cmp.distance
        if k == n_iterations:
            break
        g_mc = 0.5 * (np.asarray(sampled.g2) + np.asarray(sampled.g2)[::-1, ::-1])
        ok = (g_mc > 0) & (g_target > 0)
        v2 = v2 + np.where(
            ok, alpha * np.log(np.where(ok, g_mc, 1.0) / np.where(ok, g_target, 1.0)), 0.0
        )
        current = potential_from_v2(
            potential.x_edges, potential.y_edges, v2, params, kind="ibi",
            target_g2=g_target, provenance=Provenance.make("potential_ibi", params),
        )  # fmt: skip
    history = RefinementHistory(
        distance=np.array(distances),
        mirrored_distance=np.array(mirrored),
        alpha=float(alpha),
        provenance=Provenance.make("potential_ibi", params),
    )
    return best, history
