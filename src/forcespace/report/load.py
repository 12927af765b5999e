"""Find a study's results on disk: the study file, the planned tasks, their result files.

:func:`open_study` locates the study file of a study folder (``--study`` if given,
else ``<root>/study.toml``, else the only ``*.toml`` in the folder), plans the
study with :func:`forcespace.study.runner.plan_study` (so the report reads exactly
the results a run of that file writes), and returns a :class:`StudyResults` that
loads results on demand. :func:`collect_summary` streams over the per-point results
into a :class:`~forcespace.report.summary.StudySummary`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from forcespace.errors import DataFormatError
from forcespace.io.hdf5 import is_complete, load_result
from forcespace.progress import ProgressCallback, report
from forcespace.report.summary import StudySummary, summarize_point
from forcespace.study.config import StatePoint, Study, load_study
from forcespace.study.runner import Stage, Task, plan_study

__all__ = ["StudyResults", "collect_summary", "find_study_file", "open_study"]

STUDY_COPY = "study.toml"
"""Name of the study file's copy inside a study folder (written by ``forcespace demo``)."""


def find_study_file(root: Path, study_path: str | Path | None = None) -> Path:
    """The study file of the folder ``root`` (see the module docstring)."""
    if study_path is not None:
        return Path(study_path)
    copy = root / STUDY_COPY
    if copy.is_file():
        return copy
    candidates = sorted(root.glob("*.toml"))
    if len(candidates) == 1:
        return candidates[0]
    raise DataFormatError(
        f"{root}: cannot tell which study file made these results "
        f"({len(candidates)} *.toml files, no {STUDY_COPY}); pass --study STUDY.toml"
    )


@dataclasses.dataclass(frozen=True)
class StudyResults:
    """A planned study and where each of its results lives.

    ``tasks`` are in plan order; :meth:`load` reads one result (raising
    :class:`~forcespace.errors.DataFormatError` naming the file if it is missing,
    incomplete or malformed).
    """

    root: Path
    study: Study
    study_file: Path
    stages: tuple[Stage, ...]
    tasks: tuple[Task, ...]

    @property
    def grid(self) -> tuple[StatePoint, ...]:
        """The state points in grid order."""
        return self.study.grid

    def task(self, stage: str, point: StatePoint | None = None) -> Task:
        """The task of ``stage`` at ``point`` (``None`` for a study-wide stage).

        For a stage of scope ``"replica"``, the point's first replica.
        """
        for task in self.tasks:
            if task.stage == stage and task.point == point:
                return task
        raise DataFormatError(f"study {self.study.name!r} has no task {stage} at {point}")

    def has(self, stage: str) -> bool:
        """True if the pipeline has a stage of that name."""
        return any(s.name == stage for s in self.stages)

    def is_point_stage(self, stage: str) -> bool:
        """True if ``stage`` runs once per state point (or per replica of each point)."""
        return any(s.name == stage and s.scope in ("point", "replica") for s in self.stages)

    def missing(self) -> tuple[Task, ...]:
        """Tasks whose result file is absent or not marked complete."""
        return tuple(t for t in self.tasks if not is_complete(t.path))

    def load(self, stage: str, point: StatePoint | None = None) -> Any:
        """Load the result of ``stage`` at ``point``."""
        task = self.task(stage, point)
        try:
            return load_result(task.path)
        except DataFormatError as exc:
            raise DataFormatError(f"{task.label}: {exc}") from exc


def open_study(
    root: str | Path,
    study_path: str | Path | None = None,
    stages: Sequence[Stage] | None = None,
    registry: Any = None,
) -> StudyResults:
    """Plan the study of folder ``root`` (default: the paper's pipeline and registry)."""
    root = Path(root).resolve()
    if not root.is_dir():
        raise DataFormatError(f"{root}: no such study folder")
    if stages is None:
        from forcespace.study.pipeline import PIPELINE, REGISTRY

        stages, registry = PIPELINE, REGISTRY if registry is None else registry
    study_file = find_study_file(root, study_path)
    study = load_study(study_file, registry=registry)
    tasks = plan_study(study, stages, root)
    return StudyResults(root, study, study_file.resolve(), tuple(stages), tasks)


def collect_summary(
    results: StudyResults, progress: ProgressCallback | None = None
) -> StudySummary:
    """Stream over every per-point result and the study-wide ones into a summary.

    Results that are missing are skipped (their columns stay NaN); use
    :meth:`StudyResults.missing` to refuse a partial study first.
    """
    grid = results.grid
    rows: list[dict[str, tuple[float, float]]] = [{} for _ in grid]
    point_stages = [s.name for s in results.stages if s.scope == "point"]
    total = len(point_stages) * len(grid)
    done = 0
    for stage in point_stages:
        for k, point in enumerate(grid):
            task = results.task(stage, point)
            done += 1
            if not is_complete(task.path):
                continue
            rows[k].update(summarize_point(stage, results.load(stage, point)))
            report(progress, done, total, f"summary {task.label}")
    scalars: dict[str, float] = {}
    if results.has("calibrate") and is_complete(results.task("calibrate").path):
        cal = results.load("calibrate")
        scalars.update(
            f_p_star=float(cal.f_p_star),
            f_p_star_err=float(cal.f_p_star_err),
            calibration_phi=float(cal.point_phi),
            calibration_sigma=float(cal.point_sigma),
            calibration_target_mu=float(cal.target_mu),
            paper_f_p_star=float(getattr(cal, "paper_f_p_star", math.nan)),
        )
        for k, point in enumerate(grid):
            hit = np.flatnonzero(
                np.isclose(cal.phi, point.phi) & np.isclose(cal.sigma, point.sigma)
            )
            if hit.size:
                rows[k]["mu_star"] = (float(cal.mu_star[hit[0]]), float(cal.mu_star_err[hit[0]]))
                paper = getattr(cal, "paper_mu_star", np.zeros(0))
                if len(paper) == len(cal.mu_star):
                    rows[k]["mu_star_paper"] = (
                        float(paper[hit[0]]),
                        float(cal.paper_mu_star_err[hit[0]]),
                    )
    if results.has("rheology") and is_complete(results.task("rheology").path):
        flow = results.load("rheology")
        scalars.update(
            mu_c=float(flow.mu_c),
            phi_dst=float(flow.phi_dst),
            phi_dst_err=float(getattr(flow, "phi_dst_err", math.nan)),
            phi_dst_sim=float(getattr(flow, "phi_dst_sim", math.nan)),
            mu_c_simulation=float(getattr(flow, "mu_c_simulation", math.nan) or math.nan),
            eta_prefactor=float(flow.eta_prefactor),
        )
    phi = np.array([p.phi for p in grid])
    sigma = np.array([p.sigma for p in grid])
    return StudySummary.from_rows(phi, sigma, rows, scalars)
