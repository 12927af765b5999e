"""The expected cost of a study, per stage, from rates measured on this machine.

Measured once and cached (:func:`measure_rates`, a small JSON under the user's
cache folder, keyed by the machine and forcespace's version), for one core:

* ``simulate``: seconds per time step at ``n_ref`` particles (phi = 0.78,
  sigma = 10, over 0.2 strain from a random start) and at ``n_large`` = 2000 (the
  paper's N; 60 steps after a short start), interpolated as a power of N between the
  two (without the large-N rate: ~ N^1.2, the sparse Cholesky of the 3N x 3N
  resistance matrix: DEPENDENCIES.md measures N^1.14 for CHOLMOD, plus linear pair
  terms);
  steps per unit strain come from a :class:`StepModel`, ln n = c . (1, dphi,
  log10 sigma, dphi log10 sigma) with dphi = phi - 0.78, scaled by
  (1e-3/disp_max)^alpha (alpha fitted; about 0.25 with explicit springs, 1 with
  implicit ones):
  by default forcespace's own steady-state counts
  (:func:`measured_step_model`, fitted to ``forcespace/data/steps_per_strain.json``,
  written by ``benchmarks/steps_per_strain.py``), or LF_DEM's
  (:func:`lfdem_step_model`; METHODS.md 10: about 9,000 at (0.76, 1), 33,900 at
  (0.78, 10), 48,000 at (0.78, 100));
  the strain of a point is ``replicas * equilibration_strain + n_snapshots *
  snapshot_strain_interval`` (each replica equilibrates on its own);
* ``tile``: seconds per tiling of an ``n_ref``-particle snapshot, ~ N^1.1;
* ``correlate``: seconds per frame of ``n_v_ref`` = 300 vertices and of ``n_v_large``
  (the paper's physical N_v, about 2900), interpolated as a power of N_v between
  the two (without the large-N_v rate: ~ N_v^2, the pairs within the fixed
  sigma_box window; measured: about N_v^0.75, per-frame overheads dominate);
* ``potential``: seconds per inversion (independent of N);
* ``mc`` and the NVT/NPT parts of ``freeenergy``: seconds per sweep with the
  paper's cut-off (h_CO = 10), timed at ``n_v_ref`` and ``n_v_large`` and
  interpolated likewise (without the large-N_v rate ~ N_v^2; measured: about
  N_v^1.5);
* the ``paper`` free-energy estimator: seconds per total-energy evaluation of a
  uniform configuration of ``energy_eval_n_v`` = 1024 vertices (batched), ~ N_v^2, times
  len(mu_grid) * sum_k n_mc[k] (N_v[k]/energy_eval_n_v)^2.

The physical N_v (set by the pipeline from the tilings) is taken as
:data:`N_V_PER_PARTICLE` N (LF_DEM frames give 1.33-1.48; the paper about 1.5).
Every task is single-threaded, so core-hours are the summed task times; the wall
time on a node of ``cores`` cores is at least the larger of (core-hours / cores)
and the longest chain of tasks of one state point (its slowest replica, then its
tiling, correlation, potential and the slower of Monte Carlo and free energy),
:meth:`CostEstimate.wall_hours`. The reference is LF_DEM's cost for the paper
study's simulations on this machine kind,
about 310 core-hours (:data:`LFDEM_PAPER_CORE_HOURS`).

The package, one concept a module:

* :mod:`~forcespace.estimate.steps`: steps per unit strain (:class:`StepModel`);
* :mod:`~forcespace.estimate.rates`: the per-core rates and their timings;
* :mod:`~forcespace.estimate.cost_model`: the cost of each stage (:func:`estimate_study`);
* :mod:`~forcespace.estimate.schedule`: the runner's scheduling, simulated;
* :mod:`~forcespace.estimate.result`: :class:`CostEstimate` and its table;
* :mod:`~forcespace.estimate.references`: the reference kernels' quiet times;
* :mod:`~forcespace.estimate.kernels`: the reference kernels;
* :mod:`~forcespace.estimate.measure`: live timing of every stage;
* :mod:`~forcespace.estimate.cache`: the cached rates.

>>> rates = StageRates(simulate_step_s=2e-3, n_ref=200, tile_frame_s=0.01,
...                    correlate_frame_s=0.01, n_v_ref=300, potential_s=0.1,
...                    mc_sweep_s=2e-3, energy_eval_s=5e-4)
>>> round(lfdem_steps_per_strain(0.78, 10.0, 1e-3))
33900
>>> round(lfdem_step_model().steps_per_strain(0.78, 10.0, 2e-3, 2000))
16950
>>> from forcespace.studies import study_path
>>> from forcespace.study.config import load_study
>>> from forcespace.study.pipeline import REGISTRY
>>> est = estimate_study(load_study(study_path("tiny"), registry=REGISTRY), rates)
>>> [s.stage for s in est.stages][:3]
['simulate', 'summarize', 'tile']
"""

