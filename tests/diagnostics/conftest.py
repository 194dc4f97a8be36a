"""Shared fixtures: the thesis systems of campaigns/systems/, composed once per session."""

from __future__ import annotations

from pathlib import Path

import pytest

from avtest.diagnostics.graph import build_graph
from avtest.diagnostics.system_file import load_system

SYSTEMS = Path(__file__).resolve().parents[2] / "campaigns" / "systems"


@pytest.fixture(scope="session")
def graphs():
    cache = {}

    def get(name: str):
        if name not in cache:
            cache[name] = build_graph(load_system(SYSTEMS / f"{name}.toml"))
        return cache[name]

    return get
