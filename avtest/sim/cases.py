"""Which library cases can run in SUMO, on which network, with which tester strategies."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from avtest.contracts.arena import Arena
from avtest.scenarios import pedestrian
from avtest.sim.pedestrian import run_pedestrian

__all__ = ["SumoCase", "SUMO_CASES"]


@dataclass(frozen=True)
class SumoCase:
    """A case's SUMO grounding: its network, strategies, the function that runs it (returning
    the discrete trace and the grounding's geometry), and the arena that judges the trace."""

    name: str
    network: str
    strategies: tuple[str, ...]
    run: Callable
    arena: Callable[..., Arena]


SUMO_CASES = {
    "pedestrian": SumoCase(
        "pedestrian",
        "crosswalk",
        ("agent", "rule"),
        run_pedestrian,
        lambda geometry: pedestrian.arena(geometry, enforce_dynamics=False),
    ),
}
