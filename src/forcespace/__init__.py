"""forcespace: the force-space statistical theory of shear thickening, end to end.

The public entry points are imported lazily, so that ``import forcespace`` (and
the CLI) stays fast:

* :func:`simulate` (stage 1), :func:`build_tiling` (2), :func:`pair_correlation` (3),
  :func:`effective_potential` (4), :func:`monte_carlo` (5), :func:`free_energy` (6),
  :func:`flow_diagram` (7).
"""

from __future__ import annotations

import importlib
from typing import Any

from forcespace._version import __version__

_LAZY = {
    "simulate": "forcespace.suspension.run",
    "SuspensionParams": "forcespace.suspension.params",
    "Trajectory": "forcespace.suspension.run",
    "Snapshot": "forcespace.suspension.snapshot",
    "build_tiling": "forcespace.tiling.build",
    "TilingParams": "forcespace.tiling.build",
    "ForceTiling": "forcespace.tiling.build",
    "pair_correlation": "forcespace.correlation.g2",
    "PairCorrelation": "forcespace.correlation.g2",
    "CorrelationParams": "forcespace.correlation.g2",
    "effective_potential": "forcespace.potential.invert",
    "EffectivePotential": "forcespace.potential.invert",
    "PotentialParams": "forcespace.potential.invert",
    "monte_carlo": "forcespace.montecarlo.sample",
    "MonteCarloRun": "forcespace.montecarlo.sample",
    "MonteCarloParams": "forcespace.montecarlo.sample",
    "free_energy": "forcespace.freeenergy.curve",
    "FreeEnergyCurve": "forcespace.freeenergy.curve",
    "FreeEnergyParams": "forcespace.freeenergy.curve",
    "flow_diagram": "forcespace.rheology.diagram",
    "FlowDiagram": "forcespace.rheology.diagram",
    "RheologyParams": "forcespace.rheology.diagram",
}

__all__ = ["__version__", *sorted(_LAZY)]


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'forcespace' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)


def __dir__() -> list[str]:
    return __all__
