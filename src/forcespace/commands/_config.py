"""Reading a stage's parameter table from a TOML file, shared by the stage subcommands."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from forcespace.errors import DataFormatError, ParameterError


def read_stage_table(path: str | Path | None, *names: str) -> dict[str, Any]:
    """The first of the tables ``names`` found in the TOML file ``path``, else its top level.

    ``None`` gives an empty table. Nested tables of the top level are dropped (so a
    study file's other stages do not leak in). Raises :class:`DataFormatError`
    naming the file when it cannot be read or parsed, or when the table is not one.
    """
    if path is None:
        return {}
    path = Path(path)
    try:
        with open(path, "rb") as handle:
            data = tomllib.load(handle)
    except OSError as exc:
        raise DataFormatError(f"{path}: cannot read configuration ({exc.strerror})") from exc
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
    :class:`ParameterError` (a folder that belongs to another study).
    """
    root = Path(root)
    target = root / STUDY_COPY
    text = Path(study_file).read_text(encoding="utf-8")
    if target.is_file():
        if target.read_text(encoding="utf-8") == text:
            return target
        if not replace:
            raise ParameterError(
                f"{target} holds another study; choose another --root or remove that folder"
            )
    root.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(f".{STUDY_COPY}.tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(target)
    return target
