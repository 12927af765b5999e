"""Reader for LF_DEM output of 2D runs: ``par_`` + ``int_`` files -> Snapshots.

Formats (METHODS.md 10, LF_DEM master 00fa7cc0): whitespace-separated text, ``#``
header lines (``# np N``, ``# VF phi``, ``# Lx L``, ``# Ly 0``, ``# Lz L``, a column
legend ``#k: name`` / ``#k-m: name``), then one block per output time starting with
``# cumulated strain : g``, ``# shear disp : d``, ``# shear rate : r``,
``# target stress : s``.

Mapping to forcespace (decision 1): LF_DEM's plane is x-z with x the flow and z the
gradient direction; z becomes y. The angular velocity about LF_DEM's y (the
vorticity axis) is Omega_y = +gamma_dot/2 for pure rotation of the flow, while
forcespace's Omega_z about x-hat cross y-hat = -y_LF is -Omega_y.

Pair forces (METHODS.md 1.6, 10): with the unit normal n from i to j,

    f_(i->j) = (F_ln + F_cn + F_R) n - F_lt - F_ct,

lubrication F_ln n - F_lt, contact F_cn n - F_ct, repulsion F_R n. Branch vectors
come from the ``par_`` positions plus the integer image shift that best matches
n (2 + xi)(a_i + a_j)/2: the rounded normals alone are too coarse.

Sign repair: F_cn is a norm, so an attractive contact (a separating stuck contact
whose dashpot wins) appears repulsive. Then the drag recovered from the pair
forces, b = -B f, misses the Stokes drag d_i = -a_i (U_i - gamma_dot y_i x-hat) by
about 2 F_cn at both particles; flipping the sign of F_cn removes the mismatch.
Contacts are flipped greedily where that cuts the pair's mismatch tenfold.

The sample frames of ``shared/lfdem-sample`` load as (checked on the real files in
``tests/io/test_lfdem.py``)

>>> d = Path("shared/lfdem-sample")
>>> par, int_ = d / "par_D2N500VF0.76_stress10r.dat", d / "int_D2N500VF0.76_stress10r.dat"
>>> run = load_lfdem(par, int_)  # doctest: +SKIP
>>> len(run.snapshots), run.snapshots[0].n_particles  # doctest: +SKIP
(3, 500)
"""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import numpy as np

from forcespace.errors import DataFormatError
from forcespace.geometry.box import PeriodicCell
from forcespace.geometry.lees_edwards import sheared_box_cell, wrap_positions_velocities
from forcespace.io.text import read_text
from forcespace.suspension.snapshot import Snapshot

__all__ = [
    "LfdemHeader",
    "LfdemRun",
    "load_lfdem",
    "read_lfdem",
    "read_lfdem_parameters",
    "read_lfdem_table",
]

_PAR_COLUMNS = 15
_INT_COLUMNS = 16  # column 17 (a viscosity contribution) is optional
_PAR_LEGEND = {1: "index", 2: "radius", 3: "position", 6: "velocity", 9: "angular velocity"}
_INT_LEGEND = {
    1: "label",
    2: "label",
    3: "contact state",
    4: "normal",
    7: "gap",
    8: "lubrication",
    12: "contact force",
    16: "repulsive",
}
_FRAME_KEYS = ("cumulated strain", "shear disp", "shear rate", "target stress")
_LEGEND_RE = re.compile(r"^#\s*(\d+)(?:-(\d+))?\s*:\s*(.*)$")
_KEY_RE = re.compile(r"^#\s*([A-Za-z_]+)\s+(\S+)\s*$")


@dataclasses.dataclass(frozen=True)
class LfdemHeader:
    """The common header of a ``par_`` or ``int_`` file."""

    path: str
    version: str
    n_particles: int
    phi: float
    lx: float
    lz: float
    columns: tuple[str, ...]  # name of each column (vector columns repeated)


@dataclasses.dataclass(frozen=True)
class LfdemRun:
    """The frames of one LF_DEM run with the reader's checks per frame."""

    header: LfdemHeader
    snapshots: tuple[Snapshot, ...]
    n_repaired: tuple[int, ...]  # attractive contacts whose sign was restored
    drag_error: tuple[float, ...]  # median |b_i - d_i| / rms |d|, after repair
    drag_error_max: tuple[float, ...]  # max |b_i - d_i| / rms |d|, after repair


