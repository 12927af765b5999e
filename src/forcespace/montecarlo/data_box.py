"""The vertex gas at a state point's own tiling box (stages ``refine`` and ``mc``).

Both stages sample at the data's box (:func:`data_box_mc`): N_v the rounded mean number
of vertices of the point's tilings, sigma_box = <Gamma_yy> and mu from the mean area,
A = sigma^2 (1/mu^2 - 1) (:mod:`forcespace.tiling.series`); every chain starts from
the data's own vertices (:func:`~forcespace.montecarlo.inversion.data_configuration`).

* :func:`refine_at_data_box` inverts the point's g2 into the potential that
  reproduces it (METHODS.md 11), or passes the paper's bare V2 through;
* :func:`sample_at_data_box` is the paper's Fig. 2c test: the gas with that potential,
  a second chain from a random gas (do two starts agree?) and, in NVT, the chi2 of
  the sampled g2 against the point's.
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

from forcespace.correlation.g2 import PairCorrelation
from forcespace.montecarlo.compare import comparison_bins, sampled_g2_chi2
from forcespace.montecarlo.inversion import (
    InversionHistory,
    RefineParams,
    data_configuration,
    invert_potential,
)
from forcespace.montecarlo.sample import MonteCarloParams, MonteCarloRun, mean_energy_z, monte_carlo
from forcespace.potential.model import EffectivePotential
from forcespace.progress import ProgressCallback
from forcespace.results import Provenance, Result
from forcespace.tiling.series import TilingSeries, data_mu, physical_box

__all__ = ["RefinedPotential", "data_box_mc", "refine_at_data_box", "sample_at_data_box"]


@dataclasses.dataclass(frozen=True)
class RefinedPotential(Result):
    """The potential used downstream (Monte Carlo, free energy) and its IBI history."""

    potential: EffectivePotential
    refined: bool  # False: the bare potential (n_iterations = 0)
    history: InversionHistory | None = None  # chi2 of the data g2 per iteration
    provenance: Provenance = dataclasses.field(default_factory=Provenance)

    SCHEMA_VERSION: ClassVar[int] = 1


def data_box_mc(series: TilingSeries, mc: MonteCarloParams | None = None) -> MonteCarloParams:
    """Monte Carlo parameters at the data's own box: N_v, sigma_box and the mean area.

    ``mc`` supplies everything else; default: the :class:`MonteCarloParams` defaults.
    """
    mc = MonteCarloParams() if mc is None else mc
    n_v, sigma = physical_box(series)
    return mc.replace(n_vertices=n_v, sigma=sigma, mu_init=data_mu(series, mc.mu_min, mc.mu_max))


def refine_at_data_box(
    bare: EffectivePotential,
    target: PairCorrelation,
    series: TilingSeries,
    params: RefineParams,
    seed: int,
    progress: ProgressCallback | None = None,
) -> RefinedPotential:
    """The potential that reproduces the point's g2 ``target`` (METHODS.md 11).

    ``params.n_iterations = 0`` passes the paper's bare V2 through. Otherwise inverse
    Monte Carlo (or IBI) at the data's own box, the first chain started from the
    data's own vertices (:func:`~forcespace.montecarlo.inversion.invert_potential`).
    """
    if params.n_iterations == 0:
        return RefinedPotential(potential=bare, refined=False)
    mc = data_box_mc(series).replace(seed=seed)
    start = data_configuration(series.tilings, mc.n_vertices, seed)
    best, history = invert_potential(bare, target, mc, params, progress=progress, initial_s=start)
    return RefinedPotential(potential=best, refined=True, history=history)


def sample_at_data_box(
    potential: EffectivePotential,
    target: PairCorrelation,
    series: TilingSeries,
    params: MonteCarloParams,
    seed: int,
    progress: ProgressCallback | None = None,
) -> MonteCarloRun:
    """The vertex gas at the data's own box (the paper's Fig. 2c test).

    ``params`` gives the sampling; N_v, sigma_box and mu are the point's (the mean
    tiling area). The chain starts from the data's own vertices, and a second chain
    (seed + 1, no frames saved) from a random gas gives ``starts_energy_z``. With
    ``ensemble = "nvt"`` (the gas at the data's density, the fair comparison of g2)
    and two saved frames or more, ``g2_chi2`` is the chi2 of the sampled g2 against
    ``target`` on the comparison bins of the :class:`RefineParams` defaults.
    """
    params = data_box_mc(series, params).replace(seed=seed)
    start = data_configuration(series.tilings, params.n_vertices, seed)
    run = monte_carlo(potential, params, progress, initial_s=start)
    other = monte_carlo(potential, params.replace(seed=seed + 1, n_saved_frames=0))
    run = dataclasses.replace(
        run, starts_energy_z=mean_energy_z(run.energy / params.n_vertices,
                                           other.energy / params.n_vertices),
    )  # fmt: skip
    if params.ensemble != "nvt" or run.heights.shape[0] < 2:
        return run
    cmp = RefineParams()
    bins = comparison_bins(target, cmp.rebin, cmp.r_min, cmp.r_max, cmp.min_counts)
    chi2, _ = sampled_g2_chi2(run, target, bins, cmp.n_blocks, seed)
    return dataclasses.replace(
        run, g2_chi2=chi2.chi2_per_dof, g2_chi2_bins=chi2.n_bins,
        g2_chi2_transposed=chi2.transposed, g2_chi2_mirrored=chi2.mirrored,
    )  # fmt: skip
