"""MCAP run logs: writing and reading."""
