"""Per-core rates of every stage, their repeated timings, and how they scale with N.

:class:`StageRates` holds the seconds per unit of work measured on one machine
(:func:`forcespace.estimate.measure_rates`); each rate's :class:`Timing` holds its
repeats and those of its reference kernel, timed back to back.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

from forcespace._version import __version__
from forcespace.errors import DataFormatError, ParameterError

T = TypeVar("T")

N_V_PER_PARTICLE = 1.45
"""Physical vertices per particle (LF_DEM frames: 1.33-1.48, METHODS.md 10)."""

#: The paper's N, at which the simulation step and the vertex stages are also timed.
N_LARGE = 2000

SIMULATE_EXPONENT = 1.2
PAPER_EVAL_N_V = 1024  # size at which the paper estimator's energy evaluation is timed
TILE_EXPONENT = 1.1
PAIR_EXPONENT = 2.0


def _power_law(
    small: float,
    n_small: float,
    large: float | None,
    n_large: float,
    n: float,
    exponent: float,
) -> float:
    """A rate measured at ``n_small`` scaled to ``n`` by the power law through the one at
    ``n_large`` where measured, else by ``exponent``."""
    if large is not None and n_large != n_small:
        exponent = math.log(large / small) / math.log(n_large / n_small)
    return small * (n / n_small) ** exponent


@dataclasses.dataclass(frozen=True)
class StageRates:
    """Per-core rates measured on one machine (see the :mod:`forcespace.estimate` docstring) [s]."""

    simulate_step_s: float
    n_ref: int
    tile_frame_s: float
    correlate_frame_s: float
    n_v_ref: int
    potential_s: float
    mc_sweep_s: float
    energy_eval_s: float
    energy_eval_n_v: int = 300  # N_v of the uniform configurations behind energy_eval_s
    simulate_step_large_s: float | None = None  # seconds per step at n_large particles
    n_large: int = 2000  # N_LARGE
    # the same at the physical N_v of n_large particles (N_V_PER_PARTICLE n_large)
    correlate_frame_large_s: float | None = None
    mc_sweep_large_s: float | None = None
    n_v_large: int = 2900
    machine: str = ""
    forcespace_version: str = __version__
    measured: str = ""
    # per rate field: its repeats and those of its reference kernel (:class:`Timing`)
    timings: dict[str, Timing] = dataclasses.field(default_factory=dict)
    load_avg: tuple[float, float, float] | None = None  # os.getloadavg() before measuring
    cores: int | None = None  # os.cpu_count() then
    clock: str = ""  # what the timings measure (CLOCK_NAME)

    @property
    def load_per_core(self) -> float | None:
        """The 1-minute load average per core when the rates were measured."""
        if self.load_avg is None or not self.cores:
            return None
        return self.load_avg[0] / self.cores

    def timing_lines(self) -> list[str]:
        """One line per timed rate: median [min-max] of the repeats, and its reference's."""
        out = []
        for name, t in self.timings.items():
            lo, hi = t.spread
            rlo, rhi = t.reference_spread
            out.append(
                f"{name:<24s} {t.median:.3g} s [{lo:.3g}-{hi:.3g}] against {t.kernel} "
                f"{t.reference_median:.3g} s [{rlo:.3g}-{rhi:.3g}]: ratio {t.ratio:.3g} "
                f"({len(t.seconds)} repeats)"
            )
        return out

    def simulate_step(self, n_particles: int) -> float:
        """Seconds per time step at ``n_particles`` (the :mod:`forcespace.estimate` docstring)."""
        return _power_law(
            self.simulate_step_s, self.n_ref, self.simulate_step_large_s, self.n_large,
            n_particles, SIMULATE_EXPONENT,
        )  # fmt: skip

    def correlate_frame(self, n_v: float) -> float:
        """Seconds per g2 frame of ``n_v`` vertices."""
        return _power_law(
            self.correlate_frame_s, self.n_v_ref, self.correlate_frame_large_s, self.n_v_large,
            n_v, PAIR_EXPONENT,
        )  # fmt: skip

    def mc_sweep(self, n_v: float) -> float:
        """Seconds per Monte Carlo sweep of ``n_v`` vertices."""
        return _power_law(
            self.mc_sweep_s, self.n_v_ref, self.mc_sweep_large_s, self.n_v_large, n_v,
            PAIR_EXPONENT,
        )  # fmt: skip

    def to_json(self) -> str:
        """JSON text of the rates."""
        return json_text(self)

    @classmethod
    def from_json(cls, text: str, source: str = "rates") -> StageRates:
        """Rates from :meth:`to_json` text; DataFormatError naming ``source`` if malformed."""

        def convert(data: dict[str, Any]) -> None:
            data["timings"] = {k: Timing.from_dict(v) for k, v in data.get("timings", {}).items()}

        return from_json_text(cls, text, source, "rates", convert)


