"""Simulators (SUMO through libsumo, highway-env), systems under test, grounding of strategies."""
