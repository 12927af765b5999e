"""forcespace.montecarlo."""
