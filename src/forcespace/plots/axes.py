"""The one helper every plot module shares: draw on the caller's axes or on new ones."""

from __future__ import annotations

from typing import Any


def axes_or_new(ax: Any = None, figsize: tuple[float, float] | None = None) -> Any:
    """``ax`` itself, or the axes of a new figure (of ``figsize`` [in], matplotlib's
    default if None) when ``ax`` is None; matplotlib is imported only then.

    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> ax = axes_or_new(figsize=(3.0, 2.0))
    >>> axes_or_new(ax) is ax, ax.figure.get_size_inches().tolist()
    (True, [3.0, 2.0])
    """
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    return plt.figure(figsize=figsize).add_subplot()
