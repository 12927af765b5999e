"""The cost model: each state point's task times, and the study's cost per stage.

:func:`estimate_study` prices every stage of a loaded study from per-core rates
(:class:`~forcespace.estimate.rates.StageRates`) and a steps-per-strain model
(:class:`~forcespace.estimate.steps.StepModel`); the formulas are in the
:mod:`forcespace.estimate` docstring. :func:`point_priorities` are the
runner's priorities, from the same step counts.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, NamedTuple

import numpy as np

from forcespace.estimate.cache import load_rates
from forcespace.estimate.rates import (
    N_V_PER_PARTICLE,
    PAIR_EXPONENT,
    TILE_EXPONENT,
    StageRates,
)
from forcespace.estimate.references import (
    References,
    _lfdem_step_lines,
    load_references,
    quiet_rates,
)
from forcespace.estimate.result import CostEstimate, StageCost
from forcespace.estimate.schedule import PointTasks
from forcespace.estimate.steps import StepModel, measured_step_model


def _point_params(study: Any, table: str) -> list[Any]:
    return [study.params_for(table, p) for p in study.grid]


def replica_steps(point: Any, p: Any, replicas: int, model: StepModel) -> list[float]:
    """Expected steps of each replica's simulation at ``point`` (simulate parameters ``p``):
    its equilibration plus its share of the snapshots, at the model's steps per strain."""
    from forcespace.study.pipeline import replica_snapshots

    n_step = model.steps_per_strain(point.phi, point.sigma, p.disp_max, p.n_particles)
    return [
        (p.equilibration_strain
         + replica_snapshots(p.n_snapshots, r, replicas) * p.snapshot_strain_interval) * n_step
        for r in range(replicas)
    ]  # fmt: skip


def point_priorities(study: Any, step_model: StepModel | None = None) -> dict[Any, float]:
    """Expected steps of one replica of each state point's simulation, its longest task.

    The runner's priorities (:func:`forcespace.study.runner.run_study`): on a cluster the
    points of the longest chains start first, so the slowest point does not start last.
    """
    sims = _point_params(study, "simulate")
    springs = sims[0].springs if sims else "explicit"
    model = measured_step_model(springs=springs) if step_model is None else step_model
    replicas = int(getattr(study, "replicas", 1))
    return {
        point: max(replica_steps(point, p, replicas, model)) for point, p in zip(study.grid, sims)
    }


def estimate_study(
    study: Any,
    rates: StageRates | None = None,
    step_model: StepModel | None = None,
    references: References | None = None,
    normalize: bool = True,
) -> CostEstimate:
    """Expected core-hours of every stage of ``study`` (a loaded :class:`~forcespace.study.Study`).

    ``rates`` default: :func:`load_rates` (measured on first use, then cached);
    ``step_model`` default: :func:`measured_step_model` for the study's contact springs.
    With ``normalize`` (and rates timed against reference kernels), every rate is
    taken as its same-run ratio to its reference times that reference's quiet time
    (:func:`quiet_rates`; ``references`` default :func:`load_references`): core-hours
    of a quiet machine of the references' kind, whatever the load when timed.
    """
    rates = load_rates() if rates is None else rates
    step_model = (
        measured_step_model(springs=study.params_for("simulate", study.grid[0]).springs)
        if step_model is None
        else step_model
    )
    if not normalize:
        return _estimate(study, rates, step_model)
    references = load_references() if references is None else references
    quiet, lines = quiet_rates(rates, references)
    est = _estimate(study, quiet, step_model)
    if quiet is rates:
        return dataclasses.replace(est, normalization=tuple(lines))
    lines += _lfdem_step_lines(rates, references)
    as_timed = _estimate(study, rates, step_model).total_core_hours
    return dataclasses.replace(est, as_timed_core_hours=as_timed, normalization=tuple(lines))


