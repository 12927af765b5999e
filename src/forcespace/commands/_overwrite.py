"""``--force``: the one rule for a stage command's ``-o`` that already holds a result.

Every stage command (``simulate``, ``tile``, ``correlate``, ``potential``, ``mc``,
``freeenergy``, ``rheology``) refuses, before any work, to overwrite an existing
result at ``-o`` unless ``--force`` is given: an hour's simulation is not lost to
a repeated command line. ``tile -o`` names a folder; it counts as holding a result
when it holds any ``*.h5`` or ``*.csv`` file.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from forcespace.errors import ParameterError

__all__ = ["add_force_argument", "refuse_overwrite"]


def add_force_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--force`` (overwrite an existing result at ``-o``) to a stage command."""
    parser.add_argument(
        "--force", action="store_true", help="overwrite an existing result at -o (default: refuse)"
    )


def refuse_overwrite(path: str | Path, force: bool, *, folder: bool = False) -> None:
    """Raise :class:`ParameterError` naming ``path`` if it holds a result and not ``force``.

    ``folder=True``: ``path`` is an output folder, which holds a result if it has any
    ``*.h5`` or ``*.csv`` file in it.
    """
    if force:
        return
    path = Path(path)
    if folder:
        exists = path.is_dir() and any(
            p.is_file() for pattern in ("*.h5", "*.csv") for p in path.glob(pattern)
        )
        what = "holds results"
    else:
        exists = path.is_file()
        what = "exists"
    if exists:
        raise ParameterError(f"{path}: {what}; give --force to overwrite, or choose another -o")
