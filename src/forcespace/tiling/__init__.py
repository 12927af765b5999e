"""forcespace.tiling: force tilings of flowing suspensions (stage 2, METHODS.md section 1).

``build_tiling(snapshot, params) -> ForceTiling`` and ``build_tilings`` (one force
scale per state point, decision 7). Stage 3 reads ``.heights`` and ``.lattice``.
"""

from forcespace.tiling.build import (
    ForceTiling,
    TilingParams,
    build_tiling,
    build_tilings,
    rescale_tiling,
)

__all__ = ["ForceTiling", "TilingParams", "build_tiling", "build_tilings", "rescale_tiling"]
