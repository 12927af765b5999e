"""Planning a study: its stages, and the graph of (stage, state point) tasks they make.

:func:`plan_study` turns a :class:`~forcespace.study.config.Study` and its
:class:`Stage` list into :class:`Task` values in dependency order, each keyed by
:func:`~forcespace.study.keys.task_key` (stage, parameters, state point, upstream
keys, seed, version) and placed at ``<root>/results/<stage>/<key>.h5``
(:func:`result_path`). Seeds derive from the study seed and the state point's
content key, salted with the stage name (and the replica, with several), so adding
a point reseeds no other. Nothing here reads or writes a file.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal

import numpy as np

from forcespace.errors import ParameterError
from forcespace.params import Params
from forcespace.progress import ProgressCallback
from forcespace.results import Result
from forcespace.study.config import StatePoint, Study
from forcespace.study.keys import content_key, derive_seed, task_key

Scope = Literal["point", "replica", "study"]


@dataclasses.dataclass(frozen=True)
class TaskContext:
    """Everything one task's ``compute`` may use.

    ``upstream`` maps each upstream stage name to its result; for a study-wide
    task consuming a per-point stage it is the tuple of results in grid order.
    ``seed`` is the task's derived seed (use :meth:`rng`), ``key`` its content key.
    ``scratch`` is a folder private to the task (``<root>/scratch/<stage>/<key>``) for
    checkpoints of long computations: it survives a crash, so a resumed task can pick
    up where it stopped, and it is removed once the task's result is saved.
    ``replica`` is this task's replica index in ``[0, n_replicas)`` for a stage of
    scope ``"replica"`` (``None`` otherwise). ``upstream_paths`` maps each upstream
    stage name to the files its results were loaded from (to name them in errors).
    """

    stage: str
    params: Params
    point: StatePoint | None
    upstream: dict[str, Result | tuple[Result, ...]]
    seed: int
    key: str
    progress: ProgressCallback | None = None
    scratch: Path | None = None
    replica: int | None = None
    n_replicas: int = 1
    upstream_paths: dict[str, tuple[Path, ...]] = dataclasses.field(default_factory=dict)

    def rng(self) -> np.random.Generator:
        """A fresh ``numpy.random.Generator`` seeded with :attr:`seed`."""
        return np.random.default_rng(self.seed)


@dataclasses.dataclass(frozen=True)
class Stage:
    """One stage of a pipeline.

    ``name`` is also the ``results/`` subfolder; ``params_key`` the study table
    holding its parameters; ``upstream`` the stages whose results it consumes;
    ``scope`` is ``"point"`` (once per state point), ``"replica"`` (once per replica
    of each state point, :attr:`~forcespace.study.config.Study.replicas`) or
    ``"study"`` (once over the grid). A consumer gets one result from a stage of its
    own or a coarser scope, and the tuple of results of a finer one (replicas in
    order; for a study-wide consumer, points in grid order, each point's replicas
    together); ``compute`` a pure function ``TaskContext -> Result``, importable at
    module level (Dask pickles it by reference). ``version`` enters the task key:
    bump it (e.g. with the result's ``SCHEMA_VERSION``) to invalidate cached results.
    ``check(study)``, if given, runs before any task and raises
    :class:`~forcespace.errors.ParameterError` for a study this stage cannot serve (a
    grid too small for a flow diagram), so it fails at once, not hours later.
    ``params`` is the :class:`~forcespace.params.Params` class of table ``params_key``
    (:func:`study_tables` collects them for :func:`~forcespace.study.config.load_study`);
    ``None`` for a stage that reads a table another stage of the pipeline declares.
    """

    name: str
    params_key: str
    upstream: tuple[str, ...]
    scope: Scope
    compute: Callable[[TaskContext], Result]
    version: int = 1
    check: Callable[[Study], None] | None = None  # raises ParameterError before any task runs
    params: type[Params] | None = None

    def __post_init__(self) -> None:
        if not self.name or "/" in self.name or self.name.startswith("."):
            raise ParameterError(f"stage name {self.name!r} must be a plain folder name")
        if self.scope not in ("point", "replica", "study"):
            raise ParameterError(
                f"stage {self.name}: scope={self.scope!r} must be 'point', 'replica' or 'study'"
            )
        if not callable(self.compute):
            raise ParameterError(f"stage {self.name}: compute must be callable")
        if self.params is not None and not (
            isinstance(self.params, type) and issubclass(self.params, Params)
        ):
            raise ParameterError(f"stage {self.name}: params must be a Params subclass")
        object.__setattr__(self, "upstream", tuple(self.upstream))


def study_tables(stages: Sequence[Stage]) -> Mapping[str, type[Params]]:
    """Study table -> parameter class, as the stages declare them (for ``load_study``).

    A table that two stages declare must have one class (the pipeline's
    ``paper_route`` and ``freeenergy`` have two tables of one class, which is fine).

    >>> from forcespace.study.pipeline import PIPELINE
    >>> study_tables(PIPELINE)["tile"].__name__
    'TilingParams'
    """
    tables: dict[str, type[Params]] = {}
    for stage in stages:
        if stage.params is None:
            continue
        known = tables.setdefault(stage.params_key, stage.params)
        if known is not stage.params:
            raise ParameterError(
                f"stage {stage.name}: table [{stage.params_key}] is declared as "
                f"{known.__name__} and as {stage.params.__name__}"
            )
    return MappingProxyType(tables)


@dataclasses.dataclass(frozen=True)
class Task:
    """One planned task: what to compute, where its result goes, what it reads.

    ``upstream`` holds, per upstream stage, ``(name, paths, many)``: the result
    files to load and whether they are passed as a tuple (a consumer of a stage of
    finer scope). ``replica`` is set for a stage of scope ``"replica"``.
    """

    stage: str
    point: StatePoint | None
    key: str
    path: Path
    seed: int
    params: Params
    upstream: tuple[tuple[str, tuple[Path, ...], bool], ...]
    upstream_keys: tuple[str, ...]
    replica: int | None = None
    n_replicas: int = 1

    @property
    def label(self) -> str:
        """``stage``, ``stage[phi.._sigma..]`` or ``stage[phi.._sigma..#r]``, for messages."""
        if self.point is None:
            return self.stage
        if self.replica is None or self.n_replicas == 1:
            return f"{self.stage}[{self.point.label}]"
        return f"{self.stage}[{self.point.label}#{self.replica}]"


def result_path(root: str | Path, stage: str, key: str) -> Path:
    """``<root>/results/<stage>/<key>.h5``."""
    return Path(root) / "results" / stage / f"{key}.h5"


def _check_graph(stages: Sequence[Stage]) -> dict[str, Stage]:
    by_name: dict[str, Stage] = {}
    for stage in stages:
        if stage.name in by_name:
            raise ParameterError(f"stage {stage.name!r} is defined twice")
        for up in stage.upstream:
            if up not in by_name:
                raise ParameterError(
                    f"stage {stage.name!r}: upstream {up!r} must be a stage listed before it"
                )
        by_name[stage.name] = stage
    return by_name


_Slot = tuple[StatePoint | None, int | None]  # (point, replica) of one task


def _slots(stage: Stage, study: Study) -> list[_Slot]:
    """The (point, replica) of every task of ``stage``, in plan order."""
    if stage.scope == "study":
        return [(None, None)]
    if stage.scope == "point":
        return [(p, None) for p in study.grid]
    return [(p, r) for p in study.grid for r in range(study.replicas)]


def _upstream_slots(up: Stage, slot: _Slot, study: Study) -> tuple[list[_Slot], bool]:
    """The slots of ``up`` that the task at ``slot`` consumes, and whether as a tuple."""
    point, replica = slot
    if up.scope == "study":
        return [(None, None)], False
    if point is None:  # a study-wide consumer of a finer stage: all of it, as a tuple
        return _slots(up, study), True
    if up.scope == "point":
        return [(point, None)], False
    if replica is not None:  # replica consumer of a replica stage: the same replica
        return [(point, replica)], False
    return [(point, r) for r in range(study.replicas)], True


def plan_study(study: Study, stages: Sequence[Stage], root: str | Path) -> tuple[Task, ...]:
    """All tasks of ``study`` in dependency order (stages in order, points in grid order).

    With one replica a replica-scope task has the same key and seed as a per-point
    one; with several, the replica index enters both.
    """
    by_name = _check_graph(stages)
    root = Path(root).resolve()
    grid_key = content_key([p.to_dict() for p in study.grid])
    keys: dict[tuple[str, StatePoint | None, int | None], str] = {}
    tasks: list[Task] = []
    for stage in stages:
        for point, replica in _slots(stage, study):
            upstream_keys: dict[str, str | tuple[str, ...]] = {}
            upstream_files: list[tuple[str, tuple[Path, ...], bool]] = []
            for up in stage.upstream:
                slots, many = _upstream_slots(by_name[up], (point, replica), study)
                ks = tuple(keys[(up, p, r)] for p, r in slots)
                upstream_keys[up] = ks if many else ks[0]
                upstream_files.append((up, tuple(result_path(root, up, k) for k in ks), many))
            params = study.params_for(stage.params_key, point)
            point_key = grid_key if point is None else content_key(point.to_dict())
            split = replica is not None and study.replicas > 1
            salt = f"{stage.name}#{replica}" if split else stage.name
            seed = derive_seed(study.seed, point_key, salt=salt)
            where: Any = point
            if split and point is not None:
                where = {**point.to_dict(), "replica": replica, "replicas": study.replicas}
            key = task_key(
                stage.name, params, where, upstream_keys, seed=seed, version=stage.version
            )
            keys[(stage.name, point, replica)] = key
            flat = tuple(k for _, paths, _ in upstream_files for k in (p.stem for p in paths))
            tasks.append(
                Task(
                    stage=stage.name,
                    point=point,
                    key=key,
                    path=result_path(root, stage.name, key),
                    seed=seed,
                    params=params,
                    upstream=tuple(upstream_files),
                    upstream_keys=flat,
                    replica=replica,
                    n_replicas=study.replicas,
                )
            )
    return tuple(tasks)