from __future__ import annotations

import time
from collections.abc import Callable

# Those imported "as" themselves are importable here outside __all__: the runner's
# priorities and the schedule (study.runner, commands), the model's constants and the
# reference kernels (tests, benchmarks/bench_scaling.py, bench_estimate_load.py).
from forcespace.estimate.cache import (
    MAX_LOAD_CHANGE,
    CachedRates,
    cached_rates,
    load_rates,
    rates_path,
    stale_reason,
)
from forcespace.estimate.cost_model import estimate_study
from forcespace.estimate.cost_model import point_priorities as point_priorities
from forcespace.estimate.cost_model import replica_steps as replica_steps
from forcespace.estimate.kernels import _MonteCarloReference as _MonteCarloReference
from forcespace.estimate.kernels import _Stepper as _Stepper
from forcespace.estimate.measure import (
    machine_load,
    measure_rates,
    measure_references,
    rates_from_timings,
    time_against,
)
from forcespace.estimate.rates import N_LARGE as N_LARGE
from forcespace.estimate.rates import N_V_PER_PARTICLE, StageRates, Timing
from forcespace.estimate.rates import PAIR_EXPONENT as PAIR_EXPONENT
from forcespace.estimate.rates import PAPER_EVAL_N_V as PAPER_EVAL_N_V
from forcespace.estimate.rates import SIMULATE_EXPONENT as SIMULATE_EXPONENT
from forcespace.estimate.rates import TILE_EXPONENT as TILE_EXPONENT
from forcespace.estimate.references import CLOCK_NAME as CLOCK_NAME
from forcespace.estimate.references import (
    LFDEM_STEP_S,
    References,
    factor_kernel,
    load_references,
    quiet_rates,
    references_path,
)
from forcespace.estimate.references import MC_REFERENCE as MC_REFERENCE
from forcespace.estimate.result import LFDEM_PAPER_CORE_HOURS, CostEstimate, StageCost
from forcespace.estimate.schedule import PointTasks as PointTasks
from forcespace.estimate.schedule import scheduled_wall_s as scheduled_wall_s
from forcespace.estimate.steps import (
    StepModel,
    fit_step_model,
    lfdem_step_model,
    lfdem_steps_per_strain,
    measured_step_model,
)

_clock: Callable[[], float] = time.process_time
"""The clock of every timing: this process's CPU time, which leaves out the time the
process waits for a core; what load still costs (a busy sibling hyperthread, a shared
cache, a lower clock) the same-run reference kernels take out. The timing modules read
it here at each call, so that setting ``forcespace.estimate._clock`` takes effect."""


__all__ = [
    "LFDEM_PAPER_CORE_HOURS",
    "LFDEM_STEP_S",
    "MAX_LOAD_CHANGE",
    "N_V_PER_PARTICLE",
    "CachedRates",
    "CostEstimate",
    "References",
    "StageCost",
    "StageRates",
    "StepModel",
    "Timing",
    "cached_rates",
    "estimate_study",
    "factor_kernel",
    "fit_step_model",
    "lfdem_step_model",
    "lfdem_steps_per_strain",
    "load_rates",
    "load_references",
    "machine_load",
    "measure_rates",
    "measure_references",
    "measured_step_model",
    "quiet_rates",
    "rates_from_timings",
    "rates_path",
    "references_path",
    "stale_reason",
    "time_against",
]
