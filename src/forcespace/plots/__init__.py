"""forcespace.plots."""