@dataclasses.dataclass(frozen=True)
class Timing:
    """Repeated timings of one rate and of its reference kernel, back to back in one run.

    ``seconds[k]`` is the rate in repeat k [s per unit], ``reference_s[k]`` the reference
    kernel ``kernel`` timed right before or after it [s]. A uniform slowdown (another
    process on the core, a lower clock) scales both, so their ratio carries over.

    >>> t = Timing("mc_sweeps", (2.0, 4.0, 2.2), (1.0, 2.0, 1.0))
    >>> t.median, t.spread, t.ratio
    (2.2, (2.0, 4.0), 2.0)
    """

    kernel: str
    seconds: tuple[float, ...]
    reference_s: tuple[float, ...]

    def __post_init__(self) -> None:
        if not self.seconds or len(self.seconds) != len(self.reference_s):
            raise ParameterError(
                f"timing of {self.kernel}: {len(self.seconds)} rates and "
                f"{len(self.reference_s)} references (need as many, at least one)"
            )
        if min(self.reference_s) <= 0:
            raise ParameterError(f"timing of {self.kernel}: a reference took no time")

    @property
    def median(self) -> float:
        """Median of the repeats [s]."""
        return float(np.median(self.seconds))

    @property
    def spread(self) -> tuple[float, float]:
        """(min, max) of the repeats [s]."""
        return float(min(self.seconds)), float(max(self.seconds))

    @property
    def reference_median(self) -> float:
        """Median of the reference kernel's repeats [s]."""
        return float(np.median(self.reference_s))

    @property
    def reference_spread(self) -> tuple[float, float]:
        """(min, max) of the reference kernel's repeats [s]."""
        return float(min(self.reference_s)), float(max(self.reference_s))

    @property
    def ratio(self) -> float:
        """Median over the repeats of rate / reference (each pair timed back to back)."""
        return float(np.median(np.divide(self.seconds, self.reference_s)))

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Timing:
        """From :func:`dataclasses.asdict` (JSON lists become tuples)."""
        return cls(
            str(data["kernel"]),
            tuple(float(v) for v in data["seconds"]),
            tuple(float(v) for v in data["reference_s"]),
        )


def json_text(value: Any) -> str:
    """JSON text of a dataclass (the format of the rates and references files)."""
    return json.dumps(dataclasses.asdict(value), indent=1, sort_keys=True)


def from_json_text(
    cls: Callable[..., T],
    text: str,
    source: str,
    what: str,
    convert: Callable[[dict[str, Any]], None],
) -> T:
    """``cls(**data)`` of :func:`json_text` ``text``, once ``convert(data)`` has turned its
    JSON values back into the fields' types (and ``load_avg``, if any, into a tuple);
    DataFormatError naming ``source`` and ``what`` file it is if malformed."""
    try:
        data = json.loads(text)
        convert(data)
        if data.get("load_avg") is not None:
            data["load_avg"] = tuple(float(v) for v in data["load_avg"])
        return cls(**data)
    except (ValueError, TypeError, KeyError, AttributeError) as exc:
        raise DataFormatError(f"{source}: malformed {what} file ({exc})") from exc