@dataclasses.dataclass
class _Block:
    values: dict[str, float]
    line: int
    rows: list[list[str]]
    lines: list[int]


def _parse(path: Path) -> tuple[LfdemHeader, list[_Block], int]:
    text = read_text(path, "LF_DEM file")
    keys: dict[str, str] = {}
    legend: dict[int, tuple[int, str]] = {}
    version = ""
    blocks: list[_Block] = []
    current: _Block | None = None
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#"):
            body = line[1:].strip()
            if ":" in body and body.split(":")[0].strip() in _FRAME_KEYS:
                name, _, val = body.partition(":")
                name = name.strip()
                try:
                    number = float(val)
                except ValueError:
                    raise DataFormatError(f"{path}:{lineno}: bad value in {line!r}") from None
                if not math.isfinite(number):
                    raise DataFormatError(f"{path}:{lineno}: non-finite value in {line!r}")
                if current is None or current.rows or name in current.values:
                    current = _Block({}, lineno, [], [])
                    blocks.append(current)
                current.values[name] = number
                continue
            if blocks:
                raise DataFormatError(f"{path}:{lineno}: unexpected header line {line!r}")
            m = _LEGEND_RE.match(line)
            if m:
                lo = int(m.group(1))
                hi = int(m.group(2) or lo)
                legend[lo] = (hi, m.group(3).strip().lower())
                continue
            if body.startswith("LF_DEM version"):
                version = body[len("LF_DEM version") :].strip()
                continue
            m = _KEY_RE.match(line)
            if m:
                keys[m.group(1)] = m.group(2)
            continue
        if current is None:
            raise DataFormatError(f"{path}:{lineno}: data line before the first frame header")
        current.rows.append(line.split())
        current.lines.append(lineno)
    header = _header(path, keys, legend, version)
    _check_last_line(header, blocks, text.endswith("\n"))
    previous: _Block | None = None
    for block in blocks:
        missing = [k for k in _FRAME_KEYS if k not in block.values]
        if missing:
            raise DataFormatError(f"{path}:{block.line}: frame header lacks '# {missing[0]} : ...'")
        strain = block.values["cumulated strain"]
        if previous is not None and not strain > previous.values["cumulated strain"]:
            raise DataFormatError(
                f"{path}:{block.line}: cumulated strain {strain:g} does not exceed the previous "
                f"frame's {previous.values['cumulated strain']:g} (line {previous.line}): "
                "a frame repeated or out of order"
            )
        previous = block
    return header, blocks, len(legend)


def _check_last_line(header: LfdemHeader, blocks: list[_Block], newline_at_end: bool) -> None:
    """A last data line cut short (a writer killed mid-line) is reported as truncated.

    It is the file's last line and has fewer columns than the data line before it,
    or, without a final newline, fewer than the column legend names.
    """
    if not blocks or not blocks[-1].rows:
        return
    rows = [row for block in blocks for row in block.rows[-2:]][-2:]
    last, lineno = rows[-1], blocks[-1].lines[-1]
    expected = len(rows[0]) if len(rows) == 2 else len(header.columns)
    if not newline_at_end:
        expected = max(expected, len(header.columns))
    if len(last) < expected:
        raise DataFormatError(
            f"{header.path}:{lineno}: truncated last line ({len(last)} of {expected} columns)"
        )


def _header(path: Path, keys: dict[str, str], legend: dict, version: str) -> LfdemHeader:
    for key in ("np", "Lx", "Lz"):
        if key not in keys:
            raise DataFormatError(f"{path}: header lacks '# {key} ...'")
    try:
        n = int(keys["np"])
        lx, lz = float(keys["Lx"]), float(keys["Lz"])
        ly = float(keys.get("Ly", "0"))
        phi = float(keys.get("VF", "nan"))
    except ValueError as exc:
        raise DataFormatError(f"{path}: malformed header value ({exc})") from None
    if n <= 0 or not (0 < lx < math.inf and 0 < lz < math.inf):
        raise DataFormatError(f"{path}: header gives np={n}, Lx={lx}, Lz={lz}")
    if ly != 0.0:
        raise DataFormatError(f"{path}: Ly={ly}: not a 2D (x-z) run")
    columns: list[str] = []
    for lo in sorted(legend):
        hi, name = legend[lo]
        if lo != len(columns) + 1:
            raise DataFormatError(f"{path}: column legend skips column {len(columns) + 1}")
        columns.extend([name] * (hi - lo + 1))
    return LfdemHeader(str(path), version, n, phi, lx, lz, tuple(columns))


