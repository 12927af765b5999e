"""forcespace.potential: effective pair potentials of the vertex gas (stage 4, METHODS.md 5.1).

* :func:`effective_potential` (``invert``): V = F_c (V2 + V_HC) from a g2 histogram;
* :class:`EffectivePotential` (``model``): the tabulated potential, ``evaluate``,
  ``gradient``, ``kernel_args`` for the njit kernels of ``table``
  (``pair_energy(dx, dy, args)``, ``pair_energy_gradient``, ``args`` a ``TableArgs``);
* analytic test potentials (``analytic``): zero, hard core, Gaussian, hard disk;
"""

from forcespace.potential.analytic import (
    gaussian_potential,
    hard_core_potential,
    hard_disk_potential,
    zero_potential,
)
from forcespace.potential.invert import PotentialParams, effective_potential
from forcespace.potential.model import EffectivePotential, tabulate
from forcespace.potential.table import pair_energy, pair_energy_gradient

__all__ = [
    "EffectivePotential",
    "PotentialParams",
    "effective_potential",
    "gaussian_potential",
    "hard_core_potential",
    "hard_disk_potential",
    "pair_energy",
    "pair_energy_gradient",
    "tabulate",
    "zero_potential",
]
