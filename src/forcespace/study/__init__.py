"""forcespace.study."""
