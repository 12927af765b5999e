"""The one unit system of forcespace (METHODS.md 00, decision 4; 2.1).

* length: ``a``, the small-particle radius (a = 1);
* force: ``F0``, the repulsion amplitude (F0 = 1);
* viscosity: the solvent viscosity eta0 = 1 enters only through 6 pi eta0, which is
  divided out of every resistance, so the one-body drag of a sphere of radius a_i
  is simply a_i;
* stress: ``sigma0 = F0 / (6 pi a^2)`` (the paper's SI; its main text writes F0/a^2);
* strain rate: ``gamma_dot0 = F0 / (6 pi eta0 a^2)``, so sigma0 = eta0 gamma_dot0;
* time: 1/gamma_dot0.

In code units (lengths in a, forces in F0, rates in gamma_dot0) a stress of
``sigma`` [sigma0] is the force density ``sigma * SIGMA0`` [F0/a^2].

>>> round(SIGMA0, 6)
0.053052
>>> stress_to_code(6 * math.pi)
1.0
"""

from __future__ import annotations

import math

A: float = 1.0
"""Small-particle radius, the length unit [a]."""

F0: float = 1.0
"""Repulsion amplitude, the force unit [F0]."""

ETA0: float = 1.0
"""Solvent viscosity [F0 t / a^2 with t = 1/gamma_dot0 ... in units where 6 pi eta0 = 1]."""

SIGMA0: float = F0 / (6.0 * math.pi * A**2)
"""Stress unit sigma0 = F0/(6 pi a^2), expressed in F0/a^2."""

GAMMA_DOT0: float = 1.0
"""Strain-rate unit gamma_dot0 = F0/(6 pi eta0 a^2) (the time unit is 1/gamma_dot0)."""


def stress_to_code(sigma: float) -> float:
    """Convert a stress in sigma0 to the code's force density F0/a^2."""
    return sigma * SIGMA0