def _estimate(study: Any, rates: StageRates, model: StepModel) -> CostEstimate:
    """The cost of every stage of ``study`` at ``rates`` (as given: no normalisation)."""
    grid = study.grid
    n_points = len(grid)
    replicas = int(getattr(study, "replicas", 1))
    sims = _point_params(study, "simulate")
    sim = _simulations(study, sims, rates, model)
    n_v = sim.n_v
    frames = sum(p.n_snapshots for p in sims)
    summarize_s = 0.05
    costs: list[StageCost] = [
        StageCost(
            "simulate",
            n_points * replicas,
            float(sum(map(sum, sim.simulate_s))),
            f"{sims[0].n_particles} particles, {replicas} replica(s) per point",
        ),
        StageCost("summarize", n_points, summarize_s * n_points, "averages"),
        StageCost("tile", n_points, float(sum(sim.tile_s)), f"{frames} tilings"),
    ]
    corr = [p.n_snapshots * rates.correlate_frame(v) for p, v in zip(sims, n_v)]
    costs.append(
        StageCost("correlate", n_points, sum(corr), f"{frames} frames, N_v ~ {n_v[0]:.0f}")
    )
    costs.append(StageCost("potential", n_points, n_points * rates.potential_s, "inversions"))
    each = {stage: np.zeros(n_points) for stage, _ in _SAMPLING_STAGES}
    for stage, part in _SAMPLING_STAGES:
        got = part(study.params_for(stage), rates, n_v) if stage in study.params else None
        if got is not None:
            each[stage], cost = got
            costs.append(cost)
    calibrate_s, rheology_s = 1.0, 2.0
    costs.append(StageCost("calibrate", 1, calibrate_s, "reweighting"))
    costs.append(StageCost("rheology", 1, rheology_s, "flow diagram"))
    points = tuple(
        PointTasks(
            priority=sim.priority[k], simulate=tuple(sim.simulate_s[k]), tile=sim.tile_s[k],
            summarize=summarize_s, correlate=corr[k],
            potential=rates.potential_s + float(each["refine"][k]),
            mc=float(each["mc"][k]),
            freeenergy=float(each["freeenergy"][k] + each["paper_route"][k]),
        )
        for k, point in enumerate(grid)
    )  # fmt: skip
    final_s = calibrate_s + rheology_s
    return CostEstimate(
        study=study.name, stages=tuple(costs), rates=rates,
        longest_chain_s=max(pt.chain_s for pt in points) + final_s, step_model=model.name,
        notes=tuple(sim.notes), points=points, final_s=final_s,
    )  # fmt: skip


class _Simulations(NamedTuple):
    """Per state point (in grid order): the runner's priority (:func:`point_priorities`,
    from the same steps), each replica's simulation [s], the tiling of its snapshots [s]
    and its physical N_v; and the notes on the step model's reach."""

    priority: list[float]
    simulate_s: list[list[float]]
    tile_s: list[float]
    n_v: list[float]
    notes: list[str]


def _simulations(study: Any, sims: list[Any], rates: StageRates, model: StepModel) -> _Simulations:
    """Each state point's simulations and tilings, from its simulate parameters ``sims``."""
    replicas = int(getattr(study, "replicas", 1))
    out = _Simulations([], [], [], [], [])
    for point, p in zip(study.grid, sims):
        per_step = rates.simulate_step(p.n_particles)
        steps = replica_steps(point, p, replicas, model)
        out.priority.append(max(steps))
        out.simulate_s.append([n * per_step for n in steps])
        frame_s = rates.tile_frame_s * (p.n_particles / rates.n_ref) ** TILE_EXPONENT
        out.tile_s.append(p.n_snapshots * frame_s)
        out.n_v.append(N_V_PER_PARTICLE * p.n_particles)
        out.notes.extend(_step_model_notes(point, model))
    return out


