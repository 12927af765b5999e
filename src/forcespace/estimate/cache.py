"""The cached rates: a small JSON under the user's cache folder, re-measured when stale.

One file per forcespace version, machine and sparse back-end (:func:`rates_path`),
holding :meth:`StageRates.to_json`; cached rates are measured again when the machine's
load per core has changed by more than :data:`MAX_LOAD_CHANGE` since
(:func:`stale_reason`).
"""

from __future__ import annotations

import dataclasses
import os
import platform
from pathlib import Path

from forcespace._version import __version__
from forcespace.estimate.measure import machine_load, measure_rates
from forcespace.estimate.rates import StageRates
from forcespace.progress import ProgressCallback

#: Re-measure cached rates when the 1-minute load per core differs by more than this.
MAX_LOAD_CHANGE = 0.5


def rates_path() -> Path:
    """``$XDG_CACHE_HOME/forcespace/rates-<version>-<machine>-<solver>.json`` (default
    ``~/.cache``; the solver is the simulator's automatic sparse back-end, so installing
    another one means measuring again)."""
    from forcespace.suspension.resistance import resolve_solver

    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    machine = f"{platform.machine()}-{os.cpu_count()}cpu".replace(" ", "_")
    solver = resolve_solver("auto", 2000)
    return base / "forcespace" / f"rates-{__version__}-{machine}-{solver}.json"


@dataclasses.dataclass(frozen=True)
class CachedRates:
    """Rates with how they were obtained: ``status`` is one line for the user (cached or
    measured now, and why), ``measured_now`` whether they were timed in this call."""

    rates: StageRates
    path: Path
    status: str
    measured_now: bool


def stale_reason(
    rates: StageRates,
    load_avg: tuple[float, float, float],
    cores: int,
    max_load_change: float = MAX_LOAD_CHANGE,
) -> str:
    """Why cached ``rates`` do not describe this machine now ('' if they do): no same-run
    reference timings or no recorded load, or a 1-min load per core that differs from the
    recorded one by more than ``max_load_change``."""
    if not rates.timings:
        return "they carry no same-run reference timings (an older forcespace measured them)"
    then = rates.load_per_core
    if then is None:
        return "they record no machine load"
    now = load_avg[0] / cores
    if not abs(now - then) <= max_load_change:
        return (
            f"they were measured at a 1-min load of {then:.2f} per core and it is {now:.2f} "
            f"now (more than {max_load_change:g} apart)"
        )
    return ""


def cached_rates(
    path: str | Path | None = None,
    *,
    remeasure: bool = False,
    max_load_change: float | None = MAX_LOAD_CHANGE,
    progress: ProgressCallback | None = None,
) -> CachedRates:
    """Rates from the cache ``path`` (default :func:`rates_path`), measured and cached if
    absent, if ``remeasure``, or if stale (:func:`stale_reason`; ``max_load_change`` None:
    never stale, the status still says so)."""
    path = rates_path() if path is None else Path(path)
    load_avg, cores = machine_load()
    now = f"{load_avg[0] / cores:.2f}"
    if path.is_file() and not remeasure:
        from forcespace.io.text import read_text

        rates = StageRates.from_json(read_text(path, "rates file"), str(path))
        limit = MAX_LOAD_CHANGE if max_load_change is None else max_load_change
        why = stale_reason(rates, load_avg, cores, limit)
        if not why or max_load_change is None:
            then = "unknown" if rates.load_per_core is None else f"{rates.load_per_core:.2f}"
            used = f"; stale ({why}), used anyway" if why else ""
            status = (
                f"cached rates ({path}), measured {rates.measured} at a 1-min load of {then} "
                f"per core, {now} now{used}"
            )
            return CachedRates(rates, path, status, False)
        status = (
            f"rates measured again (1-min load {now} per core): the cached ones are stale ({why})"
        )
    elif remeasure:
        status = f"rates measured now (1-min load {now} per core), as asked"
    else:
        status = f"rates measured now (1-min load {now} per core): none cached at {path}"
    rates = measure_rates(progress)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp")
        tmp.write_text(rates.to_json(), encoding="utf-8")
        os.replace(tmp, path)
    except OSError:  # a read-only cache only costs a re-measurement next time
        pass
    return CachedRates(rates, path, status, True)


def load_rates(
    path: str | Path | None = None,
    *,
    remeasure: bool = False,
    progress: ProgressCallback | None = None,
    max_load_change: float | None = None,
) -> StageRates:
    """Cached rates from ``path`` (default :func:`rates_path`), measured and cached if absent
    (and, with ``max_load_change``, if stale: :func:`cached_rates`)."""
    return cached_rates(
        path, remeasure=remeasure, max_load_change=max_load_change, progress=progress
    ).rates
