"""The expected cost of a study: per stage, in total, against LF_DEM's, and as a table.

:class:`CostEstimate` is what :func:`forcespace.estimate.estimate_study` returns;
:meth:`CostEstimate.lines` is the plain-text table that ``forcespace estimate`` prints.
"""

from __future__ import annotations

import dataclasses
import math

from forcespace.errors import ParameterError
from forcespace.estimate.rates import StageRates
from forcespace.estimate.schedule import PointTasks, scheduled_wall_s

LFDEM_PAPER_CORE_HOURS = 310.0
"""LF_DEM's cost for the paper study's simulations on this machine kind [core-hours]."""


@dataclasses.dataclass(frozen=True)
class StageCost:
    """The cost of one stage over the study: its tasks and their summed seconds on one core."""

    stage: str
    tasks: int
    core_seconds: float
    detail: str = ""

    @property
    def core_hours(self) -> float:
        """Summed task time [core-hours]."""
        return self.core_seconds / 3600.0


@dataclasses.dataclass(frozen=True)
class CostEstimate:
    """Expected cost of a study per stage, and its total against LF_DEM's reference.

    ``points`` holds every state point's task times (:class:`PointTasks`) and
    ``final_s`` the study-wide tail; ``longest_chain_s`` is the longest chain of tasks
    of one state point (its slowest replica, tiling, correlation, potential, the
    slower of Monte Carlo and free energy) [s]; ``step_model`` names the
    steps-per-strain model used; ``notes`` are warnings (grid points outside the
    measured span, points seen to jam).
    """

    study: str
    stages: tuple[StageCost, ...]
    rates: StageRates
    reference_core_hours: float = LFDEM_PAPER_CORE_HOURS
    longest_chain_s: float = 0.0
    step_model: str = ""
    notes: tuple[str, ...] = ()
    points: tuple[PointTasks, ...] = ()
    final_s: float = 0.0
    # the total from the rates as timed in their run (None: the same as the total, the
    # rates were not normalised), and how the rates were normalised (one line each)
    as_timed_core_hours: float | None = None
    normalization: tuple[str, ...] = ()

    @property
    def total_core_hours(self) -> float:
        """All stages [core-hours]."""
        return sum(s.core_hours for s in self.stages)

    def wall_bound_hours(self, cores: int) -> float:
        """A lower bound of the wall time on ``cores`` cores [h]: the larger of
        core-hours / cores and the longest chain."""
        return max(self.total_core_hours / cores, self.longest_chain_s / 3600.0)

    def wall_hours(self, cores: int) -> float:
        """The wall time on ``cores`` single-threaded workers [h], scheduled as the
        runner does (:func:`scheduled_wall_s`; the lower bound without task times)."""
        if not self.points:
            return self.wall_bound_hours(cores)
        return scheduled_wall_s(self.points, cores, self.final_s) / 3600.0

    def stage(self, name: str) -> StageCost:
        """The cost of stage ``name``."""
        for s in self.stages:
            if s.stage == name:
                return s
        raise ParameterError(f"no stage {name!r} in the estimate")

    def lines(self) -> list[str]:
        """A plain-text table: one line per stage, the total, the comparison."""
        out = [f"{'stage':<11s} {'tasks':>5s} {'core-hours':>11s}  how"]
        for s in self.stages:
            out.append(f"{s.stage:<11s} {s.tasks:>5d} {s.core_hours:>11.3g}  {s.detail}")
        total = self.total_core_hours
        sim = (
            self.stage("simulate").core_hours
            if any(s.stage == "simulate" for s in self.stages)
            else math.nan
        )
        out.append(
            f"{'total':<11s} {'':>5s} {total:>11.3g}  "
            f"(wall {self.wall_hours(64):.3g} h on one 64-core node, longest tasks first; "
            f"{self.wall_hours(2):.3g} h on 2 cores; longest chain of one point "
            f"{self.longest_chain_s / 3600:.3g} h)"
        )
        out.extend(self.normalization)
        if self.as_timed_core_hours is not None:
            load = self.rates.load_per_core
            at = "" if load is None else f" at a 1-min load of {load:.2f} per core"
            out.append(
                f"as timed{at}, before normalising: {self.as_timed_core_hours:.3g} core-hours "
                f"({self.as_timed_core_hours / total:.2f} x the total above)"
            )
        if self.step_model:
            out.append(f"steps per strain: {self.step_model}")
        out.extend(f"note: {n}" for n in self.notes)
        out.append(
            f"LF_DEM reference for the paper study's simulations: "
            f"{self.reference_core_hours:g} core-hours; this study's simulations: {sim:.3g} "
            f"({sim / self.reference_core_hours:.2g} x), all stages: {total:.3g} "
            f"({total / self.reference_core_hours:.2g} x)"
        )
        return out
