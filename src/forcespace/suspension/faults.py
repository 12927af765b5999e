"""Numerical faults that end a stage-1 run: shear jamming and overlaps past the contact model.

**Shear jamming** (stress control). A run under a positive imposed stress whose
strain stops advancing, creeps, or drifts backwards would otherwise run on for ever:
the adaptive step keeps moving the rattlers while the strain, gamma_dot dt per step,
goes nowhere. :class:`FlowWatch` follows the strain against the simulated time and
ends such a run with :class:`~forcespace.errors.ShearJammedError` when either

(a) **stalled**: since the last *mark* (strain gamma_m at time t_m; a new mark is set
    each time the strain has advanced by ``min_advance`` past the previous one), the
    strain has not advanced by ``min_advance`` although, at the run's own mean rate
    up to the mark, gamma_bar = gamma_m / t_m (the first step's rate before the first
    mark), it would have sheared ``expected_strain``::

        gamma - gamma_m < min_advance   while   gamma_bar (t - t_m) >= expected_strain,

    and at least ``min_steps`` steps were taken since the mark (so that one long
    adaptive step of the implicit springs, which grows as the packing stops, is not
    enough alone),

    i.e. the mean rate since the mark fell below (min_advance / expected_strain)
    gamma_bar (by default a hundredth of the run's own mean rate, for as long as the run
    would have taken to shear one strain unit). The criterion is relative: it needs no
    viscosity scale, and a stall or a backflow that recovers within a fraction of a
    strain unit (seen at (0.80, 100), N = 40: about 0.3 strain units of expected flow
    with no net strain, then flowing again) does not trip it;
(b) **no net strain**: over a window of ``window_steps`` steps the strain did not
    advance by ``min_net_strain`` (it fell, or stood still); a backstop for a state
    in which the simulated time itself barely advances.

The wall time since the mark is in the message; it enters no criterion, so whether a
run jams does not depend on the machine.

**Overlaps**: the spring-dashpot contact holds for overlaps of a few per cent of a.
:func:`check_overlap` ends a run whose largest overlap passes ``overlap_error_factor``
times ``max_overlap`` with :class:`~forcespace.errors.ContactOverlapError`, naming k_n
and suggesting the stiffness that would bring the overlap back to ``max_overlap``: the
linear spring's overlap scales as F / k_n, so k_n,needed ~ k_n delta / delta_target.

>>> watch = FlowWatch.start(strain=0.0, time=0.0, step=0, rate=1.0)
>>> watch = watch.update(strain=0.5, time=0.5, step=500)  # flowing: a new mark
>>> watch.strain_mark
0.5
>>> watch.update(strain=0.5, time=1.6, step=800)
Traceback (most recent call last):
...
forcespace.errors.ShearJammedError: shear jammed at strain 0.5000 (step 800, t = 1.6): ...
>>> suggested_kn(2000.0, overlap=0.3, target=0.03)
20000.0
"""

from __future__ import annotations

import dataclasses
import math
import time as _time

from forcespace.errors import ContactOverlapError, ShearJammedError

__all__ = [
    "JAM_EXPECTED_STRAIN",
    "JAM_MIN_ADVANCE",
    "JAM_MIN_NET_STRAIN",
    "JAM_MIN_STEPS",
    "JAM_WINDOW_STEPS",
    "OVERLAP_ERROR_FACTOR",
    "FlowWatch",
    "check_overlap",
    "suggested_kn",
]

#: (a) expected strain at the run's mean rate over which ``JAM_MIN_ADVANCE`` must be made.
JAM_EXPECTED_STRAIN = 1.0
#: (a) strain advance that sets a new mark (a hundredth of the expected strain).
JAM_MIN_ADVANCE = 0.01
#: (a) fewest steps since the mark before a stall is called.
JAM_MIN_STEPS = 200
#: (b) steps of the no-net-strain window and the net strain it must make.
JAM_WINDOW_STEPS = 20_000
JAM_MIN_NET_STRAIN = 1e-6
#: An overlap above this many times ``max_overlap`` ends the run (k_n far too small).
OVERLAP_ERROR_FACTOR = 5.0


