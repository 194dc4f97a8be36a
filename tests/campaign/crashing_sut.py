"""A user system under test (by import path) that makes SUMO fail inside a run."""

from __future__ import annotations

import libsumo

from avtest.sim.sut import Command


class SumoCrasher:
    """Asks SUMO for a vehicle that does not exist at the fifth step."""

    name = "crasher"

    def __init__(self, params, faults):
        self.k = 0

    def act(self, obs):
        self.k += 1
        if self.k == 5:
            libsumo.vehicle.getSpeed("no-such-vehicle")
        return Command(None)

    def components(self):
        return {}


class HardCrasher:
    """Kills its own process at the fifth step (a segfault, as a broken native stack would)."""

    name = "hard-crasher"

    def __init__(self, params, faults):
        self.k = 0

    def act(self, obs):
        import os
        import signal

        self.k += 1
        if self.k == 5:
            os.kill(os.getpid(), signal.SIGSEGV)
        return Command(None)

    def components(self):
        return {}
