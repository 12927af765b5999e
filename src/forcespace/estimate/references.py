"""Reference kernels' quiet times, and rates normalised by them.

Every rate is timed next to a reference kernel (:func:`factor_kernel` for the
simulation step, :data:`MC_REFERENCE` for the other stages), so a slowdown that hits
both cancels in their ratio; :class:`References` holds each kernel's time on a quiet
machine, and :func:`quiet_rates` turns same-run ratios into quiet-machine rates.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from forcespace.estimate.rates import StageRates, from_json_text, json_text

CLOCK_NAME = "process CPU time"
"""What every timing measures (:data:`forcespace.estimate._clock`)."""

#: The Monte Carlo reference kernel (300 disks, 10 sweeps: :mod:`forcespace.estimate.kernels`).
MC_REFERENCE = "mc_sweeps"

#: LF_DEM's seconds per step (METHODS.md 10: one core of this project's machine kind,
#: OpenBLAS CHOLMOD).
LFDEM_STEP_S = {500: 6.5e-3, 2000: 45.7e-3}


def factor_kernel(backend: str, n_particles: int) -> str:
    """Name of the simulator's reference kernel: one numeric factorization of the
    resistance matrix of ``n_particles`` (phi 0.78, sigma 10, after 40 steps from a random
    start) with ``backend`` plus one solve of two right-hand sides, as in every step."""
    return f"factor:{backend}:N{n_particles}"


@dataclasses.dataclass(frozen=True)
class References:
    """Quiet times of the reference kernels on one machine kind, and LF_DEM's step there.

    ``kernels[name]`` is the quiet time [s] (the minimum over ``repeats``; ``spread[name]``
    the median and maximum), ``lfdem_step_s[N]`` LF_DEM's seconds per step at N particles
    (METHODS.md 10: one core, OpenBLAS CHOLMOD), ``load_avg`` the load averages and
    ``how`` the circumstances of the measurement (``benchmarks/bench_estimate_load.py
    --write-references``).
    """

    kernels: dict[str, float]
    lfdem_step_s: dict[int, float]
    machine: str = ""
    measured: str = ""
    load_avg: tuple[float, float, float] | None = None
    cores: int | None = None
    clock: str = CLOCK_NAME
    repeats: int = 0
    spread: dict[str, tuple[float, float]] = dataclasses.field(default_factory=dict)
    how: str = ""

    def lfdem_ratio(self, backend: str, n_particles: int) -> float | None:
        """LF_DEM's step at ``n_particles`` over the quiet factor kernel (None if unmeasured)."""
        ref = self.kernels.get(factor_kernel(backend, n_particles))
        lf = self.lfdem_step_s.get(n_particles)
        return None if ref is None or lf is None else lf / ref

    def to_json(self) -> str:
        """JSON text."""
        return json_text(self)

    @classmethod
    def from_json(cls, text: str, source: str = "references") -> References:
        """From :meth:`to_json` text; DataFormatError naming ``source`` if malformed."""

        def convert(data: dict[str, Any]) -> None:
            data["kernels"] = {str(k): float(v) for k, v in data["kernels"].items()}
            data["lfdem_step_s"] = {int(k): float(v) for k, v in data["lfdem_step_s"].items()}
            data["spread"] = {k: tuple(map(float, v)) for k, v in data.get("spread", {}).items()}

        return from_json_text(cls, text, source, "references", convert)


def references_path() -> Path:
    """The package's references (``forcespace/data/estimate_references.json``)."""
    return Path(__file__).parent.parent / "data" / "estimate_references.json"


def load_references(path: str | Path | None = None) -> References | None:
    """The quiet reference times (default :func:`references_path`); None if there are none."""
    path = references_path() if path is None else Path(path)
    if not path.is_file():
        return None
    return References.from_json(path.read_text(encoding="utf-8"), str(path))


def quiet_rates(rates: StageRates, references: References | None) -> tuple[StageRates, list[str]]:
    """Each timed rate as (its same-run ratio to its reference) x (the reference's quiet time).

    rate_quiet = median_k(rate_k / reference_k) * reference_quiet: a slowdown that hits a
    rate and its reference alike (they are timed back to back) cancels. Rates without a
    timing or a quiet reference stay as timed; the lines say what was done. The same
    ``rates`` object comes back when nothing was normalised.
    """
    if not rates.timings:
        return rates, [
            "rates as timed: no same-run reference timings (measured by an older forcespace; "
            "--remeasure)"
        ]
    if references is None:
        return rates, ["rates as timed: no quiet reference times (forcespace/data)"]
    changes: dict[str, float] = {}
    missing = []
    for name, t in rates.timings.items():
        quiet = references.kernels.get(t.kernel)
        if quiet is None:
            missing.append(t.kernel)
        else:
            changes[name] = t.ratio * quiet
    lines = []
    if changes:
        kernels = sorted({rates.timings[n].kernel for n in changes})
        lines.append(
            f"normalised: each rate = its median ratio to a reference kernel timed in the same "
            f"run x that kernel's quiet time ({', '.join(kernels)}; measured {references.measured}"
            f" on {references.machine}, {references.clock})"
        )
    if missing:
        lines.append(
            f"as timed (no quiet time for {', '.join(sorted(set(missing)))}): "
            + ", ".join(n for n, t in rates.timings.items() if t.kernel in missing)
        )
    if not changes:
        return rates, lines
    return dataclasses.replace(rates, **changes), lines


def _lfdem_step_lines(rates: StageRates, references: References | None) -> list[str]:
    """The simulation step against LF_DEM's, from the same-run reference only."""
    t = rates.timings.get("simulate_step_large_s")
    if t is None or references is None:
        return []
    backend = t.kernel.split(":")[1]
    ratio = references.lfdem_ratio(backend, rates.n_large)
    if ratio is None:
        return []
    quiet = references.kernels[t.kernel]
    lfdem_ms = 1e3 * references.lfdem_step_s[rates.n_large]
    return [
        f"step at N = {rates.n_large}: {t.ratio:.3g} x its same-run reference ({t.kernel}, "
        f"{1e3 * t.reference_median:.3g} ms here); LF_DEM's {lfdem_ms:.3g} ms "
        f"step is {ratio:.3g} x that reference on a quiet machine ({1e3 * quiet:.3g} ms): "
        f"forcespace's step is {t.ratio / ratio:.2g} x LF_DEM's"
    ]
