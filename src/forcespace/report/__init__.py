"""forcespace.report."""
