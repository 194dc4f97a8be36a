"""Which library cases can run in SUMO, on which network, with which tester strategies."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from avtest.sim.pedestrian import run_pedestrian

__all__ = ["SumoCase", "SUMO_CASES"]


@dataclass(frozen=True)
class SumoCase:
    """A case's SUMO grounding: its network, strategies, and the function that runs it."""

    name: str
    network: str
    strategies: tuple[str, ...]
    run: Callable


SUMO_CASES = {
    "pedestrian": SumoCase("pedestrian", "crosswalk", ("rule",), run_pedestrian),
}
