"""forcespace.potential."""
