"""The (phi, sigma) grid of state points read by ``flow_diagram`` (stage 7).

A study's points (in grid order) go onto the grid by :func:`grid_axes` and
:func:`place_on_grid` (cells without a point stay NaN).

Two file formats, both read into the keyword arguments of ``flow_diagram``:

* ``.csv`` in long format, one state point per row, a header naming the columns
  ``phi, sigma, mu_star`` (required) and any of ``mu_star_err, eta_sim,
  eta_sim_err, mu_sim, mu_sim_err, frictional_fraction, frictional_fraction_err``;
  missing state points become NaN;
* ``.npz`` with arrays ``phi`` (n_phi,), ``sigma`` (n_sigma,) and the others of
  shape (n_phi, n_sigma).

>>> import io
>>> text = "phi,sigma,mu_star\\n0.78,10,0.35\\n0.78,100,0.33\\n0.80,10,0.31\\n0.80,100,0.29\\n"
>>> grid = grid_from_rows(parse_csv(io.StringIO(text), "demo.csv"), "demo.csv")
>>> grid["mu_star"].tolist()
[[0.35, 0.33], [0.31, 0.29]]
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path
from typing import IO

import numpy as np

from forcespace.errors import DataFormatError, ParameterError

REQUIRED = ("phi", "sigma", "mu_star")
OPTIONAL = (
    "mu_star_err",
    "eta_sim",
    "eta_sim_err",
    "mu_sim",
    "mu_sim_err",
    "frictional_fraction",
    "frictional_fraction_err",
)


def parse_csv(handle: IO[str], name: str) -> list[dict[str, float]]:
    """Rows of a long-format CSV as dicts of floats (empty cells are NaN)."""
    reader = csv.DictReader(handle)
    header = [h.strip() for h in (reader.fieldnames or [])]
    for col in REQUIRED:
        if col not in header:
            raise DataFormatError(f"{name}: line 1: missing column {col!r}")
    unknown = [h for h in header if h not in REQUIRED + OPTIONAL]
    if unknown:
        raise DataFormatError(f"{name}: line 1: unknown column {unknown[0]!r}")
    rows = []
    for line, raw in enumerate(reader, start=2):
        row = {}
        for key, value in raw.items():
            text = (value or "").strip()
            try:
                row[key.strip()] = float(text) if text else math.nan
            except ValueError as exc:
                msg = f"{name}: line {line}: {key}={text!r} is not a number"
                raise DataFormatError(msg) from exc
        rows.append(row)
    return rows


def grid_from_rows(rows: list[dict[str, float]], name: str) -> dict[str, np.ndarray]:
    """Pivot long-format rows onto the sorted (phi, sigma) grid."""
    if not rows:
        raise DataFormatError(f"{name}: no state points")
    phi = np.unique([r["phi"] for r in rows])
    sigma = np.unique([r["sigma"] for r in rows])
    cols = [c for c in OPTIONAL if c in rows[0]]
    out = {c: np.full((phi.size, sigma.size), np.nan) for c in ("mu_star", *cols)}
    seen = set()
    for line, r in enumerate(rows, start=2):
        i = int(np.searchsorted(phi, r["phi"]))
        j = int(np.searchsorted(sigma, r["sigma"]))
        if (i, j) in seen:
            raise DataFormatError(f"{name}: line {line}: duplicate state point")
        seen.add((i, j))
        for c in out:
            out[c][i, j] = r.get(c, math.nan)
    out["phi"], out["sigma"] = phi, sigma
    return out


def grid_axes(phi: np.ndarray, sigma: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(phi axis, sigma axis, index (P,) -> flat position) of the points in the product
    of their phi and sigma values; cells without a point stay NaN downstream (a grid
    with a point dropped, e.g. one that shear-jams).

    >>> grid_axes(np.array([0.76, 0.76, 0.8]), np.array([10.0, 100.0, 10.0]))[2].tolist()
    [0, 1, 2]
    """
    phis = np.unique(phi)
    sigmas = np.unique(sigma)
    flat = np.searchsorted(phis, phi) * sigmas.size + np.searchsorted(sigmas, sigma)
    if np.unique(flat).size != flat.size:
        raise ParameterError("rheology: the grid holds the same (phi, sigma) point twice")
    return phis, sigmas, flat


def place_on_grid(
    values: Sequence[float] | np.ndarray, flat: np.ndarray, shape: tuple[int, int]
) -> np.ndarray:
    """(n_phi, n_sigma) grid of per-point ``values`` (P,) at the ``flat`` positions of
    :func:`grid_axes`, NaN where the grid has no point.

    >>> place_on_grid([1.0, 2.0], np.array([0, 3]), (2, 2)).tolist()
    [[1.0, nan], [nan, 2.0]]
    """
    out = np.full(shape[0] * shape[1], np.nan)
    out[flat] = values
    return out.reshape(shape)


def load_grid(path: str | Path) -> dict[str, np.ndarray]:
    """Read a grid file (.csv or .npz) into flow_diagram's keyword arguments."""
    path = Path(path)
    if not path.is_file():
        raise DataFormatError(f"{path}: no such file")
    if path.suffix == ".csv":
        with path.open(newline="") as handle:
            return grid_from_rows(parse_csv(handle, str(path)), str(path))
    if path.suffix == ".npz":
        with np.load(path) as data:
            missing = [k for k in REQUIRED if k not in data]
            if missing:
                raise DataFormatError(f"{path}: missing array {missing[0]!r}")
            names = [k for k in (*REQUIRED, *OPTIONAL) if k in data]
            return {k: np.asarray(data[k], dtype=float) for k in names}
    raise DataFormatError(f"{path}: expected a .csv or .npz grid file")
