"""A tester car held at an all-way stop's line keeps its right of way in SUMO
(``avtest.sim.sumo.common.all_way_stop_tester_types``): checked against SUMO's own driver.

The counterfactual is the old harness: a car held by a speed command asks the junction for
nothing, and SUMO's driver, arriving later, drives through its path."""

from __future__ import annotations

import pytest

from avtest.sim import networks
from avtest.sim.sumo.common import (
    SIM_STEP,
    all_way_stop_tester_types,
    line_hold_type,
    release_from_line,
)
from avtest.sim.sumo.session import SumoSession

TESTER = "tester_car"
HOLD_SECONDS = 20.0  # the tester stands this long after the start, then it is released


def _scene(held_by: str) -> dict[str, float | None]:
    """The tester stands at north_in's line from the start; SUMO's driver comes from the south
    50 m before its line and turns left across its path. When does each enter the junction?"""
    entered: dict[str, float | None] = {"tester": None, "ego": None}
    with SumoSession(networks.network_path("four_way"), step_length=SIM_STEP) as sim:
        all_way_stop_tester_types(sim, TESTER, 10.0, 3.0, 4.5)
        start_type = line_hold_type(TESTER) if held_by == "line" else TESTER
        line = 92.8  # every approach edge of four_way is 92.8 m long
        sim.add_vehicle("tester", ["north_in", "south_out"], start_type, depart_pos=line - 0.3)
        sim.add_vehicle("ego", ["south_in", "west_out"], depart_pos=line - 50.0)
        sim.step()
        if held_by == "speed":
            sim.ts.vehicle.setSpeedMode("tester", 6)
        released = False
        while sim.time < 60.0 and None in entered.values():
            if held_by == "speed":
                sim.ts.vehicle.setSpeed("tester", 0.0 if sim.time < HOLD_SECONDS else 10.0)
            elif sim.time >= HOLD_SECONDS and not released:
                released = release_from_line(sim, "tester", TESTER, 6)
                assert released and sim.ts.vehicle.getTypeID("tester") == TESTER
                assert not release_from_line(sim, "tester", TESTER, 6)  # only once
            if released:
                sim.ts.vehicle.setSpeed("tester", 10.0)
            sim.step()
            for vid in entered:
                on = sim.ts.vehicle.getLaneID(vid) if vid in sim.vehicles() else ""
                if entered[vid] is None and on.startswith(":c_") and "_w" not in on:
                    entered[vid] = sim.time
    return entered


def test_sumo_yields_to_a_car_held_at_its_line_and_goes_after_it():
    entered = _scene("line")
    assert entered["tester"] == pytest.approx(HOLD_SECONDS, abs=1.0)  # it stood until released
    assert entered["ego"] is not None and entered["ego"] > entered["tester"]


def test_a_car_held_by_a_speed_command_is_invisible_to_sumos_driver():
    entered = _scene("speed")
    assert entered["ego"] is not None and entered["ego"] < HOLD_SECONDS - 5.0
    assert entered["tester"] == pytest.approx(HOLD_SECONDS, abs=1.0)
