"""A study: a grid of state points (phi, sigma) and every stage's parameters, one TOML file.

File layout (DESIGN.md, "study")::

    name = "demo"            # optional, default: the file's stem
    seed = 20240601          # optional, default 0; every task's seed derives from it

    [grid]                   # either a full product ...
    phi = [0.76, 0.78]       # packing fractions, each in (0, 0.9)
    sigma = [1, 10, 100]     # imposed shear stresses [sigma0], each > 0
    # ... or an explicit list:  points = [[0.78, 10], [0.80, 100]]
    replicas = 1             # optional: independent simulations per state point, run in
                             # parallel, that share its snapshots (see Study.replicas)

    [simulate]               # one table per stage, keys = that stage's Params fields
    n_particles = 500

Each table is turned into the stage's :class:`~forcespace.params.Params` with
:meth:`~forcespace.params.Params.from_mapping` (unknown keys, wrong types and
out-of-range values raise :class:`~forcespace.errors.ParameterError` naming the
key). The parameter class of each table comes from the pipeline's stage table
(:data:`forcespace.study.pipeline.REGISTRY`, collected from each
:class:`~forcespace.study.runner.Stage`'s ``params``). A parameter class with
fields ``phi`` and ``sigma`` (the simulation's) receives them from each state point;
setting them in the table is an error.

>>> study = study_from_mapping(
...     {"grid": {"phi": [0.78, 0.8], "sigma": [10]}, "seed": 3}, registry={}, name="demo"
... )
>>> [p.label for p in study.grid]
['phi0.78_sigma10', 'phi0.8_sigma10']
"""

from __future__ import annotations

import dataclasses
import difflib
import itertools
import math
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from forcespace.errors import DataFormatError, ParameterError
from forcespace.params import Params, require_range

POINT_FIELDS: tuple[str, ...] = ("phi", "sigma")
"""Parameter fields that every state point sets (and a table may not)."""

_TOP_KEYS = ("name", "seed", "grid")
PHI_RANGE = (0.0, 0.9)  # open interval


@dataclasses.dataclass(frozen=True)
class StatePoint:
    """One state point of the grid.

    ``phi`` is the area fraction in (0, 0.9) [-], ``sigma`` the imposed shear stress
    > 0 [sigma0 = F0/(6 pi a^2)].
    """

    phi: float
    sigma: float

    def __post_init__(self) -> None:
        for name in POINT_FIELDS:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(f"grid.{name} must be a number, got {value!r}")
            object.__setattr__(self, name, float(value))
        require_range("grid.phi", self.phi, *PHI_RANGE, lo_open=True, hi_open=True)
        require_range("grid.sigma", self.sigma, 0.0, math.inf, lo_open=True, hi_open=True)

    @property
    def label(self) -> str:
        """A short readable name, e.g. ``phi0.78_sigma10``."""
        return f"phi{self.phi:g}_sigma{self.sigma:g}"

    def to_dict(self) -> dict[str, float]:
        """``{"phi": ..., "sigma": ...}`` (the point's canonical content)."""
        return {"phi": self.phi, "sigma": self.sigma}


@dataclasses.dataclass(frozen=True)
class Study:
    """A validated study: name, grid of state points, seed and stage parameters.

    ``params`` maps a table name (``"simulate"``, ...) to that stage's base
    parameters; use :meth:`params_for` to get a state point's parameters.
    ``replicas`` is the number of independent
    trajectories per state point (``[grid] replicas``): stages of scope ``"replica"``
    (the simulation) run once per replica, in parallel, each with its own seed and
    its share of the point's snapshots, and the per-point stages downstream pool them.
    """

    name: str
    grid: tuple[StatePoint, ...]
    seed: int = 0
    replicas: int = 1
    params: Mapping[str, Params] = dataclasses.field(default_factory=dict)
    source: str = ""

    def __post_init__(self) -> None:
        if not self.grid:
            raise ParameterError("grid must hold at least one state point")
        seen = set()
        for point in self.grid:
            if point in seen:
                raise ParameterError(f"grid: state point {point.label} appears twice")
            seen.add(point)
        object.__setattr__(self, "grid", tuple(self.grid))
        if isinstance(self.replicas, bool) or not isinstance(self.replicas, int):
            raise ParameterError(f"grid.replicas must be an integer, got {self.replicas!r}")
        require_range("grid.replicas", self.replicas, 1, None)
        object.__setattr__(self, "params", dict(self.params))

    def params_for(self, table: str, point: StatePoint | None = None) -> Params:
        """The parameters of table ``table`` at ``point`` (phi, sigma filled in)."""
        if table not in self.params:
            raise ParameterError(f"[{table}]: no such stage table in study {self.name!r}")
        base = self.params[table]
        if point is None or not _takes_point(type(base)):
            return base
        return base.replace(**point.to_dict())


def _takes_point(cls: type[Params]) -> bool:
    names = {f.name for f in dataclasses.fields(cls)}
    return all(name in names for name in POINT_FIELDS)


def _as_list(key: str, value: Any) -> list[Any]:
    if not isinstance(value, list) or not value:
        raise ParameterError(f"{key} must be a non-empty list, got {value!r}")
    return value


