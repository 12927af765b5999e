"""forcespace.freeenergy."""
