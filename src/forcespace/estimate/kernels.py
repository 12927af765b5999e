"""The reference kernels, timed next to every rate (:mod:`forcespace.estimate.references`).

:class:`_Stepper` runs the simulator and times one factorization and solve of its own
resistance matrix; :class:`_MonteCarloReference` times a fixed Monte Carlo kernel. Both
read the clock as ``forcespace.estimate._clock`` at each call, so that setting it there
(a test's scripted clock, a benchmark's wall clock) takes effect here.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

import forcespace.estimate as _package
from forcespace.estimate.rates import Timing
from forcespace.estimate.references import factor_kernel

_MC_REFERENCE_N, _MC_REFERENCE_SWEEPS = 300, 10


@njit(cache=True)
def _reference_sweeps(x0, moves, width):  # pragma: no cover - compiled
    """The fixed Monte Carlo reference kernel: Metropolis moves of N soft disks.

    u(r) = exp(-r^2 / width^2) at kT = 1 in a unit periodic square, every pair per move
    (N^2 pair terms per sweep); ``moves`` (M, 3) holds each move's particle fraction,
    displacement and acceptance draws. Fixed code, so that it times the machine and
    not forcespace's Monte Carlo (which may get faster). Returns the accepted moves.
    """
    x = x0.copy()
    n = x.shape[0]
    w2 = width * width
    accepted = 0
    for m in range(moves.shape[0]):
        i = min(int(moves[m, 0] * n), n - 1)
        nx = (x[i, 0] + 0.1 * (moves[m, 1] - 0.5)) % 1.0
        ny = (x[i, 1] + 0.1 * (moves[m, 2] - 0.5)) % 1.0
        du = 0.0
        for j in range(n):
            if j == i:
                continue
            dx, dy = x[j, 0] - x[i, 0], x[j, 1] - x[i, 1]
            dx -= round(dx)
            dy -= round(dy)
            ex, ey = x[j, 0] - nx, x[j, 1] - ny
            ex -= round(ex)
            ey -= round(ey)
            du += math.exp(-(ex * ex + ey * ey) / w2) - math.exp(-(dx * dx + dy * dy) / w2)
        if du <= 0.0 or moves[m, 2] < math.exp(-du):
            x[i, 0], x[i, 1] = nx, ny
            accepted += 1
    return accepted


class _MonteCarloReference:
    """:data:`MC_REFERENCE`: :func:`_reference_sweeps`, 300 disks, 10 sweeps, fixed seed."""

    def __init__(self) -> None:
        rng = np.random.default_rng(0)
        self.x0 = rng.random((_MC_REFERENCE_N, 2))
        self.moves = rng.random((_MC_REFERENCE_N * _MC_REFERENCE_SWEEPS, 3))
        _reference_sweeps(self.x0, self.moves[:10], 0.05)  # compile

    def __call__(self) -> float:
        start = _package._clock()
        _reference_sweeps(self.x0, self.moves, 0.05)
        return _package._clock() - start


class _Stepper:
    """A simulation at N particles (phi 0.78, sigma 10), 40 steps from a random start, with
    its reference kernel (:func:`factor_kernel`) on the matrix of its last step.

    The step's cost is the factorization of the Verlet-list pattern, which is already
    dense at a random start, so a short run gives the steady-state cost. Per-step times
    are medians: a Verlet-list rebuild (a new symbolic analysis, about a second at
    N = 2000) comes every few hundred to thousands of steps in steady state but every
    few dozen right after a random start, and would double a short run's mean.
    """

    def __init__(self, n: int, backend: str = "auto", warmup: int = 40) -> None:
        from forcespace.suspension.initial import random_configuration
        from forcespace.suspension.params import SuspensionParams
        from forcespace.suspension.resistance import resolve_solver
        from forcespace.suspension.state import Model
        from forcespace.suspension.step import simulator

        self.model = Model.from_params(SuspensionParams(n_particles=n, phi=0.78, sigma=10.0))
        x, radii, side = random_configuration(n, 0.78, np.random.default_rng(0))
        self.backend = resolve_solver(backend, n)
        self.sim = simulator(self.model, self.backend)
        self.state = self.sim.init(x, radii, (side, side))
        self.last: Any = None  # the last step's Evaluation (its R is the reference's)
        self.kernel = factor_kernel(self.backend, n)
        self._solver: Any = None
        self._pattern: Any = None
        self.steps(warmup)

    def steps(self, count: int) -> float:
        """Median seconds of ``count`` steps."""
        times = []
        for _ in range(count):
            start = _package._clock()
            self.last = self.sim.evaluate(self.state)
            self.state = self.sim.step(self.state, self.last)
            times.append(_package._clock() - start)
        return float(np.median(times))

    def timing(self, count: int, repeats: int) -> Timing:
        """``repeats`` x (``count`` steps, each followed by its reference kernel): each
        repeat's median step and median reference, timed within milliseconds of each
        other (a burst of load lasts longer than a step, so it hits both)."""
        seconds, ref = [], []
        for _ in range(repeats):
            steps, refs = [], []
            for _ in range(count):
                steps.append(self.steps(1))
                refs.append(self.reference(1))
            seconds.append(float(np.median(steps)))
            ref.append(float(np.median(refs)))
        return Timing(self.kernel, tuple(seconds), tuple(ref))

    def reference(self, calls: int = 3, backend: str | None = None) -> float:
        """Median seconds of one factorization + one solve of the last step's matrix."""
        from forcespace.suspension.resistance import CholeskySolver

        backend = self.backend if backend is None else backend
        pattern, data = self.last.system.pattern, self.last.system.matrix
        rhs = np.ones((3 * pattern.n, 2))
        if pattern is not self._pattern or self._solver.backend != backend:
            self._solver = CholeskySolver(pattern, backend)
            self._solver.factor(data)  # the symbolic analysis, outside the timing
            self._pattern = pattern
        times = []
        for _ in range(calls):
            start = _package._clock()
            self._solver.factor(data)
            self._solver.solve(rhs)
            times.append(_package._clock() - start)
        return float(np.median(times))
