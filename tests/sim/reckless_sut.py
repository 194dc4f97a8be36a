"""A user system under test that drives on whatever it sees (for the collision tests)."""

from __future__ import annotations

from avtest.sim.sut import Command


class Reckless:
    """Drives at 8 m/s from the start and never brakes."""

    name = "reckless"

    def __init__(self, params, faults):
        pass

    def act(self, obs):
        return Command(8.0)

    def components(self):
        return {}
