"""Term provenance, the diagnostics graph and map, TRACE/DIAGNOSE and reports (Chapter 5)."""
