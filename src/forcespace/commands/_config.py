"""Reading a stage's parameter table from a TOML file, shared by the stage subcommands."""

from __future__ import annotations

import os
import tomllib
from pathlib import Path
from typing import Any

from forcespace.errors import DataFormatError, ParameterError
from forcespace.io.text import read_text


def read_stage_table(path: str | Path | None, *names: str) -> dict[str, Any]:
    """The first of the tables ``names`` found in the TOML file ``path``, else its top level.

    ``None`` gives an empty table. Nested tables of the top level are dropped (so a
    study file's other stages do not leak in). Raises :class:`DataFormatError`
    naming the file when it cannot be read, is not UTF-8 (the byte offset) or not
    TOML, or when the table is not one.
    """
    if path is None:
        return {}
    path = Path(path)
    text = read_text(path, "configuration")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise DataFormatError(f"{path}: invalid TOML ({exc})") from exc
    for name in names:
        if name in data:
            table = data[name]
            if not isinstance(table, dict):
                raise DataFormatError(f"{path}: [{name}] must be a table")
            return dict(table)
    return {k: v for k, v in data.items() if not isinstance(v, dict)}


STUDY_COPY = "study.toml"
"""The name of the study file kept in a study's root (what ``forcespace report`` reads)."""


def keep_study_file(study_file: str | Path, root: str | Path, *, replace: bool = True) -> Path:
    """Copy ``study_file`` to ``<root>/study.toml`` atomically and return that path.

    If a different study file is already there, ``replace=True`` overwrites it (a
    study edited and run again in the same root) and ``replace=False`` raises
    :class:`ParameterError` (a folder that belongs to another study), unless the two
    differ only in comments and layout (the same TOML tables: e.g. the built-in demo's
    file after an upgrade that only reworded its comments), which is replaced.
    """
    root = Path(root)
    target = root / STUDY_COPY
    text = Path(study_file).read_text(encoding="utf-8")
    if target.is_file():
        old = target.read_text(encoding="utf-8")
        if old == text:
            return target
        if not replace and not _same_tables(old, text):
            raise ParameterError(
                f"{target} holds another study; choose another --root or remove that folder"
            )
    root.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(f".{STUDY_COPY}.tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(target)
    return target


def _same_tables(a: str, b: str) -> bool:
    """Whether two TOML texts hold the same data (False if either does not parse)."""
    try:
        return tomllib.loads(a) == tomllib.loads(b)
    except tomllib.TOMLDecodeError:
        return False


def check_output(path: str | Path, *, folder: bool = False) -> Path:
    """Refuse, before any work, an output path that cannot be written; return it.

    ``folder=False``: ``path`` is a result file (written to a temporary name beside it,
    then renamed), so it must not be a folder and its nearest existing parent must be
    a writable folder. ``folder=True``: ``path`` is a folder (``tile -o``, ``run
    --root``), which must not exist as a file. A parent that exists as a file, or a
    folder without write permission, is a :class:`ParameterError` naming the path.
    """
    path = Path(path)
    if folder:
        if path.exists() and not path.is_dir():
            raise ParameterError(f"{path}: cannot write results there: it is a file, not a folder")
    elif path.is_dir():
        raise ParameterError(f"{path}: cannot write the result: it is a folder, not a file")
    parent = path if folder else path.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise ParameterError(f"{path}: cannot write there: {parent} is a file, not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ParameterError(f"{path}: cannot write there: permission denied on {parent}")
    return path


BAR_FORMAT = "{desc}: {n_fmt}/{total_fmt} tasks [{elapsed}{postfix}]"
"""The study runs' progress bar: tasks done and time elapsed, no rate extrapolation.

The bar counts tasks, whose costs differ by orders of magnitude (a simulation
against its summary), so tqdm's remaining-time guess from the first tasks was off
by a factor of 15 on the demo; the expected wall time comes from the measured rates
instead (:func:`starting_line`).
"""


def starting_line(study: Any, n_done: int, n_tasks: int, workers: int | None) -> str:
    """What a study run does before its first task reports (the progress bar's first text).

    A first run spends a minute or more starting the workers and compiling the numba
    kernels (measured: 35 s before the first step of one simulation on a loaded
    2-core machine, 1.6 s once compiled), so the line says so; with measured rates
    cached (``forcespace estimate``) and nothing done yet, it also gives the expected
    wall time of the whole study.
    """
    if n_done == n_tasks:
        return "nothing to compute"
    if workers:
        n_workers = workers
    elif hasattr(os, "sched_getaffinity"):
        n_workers = len(os.sched_getaffinity(0))
    else:  # pragma: no cover - not Linux
        n_workers = os.cpu_count() or 1
    line = (
        f"starting {n_tasks - n_done} tasks (a first run compiles the numba kernels: "
        "a minute or more)"
    )
    if n_done:
        return line
    try:
        from forcespace.estimate import estimate_study, load_rates, rates_path

        if not rates_path().is_file():
            return line + "; `forcespace estimate` predicts the wall time"
        minutes = 60.0 * estimate_study(study, load_rates()).wall_hours(n_workers)
    except Exception:  # an estimate is a courtesy: never let it stop the run
        return line
    return line + f"; expected about {minutes:.0f} min on {n_workers} workers"