def _check_legend(header: LfdemHeader, expected: dict[int, str], n_min: int) -> None:
    if len(header.columns) < n_min:
        raise DataFormatError(
            f"{header.path}: column legend has {len(header.columns)} columns, need {n_min}"
        )
    for col, word in expected.items():
        if word not in header.columns[col - 1]:
            raise DataFormatError(
                f"{header.path}: column {col} is {header.columns[col - 1]!r}, expected {word!r}"
            )


def _table(header: LfdemHeader, block: _Block, n_min: int) -> np.ndarray:
    """The block's first ``n_min`` columns; a row with fewer columns, more than the
    legend names, a non-numeric or a non-finite entry is an error naming its line."""
    path, n_max = header.path, max(len(header.columns), n_min)
    for row, lineno in zip(block.rows, block.lines):
        if len(row) < n_min:
            raise DataFormatError(f"{path}:{lineno}: {len(row)} columns, expected at least {n_min}")
        if len(row) > n_max:
            raise DataFormatError(
                f"{path}:{lineno}: {len(row)} columns, more than the {n_max} of the column legend"
            )
    try:
        table = np.array([row[:n_min] for row in block.rows], dtype=np.float64)
    except ValueError:
        for row, lineno in zip(block.rows, block.lines):
            try:
                [float(x) for x in row[:n_min]]
            except ValueError:
                raise DataFormatError(f"{path}:{lineno}: non-numeric entry in {row}") from None
        raise  # pragma: no cover
    table = table.reshape(-1, n_min)
    bad = ~np.isfinite(table)
    if bad.any():
        k, col = (int(x[0]) for x in np.nonzero(bad))
        raise DataFormatError(
            f"{path}:{block.lines[k]}: non-finite value {block.rows[k][col]!r} in column "
            f"{col + 1} ({header.columns[col]})"
        )
    return table


def _repair_signs(
    tail: np.ndarray,
    head: np.ndarray,
    fcn: np.ndarray,
    nrm: np.ndarray,
    mismatch: np.ndarray,
    candidates: np.ndarray,
) -> tuple[np.ndarray, int]:
    """Flip F_cn where that removes the drag mismatch (modifies ``mismatch``)."""
    sign = np.ones(fcn.shape[0])
    if candidates.size == 0:
        return sign, 0
    pair_mis = np.hypot(
        np.hypot(*mismatch[tail[candidates]].T), np.hypot(*mismatch[head[candidates]].T)
    )
    order = candidates[np.argsort(-pair_mis)]
    n_flip = 0
    for e in order:
        i, j = tail[e], head[e]
        step = 2.0 * fcn[e] * nrm[e]
        before = float(np.sqrt(np.sum(mismatch[i] ** 2) + np.sum(mismatch[j] ** 2)))
        if before < 1e-4:
            continue
        mi, mj = mismatch[i] - step, mismatch[j] + step
        after = float(np.sqrt(np.sum(mi**2) + np.sum(mj**2)))
        if after < 0.1 * before:
            mismatch[i], mismatch[j] = mi, mj
            sign[e] = -1.0
            n_flip += 1
    return sign, n_flip + _repair_pairs(tail, head, fcn, nrm, mismatch, candidates, sign)


