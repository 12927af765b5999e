"""Progress reporting without printing: computations take an optional callback.

A long computation calls ``progress(done, total, info)`` now and then, where
``done`` and ``total`` count its own units of work (steps, frames, sweeps) and
``info`` is a short human-readable status (e.g. ``"strain 1.20, eta_r 35.2"``).
The CLI turns the calls into a tqdm bar; libraries pass ``None`` (no reporting).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

ProgressCallback = Callable[[int, int, str], None]
"""Signature of a progress callback: ``(done, total, info) -> None``."""


def report(progress: ProgressCallback | None, done: int, total: int, info: str = "") -> None:
    """Call ``progress`` if one was given."""
    if progress is not None:
        progress(done, total, info)


def tqdm_progress(desc: str = "", **kwargs: Any) -> tuple[ProgressCallback, Callable[[], None]]:
    """A (callback, close) pair drawing a tqdm bar on stderr."""
    from tqdm import tqdm

    bar = tqdm(total=0, desc=desc, dynamic_ncols=True, **kwargs)

    def callback(done: int, total: int, info: str = "") -> None:
        if bar.total != total:
            bar.total = total
        bar.n = done
        if info:
            bar.set_postfix_str(info, refresh=False)
        bar.refresh()

    return callback, bar.close