def _step_model_notes(point: Any, model: StepModel) -> list[str]:
    """Where the step model's count at ``point`` is extrapolated or a lower bound."""
    notes = []
    if not model.covers(point.phi, point.sigma):
        notes.append(f"{point.label}: outside the step model's measured span (extrapolated)")
    if (point.phi, point.sigma) in model.jammed:
        notes.append(
            f"{point.label}: shear-jammed in the step measurements (its count is "
            "extrapolated; docs/studies.md, 'Points that shear-jam')"
        )
    if any(
        math.isclose(b[0], point.phi) and math.isclose(b[1], point.sigma)
        for b in model.lower_bounds
    ):
        notes.append(
            f"{point.label}: not steady within the step measurement's time; "
            "its late-run count is used as a lower bound"
        )
    return notes


# --- the sampling stages: per point seconds at each physical N_v, and the stage's cost;
# None where the stage does no work


def _refine_cost(
    rp: Any, rates: StageRates, n_v: list[float]
) -> tuple[np.ndarray, StageCost] | None:
    if rp.n_iterations <= 0:
        return None
    # each sampled potential: a Monte Carlo run (jump moves cost about a sweep
    # per vertex moved) and the pair counts of its saved frames
    runs = rp.n_iterations + 1
    sweeps = (rp.n_sweeps + rp.n_tune_sweeps) * (1.0 + rp.jump_fraction)
    each = np.array([
        runs * (sweeps * rates.mc_sweep(v) + rp.n_saved_frames * rates.correlate_frame(v))
        for v in n_v
    ])  # fmt: skip
    detail = f"at most {runs} runs of {rp.n_sweeps + rp.n_tune_sweeps} sweeps"
    return each, StageCost("refine", len(n_v), float(each.sum()), detail)


def _mc_cost(mc: Any, rates: StageRates, n_v: list[float]) -> tuple[np.ndarray, StageCost]:
    sweeps = mc.n_sweeps + mc.n_tune_sweeps
    each = np.array([sweeps * rates.mc_sweep(v) for v in n_v])
    detail = f"{sweeps} sweeps at physical N_v"
    return each, StageCost("mc", len(n_v), float(each.sum()), detail)


def _freeenergy_cost(fe: Any, rates: StageRates, n_v: list[float]) -> tuple[np.ndarray, StageCost]:
    sweeps = 0
    if "mechanical" in fe.estimators:
        sweeps += len(fe.mechanical_mu) * (fe.n_sweeps + fe.n_tune_sweeps)
    if "npt" in fe.estimators:
        sweeps += fe.npt_sweeps + fe.n_tune_sweeps
    evals = 0.0
    if "paper" in fe.estimators:
        evals = _paper_evaluations(fe, rates)
    each = np.array([sweeps * rates.mc_sweep(v) + evals * rates.energy_eval_s
                     for v in n_v])  # fmt: skip
    detail = f"{sweeps} sweeps + {evals:.3g} N_v-weighted evaluations"
    return each, StageCost("freeenergy", len(n_v), float(each.sum()), detail)


def _paper_route_cost(pr: Any, rates: StageRates, n_v: list[float]) -> tuple[np.ndarray, StageCost]:
    evals = _paper_evaluations(pr, rates)
    each = np.full(len(n_v), evals * rates.energy_eval_s)
    detail = f"{evals:.3g} N_v-weighted evaluations (the paper's estimator)"
    return each, StageCost("paper_route", len(n_v), float(each.sum()), detail)


def _paper_evaluations(params: Any, rates: StageRates) -> float:
    """The paper estimator's total-energy evaluations, in units of one at
    ``rates.energy_eval_n_v`` vertices: len(mu_grid) sum_k n_mc[k] (N_v[k]/n_eval)^2."""
    return len(params.mu_grid) * sum(
        m * (v / rates.energy_eval_n_v) ** PAIR_EXPONENT
        for v, m in zip(params.paper_n_v, params.paper_n_mc)
    )


#: The sampling stages, in the table's order, each with its cost.
_SAMPLING_STAGES = (
    ("refine", _refine_cost),
    ("mc", _mc_cost),
    ("freeenergy", _freeenergy_cost),
    ("paper_route", _paper_route_cost),
)