def _repair_pairs(
    tail: np.ndarray,
    head: np.ndarray,
    fcn: np.ndarray,
    nrm: np.ndarray,
    mismatch: np.ndarray,
    candidates: np.ndarray,
    sign: np.ndarray,
) -> int:
    """Flip two attractive contacts of one grain jointly (modifies ``mismatch``, ``sign``).

    With two attractive contacts k-a and k-b, grain k carries both mismatches, so
    neither flip alone cuts the mismatch tenfold; the pair is flipped when that cuts
    the mismatch of grains k, a and b tenfold together.
    """
    left = [int(e) for e in candidates if sign[e] > 0]
    by_grain: dict[int, list[int]] = {}
    for e in left:
        by_grain.setdefault(int(tail[e]), []).append(e)
        by_grain.setdefault(int(head[e]), []).append(e)
    n_flip = 0
    for edges in by_grain.values():
        for x in range(len(edges)):
            for y in range(x + 1, len(edges)):
                e1, e2 = edges[x], edges[y]
                if sign[e1] < 0 or sign[e2] < 0:
                    continue
                grains = sorted({int(tail[e1]), int(head[e1]), int(tail[e2]), int(head[e2])})
                trial = mismatch[grains].copy()
                for e in (e1, e2):
                    step = 2.0 * fcn[e] * nrm[e]
                    trial[grains.index(int(tail[e]))] -= step
                    trial[grains.index(int(head[e]))] += step
                before = float(np.sqrt(np.sum(mismatch[grains] ** 2)))
                if before >= 1e-4 and float(np.sqrt(np.sum(trial**2))) < 0.1 * before:
                    mismatch[grains] = trial
                    sign[e1] = sign[e2] = -1.0
                    n_flip += 2
    return n_flip


def _particle_table(par_h: LfdemHeader, pb: _Block, last: bool) -> np.ndarray:
    """The frame's particle lines, checked: np of them, indices in order, radii positive."""
    n = par_h.n_particles
    par = _table(par_h, pb, _PAR_COLUMNS)
    if last and par.shape[0] < n:
        raise DataFormatError(
            f"{par_h.path}:{pb.lines[-1] if pb.lines else pb.line}: truncated: the file ends "
            f"after {par.shape[0]} of the last frame's {n} particle lines"
        )
    if par.shape[0] != n:
        raise DataFormatError(
            f"{par_h.path}:{pb.line}: frame has {par.shape[0]} particle lines, header np={n}"
        )
    if not np.array_equal(par[:, 0], np.arange(n)):
        bad = int(np.flatnonzero(par[:, 0] != np.arange(n))[0])
        raise DataFormatError(f"{par_h.path}:{pb.lines[bad]}: particle index out of order")
    radii = par[:, 1]
    if np.any(radii <= 0):
        bad = int(np.flatnonzero(radii <= 0)[0])
        raise DataFormatError(f"{par_h.path}:{pb.lines[bad]}: non-positive radius")
    return par


def _pair_labels(
    int_h: LfdemHeader, ib: _Block, table: np.ndarray, n: int
) -> tuple[np.ndarray, np.ndarray]:
    """The pairs' particle labels (i, j) as read, checked: integers in [0, n), i != j."""
    i = table[:, 0].astype(np.int64)
    j = table[:, 1].astype(np.int64)
    bad = (i < 0) | (j < 0) | (i >= n) | (j >= n) | (i == j) | (table[:, 0] != i)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise DataFormatError(f"{int_h.path}:{ib.lines[k]}: bad particle labels {i[k]}, {j[k]}")
    return i, j


def _pair_shifts(
    int_h: LfdemHeader,
    ib: _Block,
    cell: PeriodicCell,
    pos: np.ndarray,
    i: np.ndarray,
    j: np.ndarray,
    approx: np.ndarray,
    dist: np.ndarray,
) -> np.ndarray:
    """The periodic image of j nearest i + ``approx`` (normal times distance), checked.

    The branch vector pos[j] + shift - pos[i] must agree with ``approx`` within
    1e-2 + 1e-3 ``dist`` (the normal and gap are the file's, the positions too).
    """
    shift = np.rint(cell.fractional(approx - pos[j] + pos[i])).astype(np.int64)
    branch = pos[j] + shift @ cell.matrix.T - pos[i]
    miss = np.hypot(*(branch - approx).T)
    if np.any(miss > 1e-2 + 1e-3 * dist):
        k = int(np.argmax(miss))
        raise DataFormatError(
            f"{int_h.path}:{ib.lines[k]}: pair ({i[k]}, {j[k]}) normal and gap disagree with "
            f"the positions by {miss[k]:.3g} a"
        )
    return shift


