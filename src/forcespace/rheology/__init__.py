"""forcespace.rheology."""