@dataclasses.dataclass(frozen=True)
class FlowWatch:
    """The shear-jam detector's marks (module docstring); a frozen value, renewed on advance.

    ``strain_mark``, ``time_mark`` [1/gamma_dot0], ``step_mark``: the last mark;
    ``rate_ref`` [gamma_dot0]: gamma_bar, the reference rate of criterion (a);
    ``strain_window``, ``step_window``: the start of the current window of (b);
    ``wall_mark``: ``time.monotonic()`` at the mark (for the message only).
    """

    strain_mark: float
    time_mark: float
    step_mark: int
    rate_ref: float
    strain_window: float
    step_window: int
    wall_mark: float
    expected_strain: float = JAM_EXPECTED_STRAIN
    min_advance: float = JAM_MIN_ADVANCE
    min_steps: int = JAM_MIN_STEPS
    window_steps: int = JAM_WINDOW_STEPS
    min_net_strain: float = JAM_MIN_NET_STRAIN

    @classmethod
    def start(
        cls, strain: float, time: float, step: int, rate: float, **limits: float
    ) -> FlowWatch:
        """The watch of a run at (strain, time, step) whose current shear rate is ``rate``.

        Before the first mark the reference rate is the run's mean rate so far
        (strain / time), or ``rate`` at the very start (a run from rest).
        """
        ref = strain / time if time > 0 and strain > 0 else rate
        return cls(
            strain_mark=float(strain),
            time_mark=float(time),
            step_mark=int(step),
            rate_ref=float(ref),
            strain_window=float(strain),
            step_window=int(step),
            wall_mark=_time.monotonic(),
            **limits,
        )

    def update(self, strain: float, time: float, step: int) -> FlowWatch:
        """The watch after a step to (strain, time, step); raises ShearJammedError."""
        watch = self
        if strain >= self.strain_mark + self.min_advance:  # flowing: a new mark
            ref = strain / time if time > 0 else self.rate_ref
            watch = dataclasses.replace(
                self,
                strain_mark=strain,
                time_mark=time,
                step_mark=step,
                rate_ref=ref,
                wall_mark=_time.monotonic(),
            )
        elif (
            self.rate_ref > 0
            and self.rate_ref * (time - self.time_mark) >= self.expected_strain
            and step - self.step_mark >= self.min_steps
        ):
            self._jammed(
                strain,
                time,
                step,
                f"the strain advanced {strain - self.strain_mark:.3g} since strain "
                f"{self.strain_mark:.4f} (t = {self.time_mark:.4g}, step {self.step_mark}), "
                f"where the run's mean rate {self.rate_ref:.3g} would have sheared "
                f"{self.rate_ref * (time - self.time_mark):.3g}",
            )
        if step - watch.step_window >= self.window_steps:
            if strain - watch.strain_window < self.min_net_strain:
                self._jammed(
                    strain,
                    time,
                    step,
                    f"the net strain over the last {step - watch.step_window} steps was "
                    f"{strain - watch.strain_window:.3g}",
                )
            watch = dataclasses.replace(watch, strain_window=strain, step_window=step)
        return watch

    def _jammed(self, strain: float, time: float, step: int, why: str) -> None:
        wall = _time.monotonic() - self.wall_mark
        raise ShearJammedError(
            f"shear jammed at strain {strain:.4f} (step {step}, t = {time:.4g}): {why} "
            f"({wall:.0f} s of wall time since the mark); the imposed stress no longer "
            "shears the packing at this (phi, sigma, N)"
        )


def suggested_kn(kn: float, overlap: float, target: float) -> float:
    """k_n [F0/a] that would bring ``overlap`` [a] to ``target`` [a]: kn overlap / target,
    rounded to two significant figures (a suggestion, not a fit)."""
    value = kn * overlap / target
    digits = 1 - math.floor(math.log10(value))
    return float(round(value, digits))


def check_overlap(
    overlap: float,
    max_overlap: float,
    kn: float,
    strain: float,
    factor: float = OVERLAP_ERROR_FACTOR,
) -> None:
    """Raise ContactOverlapError if ``overlap`` > ``factor`` x ``max_overlap`` (both [a])."""
    if overlap > factor * max_overlap or not math.isfinite(overlap):
        hint = (
            f"raise kn to about {suggested_kn(kn, overlap, max_overlap):.3g} F0/a "
            f"(kn x overlap / max_overlap)"
            if math.isfinite(overlap)
            else "raise kn or lower disp_max"
        )
        raise ContactOverlapError(
            f"largest overlap {overlap:.4g} a at strain {strain:.4f} is past the contact "
            f"model's validity ({factor:g} x max_overlap = {factor * max_overlap:.3g} a): "
            f"kn={kn:.4g} F0/a is far too small; {hint}"
        )