def _frame(
    par_h: LfdemHeader,
    int_h: LfdemHeader,
    pb: _Block,
    ib: _Block,
    repair: bool,
    last: bool = False,
) -> tuple[Snapshot, int, float, float]:
    n = par_h.n_particles
    par = _particle_table(par_h, pb, last)
    radii = par[:, 1]
    rate = pb.values["shear rate"]
    cell = sheared_box_cell(par_h.lx, par_h.lz, pb.values["shear disp"])
    pos, vel, _ = wrap_positions_velocities(par[:, [2, 4]], par[:, [5, 7]], cell, rate)
    omega = -par[:, 9]
    drag = -radii[:, None] * (vel - np.column_stack([rate * pos[:, 1], np.zeros(n)]))
    drag_torque = -(4.0 / 3.0) * radii**3 * (omega + 0.5 * rate)

    table = _table(int_h, ib, _INT_COLUMNS)
    i, j = _pair_labels(int_h, ib, table, n)
    swap = i > j  # store i < j: reverse the pair (normal and forces change sign)
    sgn = np.where(swap, -1.0, 1.0)[:, None]
    nrm = table[:, [3, 5]] * sgn
    gap = table[:, 6]
    f_ln, f_lt = table[:, 7], table[:, [8, 10]] * sgn
    f_cn, f_ct = table[:, 11], table[:, [12, 14]] * sgn
    f_r = table[:, 15]
    i, j = np.where(swap, j, i), np.where(swap, i, j)
    _check_unique_pairs(int_h.path, ib, i * n + j)
    dist = (2.0 + gap) * (radii[i] + radii[j]) / 2.0
    shift = _pair_shifts(int_h, ib, cell, pos, i, j, nrm * dist[:, None], dist)
    state = table[:, 2].astype(np.int8)
    f_cont = f_cn[:, None] * nrm - f_ct
    f_rep = f_r[:, None] * nrm
    f_lub = f_ln[:, None] * nrm - f_lt
    total = f_cont + f_rep + f_lub
    body = np.zeros((n, 2))
    np.subtract.at(body, j, total)
    np.add.at(body, i, total)
    mismatch = body - drag
    n_rep = 0
    if repair:
        cand = np.flatnonzero((state > 0) & (f_cn > 0))
        sign, n_rep = _repair_signs(i, j, f_cn, nrm, mismatch, cand)
        f_cont = (sign * f_cn)[:, None] * nrm - f_ct
    scale = math.sqrt(float(np.mean(np.sum(drag**2, axis=1)))) or 1.0
    err = np.hypot(*mismatch.T) / scale
    snap = Snapshot(
        positions=pos,
        radii=radii,
        velocities=vel,
        angular_velocities=omega,
        box_size=np.array([par_h.lx, par_h.lz]),
        le_offset=float(cell.a2[0]),
        strain=pb.values["cumulated strain"],
        time=math.nan,
        shear_rate=rate,
        sigma=pb.values["target stress"],
        pair_i=i,
        pair_j=j,
        pair_shift=shift,
        gap=gap,
        contact_state=state,
        force_contact=f_cont,
        force_repulsion=f_rep,
        force_lubrication=f_lub,
        drag_force=drag,
        drag_torque=drag_torque,
    )
    return snap, n_rep, float(np.median(err)), float(np.max(err))


def _check_unique_pairs(path: str, block: _Block, code: np.ndarray) -> None:
    """Each pair appears once per frame: a repeated (i, j), either order, is an error."""
    order = np.argsort(code, kind="stable")
    repeat = np.flatnonzero(code[order][1:] == code[order][:-1])
    if repeat.size:
        k = int(np.argmin(order[repeat + 1]))  # the earliest line that repeats a pair
        first, again = int(order[repeat[k]]), int(order[repeat[k] + 1])
        raise DataFormatError(
            f"{path}:{block.lines[again]}: interaction line repeats the pair of line "
            f"{block.lines[first]}"
        )


