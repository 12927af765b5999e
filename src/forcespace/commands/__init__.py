"""CLI subcommands, one module each (see docs/contracts.md)."""
