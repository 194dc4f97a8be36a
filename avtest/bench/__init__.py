"""Benchmarks run by `avtest bench …`: they print tables (median of repeats, sizes, ratios)."""
