"""Reading a stage's parameter table from a TOML file, shared by the stage subcommands."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from forcespace.errors import DataFormatError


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
