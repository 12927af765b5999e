"""forcespace.tiling."""
