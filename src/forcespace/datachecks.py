"""Checks that data read from a file are usable, naming what fails and where.

A NaN or an infinity in stored data (an edited or damaged file, a run that blew
up) would otherwise surface far downstream as a misleading error ("Euler's
relation fails", "the tiling is mis-oriented") or, worse, as a NaN in a summary.
Each check names the dataset and the index of the first bad entry.

>>> require_finite(np.array([[0.0, 1.0], [np.nan, 2.0]]), "traj.h5: positions")
Traceback (most recent call last):
...
forcespace.errors.DataFormatError: traj.h5: positions[1, 0] = nan: non-finite value
"""

from __future__ import annotations

from typing import Any

import numpy as np

from forcespace.errors import DataFormatError

__all__ = ["first_non_finite", "require_finite"]


def first_non_finite(values: Any) -> tuple[int, ...] | None:
    """The index of the first NaN or infinity of ``values`` (C order), else ``None``.

    >>> first_non_finite(np.array([1.0, np.inf])), first_non_finite(np.ones(3))
    ((1,), None)
    """
    data = np.asarray(values)
    if data.dtype.kind not in "fc":
        return None  # integers, booleans, strings: always finite
    bad = ~np.isfinite(data)
    if not bad.any():
        return None
    return tuple(int(x) for x in np.unravel_index(int(np.argmax(bad)), data.shape))


def require_finite(values: Any, what: str) -> None:
    """Raise :class:`DataFormatError` ``"{what}[i, j] = nan: non-finite value"`` if needed."""
    index = first_non_finite(values)
    if index is None:
        return
    data = np.asarray(values)
    where = f"[{', '.join(map(str, index))}]" if index else ""
    raise DataFormatError(f"{what}{where} = {data[index]}: non-finite value")
