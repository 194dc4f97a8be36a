"""The stop sign in SUMO: a right turn out of a road with a stop sign (SUMO's link state ``s``).

Places (:func:`stop_sign_places`): every right turn of a car lane whose link is a stop; on the
shipped ``t_junction`` (a ``priority_stop`` junction) the system comes from the south
(``south_in``) and turns right into ``east_out``.
There is no tester. Every discrete step (DT seconds) the phase of
:mod:`avtest.scenarios.stop_sign` is read back from SUMO, from the car's front on its route:
``approach``; ``line`` within LINE_ZONE metres of the stop line; ``stopped`` once it has stood
there (slower than V_STAND at a step, or SUMO counted halting time since the last step: SUMO's
own driver stops at a stop sign for a moment only); ``inside`` past the line; ``done`` once its
rear has left the junction (its front CAR_LENGTH into the exit edge). The phase never goes back.

The system sees a :class:`~avtest.sim.views.ConflictView` with the stop line and no obstacles:
``component-av`` stops at the line with its stop-line planner; ``sumo-default`` is SUMO's driver
at SUMO's stop sign.
"""

from __future__ import annotations

from avtest.sim.engine import Step
from avtest.sim.groundings import register
from avtest.sim.sumo.common import (
    CAR_LENGTH,
    DT,
    LINE_ZONE,
    V_STAND,
    Standing,
    SumoGrounding,
    drive,
    lane_table,
    line_phase,
    sut_vehicle_type,
)
from avtest.sim.sumo.places import Place, RoadNetwork, start_range
from avtest.sim.sumo.session import SumoSession
from avtest.sim.sut import Command, Observation
from avtest.sim.views import ConflictView

__all__ = ["StopSignGrounding", "stop_sign_places"]

SETTLE = 4  # steps logged after the car is through


@register
class StopSignGrounding(SumoGrounding):
    """The car on the side road of a T junction with a stop sign; no tester."""

    case = "stop_sign"
    network = "t_junction"
    home_place = "c:south_in->east_out"
    looks_for = "a right turn at a stop sign"
    max_steps = 200

    @classmethod
    def places(cls, network: RoadNetwork) -> list[Place]:
        """Every right turn out of a car lane with a stop sign (:func:`stop_sign_places`)."""
        return stop_sign_places(network)

    def start(self, sim: SumoSession) -> dict:
        sut = self.place.ids["sut"]
        self.route = [sut["in"], sut["out"]]
        self.line = lane_table(self.net_file)[sut["in_lane"]][0]
        self.strategy = self.library_case.strategy(self.strategy_name)()
        sut_vehicle_type(sim, 10.0 if self.own_driver else 12.5)
        self.sut_start = self.scenario["sut_start"]
        sim.add_vehicle("ego", self.route, "sut", depart_pos=self.sut_start, depart_speed=0.0)
        sim.step()
        self.phase = "approach"
        self.standing = Standing(sim)
        self.done_for = 0
        return {
            "grounding": {
                "dt": DT,
                "sut_route": self.route,
                "stop_line": self.line,
                "line_zone": LINE_ZONE,
                "v_stand": V_STAND,
                "car_length": CAR_LENGTH,
            },
            "strategy": self.strategy.summary(),
        }

    def observe(self, sim: SumoSession, k: int) -> Step | None:
        if not sim.has_vehicle("ego"):
            return None
        car = sim.vehicle_state("ego")
        position = self.sut_start + car["distance"]
        to_line = self.line - position
        stood = self.standing.update(sim, car["speed"])
        self.phase = _next_phase(self.phase, line_phase(car, to_line, self.route[1]), stood)
        labels = {"sys": self.phase}
        view = ConflictView(self.line, (), stop_line=self.line)
        obs = Observation(k, sim.time, car["speed"], position, DT, self.setup.visibility, view)
        record = {
            "sut": {
                **car,
                "position": position,
                "to_line": round(to_line, 6),
                "halted": round(self.standing.halted, 6),  # SUMO's halting seconds so far
            },
            "testers": {},
            "collisions": [list(c) for c in sim.collisions()],
        }
        return Step(labels, obs, record, sim.time, {"speed": car["speed"]})

    def finished(self, step: Step) -> bool:
        self.done_for = self.done_for + 1 if step.labels["sys"] == "done" else 0
        return self.done_for > SETTLE

    def apply(self, sim: SumoSession, step: Step, command: Command | None) -> None:
        drive(sim, command, step.state["speed"])
        sim.step(self.substeps)


def _next_phase(last: str, at: str, stood: bool) -> str:
    """The case's phase from where the car is (:func:`line_phase`) and whether it stood:
    ``line`` becomes ``stopped`` once it has stood there; the phase never goes back."""
    order = ("approach", "line", "stopped", "inside", "done")
    now = "stopped" if at == "line" and (stood or last == "stopped") else at
    return max(now, last, key=order.index)


SUT_START_RANGE = (20.0, 60.0)  # the case's range: metres into the approach where it starts
LINE_RUN_UP = 20.0  # metres from its latest start to the stop line


def stop_sign_places(network: RoadNetwork) -> list[Place]:
    """The stop sign's places: a right turn out of a car lane whose link is a stop (SUMO's link
    state ``s``: a stop sign, as netconvert makes for the side road of a priority_stop
    junction), with an approach long enough for the system's start."""
    found = []
    for node in sorted(network.net.getNodes(), key=lambda n: n.getID()):
        for approach in sorted(node.getIncoming(), key=lambda e: e.getID()):
            if approach.getFunction():
                continue
            for from_lane, via, exit_edge in network.turns(approach, "r"):
                if RoadNetwork.link_state(from_lane, via) != "s":
                    continue
                ident = f"{node.getID()}:{approach.getID()}->{exit_edge.getID()}"
                why = (
                    f"junction {node.getID()} ({node.getType()}): a car on {approach.getID()} "
                    f"stops at its stop sign and turns right into {exit_edge.getID()}"
                )
                problems: list[str] = []
                ranges = start_range(from_lane, SUT_START_RANGE, LINE_RUN_UP, problems)
                ids = {
                    "junction": node.getID(),
                    "sut": network.arm(approach, from_lane, exit_edge, via),
                }
                found.append(Place("stop_sign", ident, why, ids, ranges, tuple(problems)))
    return found