def parse_grid(table: Any) -> tuple[StatePoint, ...]:
    """State points of a ``[grid]`` table (``phi`` x ``sigma`` product, or ``points``)."""
    if not isinstance(table, Mapping):
        raise ParameterError("grid must be a table with phi and sigma, or points")
    unknown = sorted(set(table) - {"phi", "sigma", "points", "replicas"})
    if unknown:
        raise ParameterError(
            f"unknown key grid.{unknown[0]}; allowed keys: phi, points, replicas, sigma"
        )
    if "points" in table:
        if "phi" in table or "sigma" in table:
            raise ParameterError("grid: give either points or phi and sigma, not both")
        points = []
        for i, item in enumerate(_as_list("grid.points", table["points"])):
            if not isinstance(item, list) or len(item) != 2:
                raise ParameterError(f"grid.points[{i}] must be [phi, sigma], got {item!r}")
            points.append(StatePoint(*item))
        return tuple(points)
    if "phi" not in table or "sigma" not in table:
        raise ParameterError("grid needs both phi and sigma (lists), or points")
    phis = _as_list("grid.phi", table["phi"])
    sigmas = _as_list("grid.sigma", table["sigma"])
    return tuple(StatePoint(phi, sigma) for phi, sigma in itertools.product(phis, sigmas))


def study_from_mapping(
    data: Mapping[str, Any],
    *,
    registry: Mapping[str, type[Params]] | None = None,
    name: str = "study",
    source: str = "",
) -> Study:
    """Validate a parsed study file (see the module docstring) into a :class:`Study`.

    ``registry`` (study table -> parameter class) defaults to the pipeline's,
    :data:`forcespace.study.pipeline.REGISTRY`; tests pass a toy one
    (:func:`forcespace.study.runner.study_tables` of their stages).
    """
    registry = _pipeline_tables() if registry is None else registry
    unknown = sorted(set(data) - set(_TOP_KEYS) - set(registry))
    if unknown:
        allowed = ", ".join(sorted({*_TOP_KEYS, *registry}))
        raise ParameterError(f"unknown key {unknown[0]}; allowed keys: {allowed}")
    study_name = data.get("name", name)
    if not isinstance(study_name, str) or not study_name:
        raise ParameterError(f"name must be a non-empty string, got {study_name!r}")
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise ParameterError(f"seed must be an integer, got {seed!r}")
    require_range("seed", seed, 0, 2**63 - 1)
    if "grid" not in data:
        raise ParameterError("missing table [grid] (phi and sigma lists, or points)")
    grid = parse_grid(data["grid"])
    replicas = data["grid"].get("replicas", 1)

    params: dict[str, Params] = {}
    for table, cls in registry.items():
        raw = data.get(table, {})
        if not isinstance(raw, Mapping):
            raise ParameterError(f"{table} must be a table of parameters, got {raw!r}")
        params[table] = _build_params(cls, table, raw, grid)
    return Study(
        name=study_name, grid=grid, seed=seed, replicas=replicas, params=params, source=source
    )


def _pipeline_tables() -> Mapping[str, type[Params]]:
    """The paper's pipeline's tables (imported here: the pipeline imports this module)."""
    from forcespace.study.pipeline import REGISTRY

    return REGISTRY


def _build_params(
    cls: type[Params], table: str, raw: Mapping[str, Any], grid: tuple[StatePoint, ...]
) -> Params:
    """Base parameters of one table, validated at every state point if they take one."""
    raw = cls.resolve_aliases(raw, f"{table}.")  # e.g. [mc] sigma_box, the field sigma
    settable = {f.name for f in dataclasses.fields(cls) if f.init}
    if _takes_point(cls):
        settable -= set(POINT_FIELDS)
    unknown = sorted(set(raw) - settable - set(POINT_FIELDS))
    if unknown:
        documented = sorted(cls.documented_key(name) for name in settable)
        close = difflib.get_close_matches(unknown[0], documented, n=1)
        hint = f" (did you mean {close[0]}?)" if close else ""
        allowed = ", ".join(documented)
        raise ParameterError(f"unknown key {table}.{unknown[0]}{hint}; allowed keys: {allowed}")
    if not _takes_point(cls):
        return cls.from_mapping(raw, context=f"{table}.")
    fixed = sorted(set(raw) & set(POINT_FIELDS))
    if fixed:
        raise ParameterError(f"{table}.{fixed[0]} is set by the grid; remove it from [{table}]")
    base = cls.from_mapping({**raw, **grid[0].to_dict()}, context=f"{table}.")
    for point in grid[1:]:
        base.replace(**point.to_dict())  # validates each point's combination
    return base


def load_study(path: str | Path, *, registry: Mapping[str, type[Params]] | None = None) -> Study:
    """Read and validate a study TOML file.

    Raises :class:`DataFormatError` (naming the file and line) for a file that is
    missing, not UTF-8 (the byte offset) or not TOML, and :class:`ParameterError`
    (naming the file and key) for invalid content.
    """
    from forcespace.io.text import read_text

    path = Path(path)
    text = read_text(path, "study file")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise DataFormatError(f"{path}: not valid TOML ({exc})") from exc
    try:
        return study_from_mapping(data, registry=registry, name=path.stem, source=str(path))
    except ParameterError as exc:
        raise ParameterError(f"{path}: {exc}") from exc
