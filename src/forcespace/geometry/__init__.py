"""forcespace.geometry."""
