"""forcespace.stats."""
