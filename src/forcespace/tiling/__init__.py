"""forcespace.tiling: force tilings of flowing suspensions (stage 2, METHODS.md section 1).

``build_tiling(snapshot, params) -> ForceTiling`` and ``build_tilings`` (one force
scale per state point, decision 7) take any :class:`SnapshotLike`; a state point's
tilings are a :class:`TilingSeries`. Stage 3 reads ``.heights`` and ``.lattice``.
"""

from forcespace.tiling.build import (
    ForceTiling,
    TilingParams,
    build_tiling,
    build_tilings,
    rescale_tiling,
)
from forcespace.tiling.network import SnapshotLike
from forcespace.tiling.series import TilingSeries

__all__ = [
    "ForceTiling",
    "SnapshotLike",
    "TilingParams",
    "TilingSeries",
    "build_tiling",
    "build_tilings",
    "rescale_tiling",
]
