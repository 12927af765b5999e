"""forcespace.correlation."""
