"""Stage 1: the dense-suspension simulator (LF_DEM physics in 2D)."""