def load_lfdem(
    par_path: str | Path, int_path: str | Path, *, repair_signs: bool = True
) -> LfdemRun:
    """Read a 2D LF_DEM run (``par_`` and ``int_`` files, same frames) with checks.

    Raises DataFormatError naming the file and line for a malformed line (too few
    columns or more than the legend names, a non-numeric or non-finite entry), a
    truncated last line or frame, a frame whose strain does not exceed the previous
    one's (a frame repeated), an interaction line repeating a pair, a header mismatch
    (np, Lx, Lz, the column legend) or frames that do not correspond.
    """
    par_h, par_blocks, _ = _parse(Path(par_path))
    int_h, int_blocks, _ = _parse(Path(int_path))
    _check_legend(par_h, _PAR_LEGEND, _PAR_COLUMNS)
    _check_legend(int_h, _INT_LEGEND, _INT_COLUMNS)
    for key in ("n_particles", "lx", "lz"):
        if getattr(par_h, key) != getattr(int_h, key):
            raise DataFormatError(
                f"{int_path}: header {key}={getattr(int_h, key)} differs from "
                f"{par_path} ({getattr(par_h, key)})"
            )
    if len(par_blocks) != len(int_blocks):
        raise DataFormatError(
            f"{par_path} has {len(par_blocks)} frames but {int_path} has {len(int_blocks)}"
        )
    frames = []
    for pb, ib in zip(par_blocks, int_blocks):
        for key in _FRAME_KEYS:
            if pb.values[key] != ib.values[key]:
                raise DataFormatError(
                    f"{int_path}:{ib.line}: frame '{key}' = {ib.values[key]} differs from "
                    f"{par_path}:{pb.line} ({pb.values[key]})"
                )
        frames.append(_frame(par_h, int_h, pb, ib, repair_signs, pb is par_blocks[-1]))
    return LfdemRun(
        header=par_h,
        snapshots=tuple(f[0] for f in frames),
        n_repaired=tuple(f[1] for f in frames),
        drag_error=tuple(f[2] for f in frames),
        drag_error_max=tuple(f[3] for f in frames),
    )


def read_lfdem(par_path: str | Path, int_path: str | Path) -> tuple[Snapshot, ...]:
    """The snapshots of a 2D LF_DEM run (see :func:`load_lfdem` for the checks)."""
    return load_lfdem(par_path, int_path).snapshots


def read_lfdem_parameters(path: str | Path) -> dict[str, str]:
    """An LF_DEM parameter file (``key = value;`` lines, C comments) as a dict of strings."""
    path = Path(path)
    text = read_text(path, "LF_DEM parameter file")
    text = re.sub(r"/\*.*?\*/", lambda m: "\n" * m.group(0).count("\n"), text, flags=re.S)
    out: dict[str, str] = {}
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("//")[0].strip()
        if not line:
            continue
        m = re.fullmatch(r"([A-Za-z_][A-Za-z0-9_]*)\s*=\s*([^;]*);", line)
        if not m:
            raise DataFormatError(f"{path}:{lineno}: expected 'key = value;', got {line!r}")
        out[m.group(1)] = m.group(2).strip()
    return out


def read_lfdem_table(path: str | Path) -> tuple[tuple[str, ...], np.ndarray]:
    """A ``data_`` or ``st_`` time-series file: (column names, (T, C) array)."""
    path = Path(path)
    lines = read_text(path, "LF_DEM table").splitlines()
    legend: dict[int, tuple[int, str]] = {}
    rows: list[list[float]] = []
    width = None
    for lineno, raw in enumerate(lines, start=1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#"):
            m = _LEGEND_RE.match(line)
            if m:
                legend[int(m.group(1))] = (int(m.group(2) or m.group(1)), m.group(3).strip())
            continue
        try:
            row = [float(x) for x in line.split()]
        except ValueError:
            raise DataFormatError(f"{path}:{lineno}: non-numeric entry") from None
        if width is None:
            width = len(row)
        elif len(row) != width:
            raise DataFormatError(f"{path}:{lineno}: {len(row)} columns, expected {width}")
        rows.append(row)
    names: list[str] = []
    for lo in sorted(legend):
        hi, name = legend[lo]
        names.extend([name] * (hi - lo + 1))
    return tuple(names), np.array(rows, dtype=np.float64).reshape(len(rows), width or 0)
