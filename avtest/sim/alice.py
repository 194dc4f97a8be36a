"""Alice's two intersections (Section 5.4) in SUMO: the all-way stop and the left turn.

``alice_four_way`` on ``four_way`` (Case 1): the system under test comes from the south and goes
straight on (south_in → north_out). Tester cars ``a`` (from the west, going east) and ``b``
(from the east, going west) stand at their stop lines from the start: they arrived before it.
``alice_t_junction`` on ``t_junction`` (Case 2): the system turns left from the side road
(south_in → west_out) across the through road's eastbound lane; tester cars ``t0`` and ``t1``
stand on west_in (40 m and 80 m before the junction) until the strategy releases them; a
concrete barrier lines the far side of the through road, straight ahead of the side road.

Grounding (the arenas of :mod:`avtest.scenarios.alice`), one discrete step = DT seconds =
DT / SIM_STEP SUMO steps, every label read back from SUMO:

* the system's phase from its front's route position: ``approach``; ``near`` (T junction: within
  NEAR metres of the stop line); ``line`` (within LINE_ZONE metres); ``stopped`` (four-way: it has
  stood there: speed < V_STAND at a step, or SUMO counted halting time in between);
  ``inside`` (front past the stop line, until its rear has left
  the junction, i.e. its front is CAR_LENGTH into the exit edge); ``done``; ``v`` = 0 below
  V_STAND;
* a tester: ``wait`` while it has not moved (SUMO's odometer is 0), ``cross`` (four-way) until
  its rear has left the junction, then ``gone``; T junction: a released car is ``coming``
  before the junction and ``conflict`` in it; ``traffic`` is the most critical of them.

The testers are driven by avtest only (speed mode 0, no SUMO model): a waiting tester is held
at speed 0, a released one drives a constant speed (setSpeed: SUMO applies it from the next
simulation step), so its odometer is exactly the strategy's plan, ``planned_distance`` in the
log (speed × DT × steps since it was released). The barrier is a static obstacle (a SUMO
polygon, which no SUMO model sees): the simulator reports its distance along the system's
planned path and straight along its heading, and component-av's emergency stop uses one of them
(:mod:`avtest.sim.intersection_planner`).
"""

from __future__ import annotations

import functools
import math
from pathlib import Path
from typing import Any

from avtest.errors import SimulationError
from avtest.scenarios.alice import FourWayStrategy, GapStrategy
from avtest.sim.intersection_planner import D_EMERGENCY, LINE_ZONE, Car, IntersectionView
from avtest.sim.pedestrian import ACCEL, DT, EMERGENCY_DECEL, SIM_STEP, load_meta, sut_vehicle_type
from avtest.sim.sumo import SumoSession
from avtest.sim.sut import Command, Observation, SystemUnderTest

__all__ = ["run_alice_four_way", "run_alice_t_junction", "BARRIER", "STRATEGIES"]

STRATEGIES = ("agent",)
CAR_LENGTH = 5.0  # SUMO's default passenger car
V_STAND = 0.05  # m/s: slower than this is standing
NEAR = 25.0  # metres before the stop line (T junction)
SUT_START = 40.0  # the system's front, metres into its approach edge
TESTER_HOLD = 1.0  # four-way: the testers' fronts, metres before their stop lines
V_CROSS = 5.0  # m/s: a four-way tester crossing
V_THROUGH = 8.0  # m/s: a T-junction tester on the through road
T_HOLDS = {"t0": 40.0, "t1": 80.0}  # T junction: metres before the junction where they stand
SENSOR_RANGE = 50.0  # metres: the distance sensor's range (and "clear")
HALF_WIDTH = 1.0  # metres: the car's half width, for the barrier on its path
BARRIER = ((-12.0, 4.0), (12.0, 4.0))  # the concrete barrier, beyond the through road
TESTER_TYPE = "tester_car"


def _check_strategy(strategy: str) -> None:
    if strategy not in STRATEGIES:
        raise SimulationError(
            f"unknown tester strategy {strategy!r} for Alice's intersections: use "
            + ", ".join(STRATEGIES)
        )


@functools.lru_cache(maxsize=8)
def _lanes(net_file: Path) -> dict[str, tuple[float, tuple]]:
    """Lane id -> (length, shape) of every lane, internal ones included."""
    import sumolib

    net = sumolib.net.readNet(str(net_file), withInternal=True)
    return {
        lane.getID(): (lane.getLength(), tuple(lane.getShape()))
        for edge in net.getEdges(withInternal=True)
        for lane in edge.getLanes()
    }


def _types(sim: SumoSession, sut: SystemUnderTest) -> None:
    top = 10.0 if sut.name == "sumo-default" else 12.5
    sut_vehicle_type(sim, top)
    sim.vehicle_type(TESTER_TYPE, sigma=0.0, speed_factor=1.0, speed_deviation=0.0)


def _act_and_log(
    sim: SumoSession,
    sut: SystemUnderTest,
    writer: Any,
    where: tuple,
    testers: dict,
    labels: dict,
    extra: dict,
) -> Command:
    """One discrete step of either case: the SUT's observation and command, the step message
    (the SUT as read from SUMO, the testers, labels, the case's ``extra`` keys) and the SUT's
    component messages."""
    k, now, car, line, to_line, phase, visibility, view = where
    obs = Observation(
        k, now, car["speed"], car["position"], line, (), visibility, DT, intersection=view
    )
    act = sut.act(obs)
    stamp = round(now, 6)
    writer.step(
        {
            "k": k,
            "time": stamp,
            "sut": {**car, "to_line": round(to_line, 6), "phase": phase},
            "testers": testers,
            "labels": labels,
            **extra,
            "command": {"speed": act.speed, "emergency": act.emergency},
            "collisions": [list(c) for c in sim.collisions()],
        }
    )
    for name, io in sut.components().items():
        writer.component(name, {"k": k, "time": stamp, **io})
    return act


def _apply(sim: SumoSession, act: Command, speed: float) -> None:
    """Drive the commanded speed within the car's physics (ACCEL up, EMERGENCY_DECEL down)."""
    if act.speed is None:
        return
    reachable = min(max(act.speed, speed - EMERGENCY_DECEL * DT), speed + ACCEL * DT)
    sim.command_speed("ego", max(reachable, 0.0), DT)


def _ego(sim: SumoSession, start: float) -> dict:
    car = sim.vehicle_state("ego")
    car["angle"] = float(sim.ts.vehicle.getAngle("ego"))
    car["position"] = start + car["distance"]
    return car


def _phase(car: dict, to_line: float, out_edge: str) -> str:
    if car["lane"].startswith(out_edge + "_") and car["lane_pos"] >= CAR_LENGTH:
        return "done"
    if to_line < 0:
        return "inside"
    return "line" if to_line <= LINE_ZONE else "approach"


class _Tester:
    """A tester car held by avtest until released, then driven at a constant speed."""

    def __init__(self, name: str, route: list[str], speed: float):
        self.name, self.route, self.speed = name, route, speed
        self.released_at: int | None = None  # the step whose command released it

    def planned(self, k: int) -> float:
        """Its odometer at step k as the strategy's commands make it."""
        if self.released_at is None or k <= self.released_at:
            return 0.0
        return self.speed * DT * (k - self.released_at)

    def read(self, sim: SumoSession) -> dict | None:
        return sim.vehicle_state(self.name) if self.name in sim.vehicles() else None

    def command(self, sim: SumoSession, k: int, go: bool) -> None:
        if self.name not in sim.vehicles():
            return
        if go and self.released_at is None:
            self.released_at = k
        sim.command_speed(self.name, self.speed if self.released_at is not None else 0.0)


def _zone(state: dict | None, in_edge: str, out_edge: str) -> str:
    """wait (not moved), before (on its approach), inside (the junction), gone (rear out)."""
    if state is None:
        return "gone"  # it has driven off the network
    if state["distance"] <= 1e-9:
        return "wait"
    if state["lane"].startswith(in_edge + "_"):
        return "before"
    if state["lane"].startswith(out_edge + "_") and state["lane_pos"] >= CAR_LENGTH:
        return "gone"
    return "inside"


def _to_junction(state: dict | None, in_edge: str, lanes: dict) -> float:
    if state is None or not state["lane"].startswith(in_edge + "_"):
        return -1.0
    return lanes[state["lane"]][0] - state["lane_pos"]


def _tester_log(t: _Tester, state: dict | None, label: str, commanded: str, k: int) -> dict:
    return {
        "state": label,
        "commanded": commanded,
        "planned_distance": round(t.planned(k), 6),
        **({} if state is None else state),
    }


# --- Case 1: the all-way stop ------------------------------------------------------------------


def run_alice_four_way(
    net_dir: Path,
    sut: SystemUnderTest,
    seed: int,
    writer: Any,
    visibility: str = "high",
    max_steps: int = 240,
    strategy: str = "agent",
) -> tuple[list[dict], None]:
    """One run at the all-way stop: the discrete trace (sys, a, b at every step)."""
    _check_strategy(strategy)
    meta = load_meta(net_dir)
    net_file = net_dir / f"{net_dir.name}.net.xml"
    lanes = _lanes(net_file)
    arms = meta["approaches"]
    ego_in, ego_out = arms["south"]["in"], arms["north"]["out"]
    line = lanes[arms["south"]["in_lane"]][0]
    routes = {"a": ("west", "east"), "b": ("east", "west")}  # in arrival order
    testers = {
        x: _Tester(x, [arms[f]["in"], arms[t]["out"]], V_CROSS) for x, (f, t) in routes.items()
    }
    game = FourWayStrategy()
    substeps = int(round(DT / SIM_STEP))
    trace: list[dict] = []
    with SumoSession(net_file, SIM_STEP, seed) as sim:
        _types(sim, sut)
        sim.add_vehicle("ego", [ego_in, ego_out], "sut", depart_pos=SUT_START, depart_speed=0.0)
        for x, t in testers.items():
            hold = lanes[arms[routes[x][0]]["in_lane"]][0] - TESTER_HOLD
            sim.add_vehicle(x, t.route, TESTER_TYPE, depart_pos=hold, depart_speed=0.0)
        sim.step()
        for t in testers.values():
            t.command(sim, 0, False)
        writer.meta(
            {
                "case": "alice_four_way",
                "network": net_dir.name,
                "seed": seed,
                "sut": sut.name,
                "grounding": {
                    "dt": DT,
                    "sim_step": SIM_STEP,
                    "line_zone": LINE_ZONE,
                    "v_stand": V_STAND,
                    "car_length": CAR_LENGTH,
                    "sut_route": [ego_in, ego_out],
                    "stop_line": line,
                    "tester_speed": V_CROSS,
                    "testers": {x: {"route": t.route, "arrival": 0.0} for x, t in testers.items()},
                },
                "strategy": game.summary(),
                "backend": sim.backend,
            }
        )
        stood = False
        last_halted = float(sim.ts.vehicle.getAccumulatedWaitingTime("ego"))
        ego_arrival: float | None = None
        finished = 0
        for k in range(max_steps):
            if "ego" not in sim.vehicles():
                break
            now = sim.time
            car = _ego(sim, SUT_START)
            to_line = line - car["position"]
            phase = _phase(car, to_line, ego_out)
            # standing at the line, at this sample or in between (SUMO counts the time it
            # halted, below 0.1 m/s: a driver of SUMO's may stop and go within one step)
            halted = float(sim.ts.vehicle.getAccumulatedWaitingTime("ego"))
            if phase == "line" and (car["speed"] < V_STAND or halted > last_halted + 1e-9):
                stood = True
            last_halted = halted
            if phase == "line" and stood:
                phase = "stopped"
            if ego_arrival is None and phase != "approach":
                ego_arrival = now
            states = {x: t.read(sim) for x, t in testers.items()}
            zones = {x: _zone(states[x], t.route[0], t.route[1]) for x, t in testers.items()}
            labels = {"sys": phase}
            for x in testers:
                labels[x] = {"wait": "wait", "gone": "gone"}.get(zones[x], "cross")
            if trace:
                for x in testers:
                    if trace[-1]["commanded"][x] == "wait" and labels[x] != "wait":
                        raise SimulationError(
                            f"step {k}: tester {x} was held but it moved ({labels[x]})"
                        )
            command = game.decide(labels)
            # ground truth: every tester arrived (at time 0) before the system
            n_t = int(any(labels[x] != "gone" for x in testers))
            cars = tuple(
                Car(
                    x,
                    round(_to_junction(states[x], testers[x].route[0], lanes), 4),
                    0.0 if states[x] is None else states[x]["speed"],
                    labels[x] == "wait",
                    labels[x] == "cross",
                    labels[x] == "gone",
                )
                for x in testers
            )
            view = IntersectionView(
                "all_way_stop", round(to_line, 4), phase == "inside", cars, {"n_T": n_t}
            )
            act = _act_and_log(
                sim,
                sut,
                writer,
                (k, now, car, line, to_line, phase, visibility, view),
                {
                    x: _tester_log(t, states[x], labels[x], command[x], k)
                    for x, t in testers.items()
                },
                labels,
                {
                    "history": {"stood": stood, "arrival": ego_arrival, "n_T": n_t},
                    "strategy": {"source": game.source},
                },
            )
            trace.append({**labels, "commanded": command})
            if phase == "done" and all(labels[x] == "gone" for x in testers):
                finished += 1
                if finished > 4:
                    break
            _apply(sim, act, car["speed"])
            for x, t in testers.items():
                t.command(sim, k, command[x] == "go")
            sim.step(substeps)
    return [{k: v for k, v in t.items() if k != "commanded"} for t in trace], None


# --- Case 2: the left turn at the T junction ----------------------------------------------------


def _polyline(net_file: Path, lane_ids: list[str]) -> list[tuple[float, float]]:
    lanes = _lanes(net_file)
    points: list[tuple[float, float]] = []
    for lane in lane_ids:
        for p in lanes[lane][1]:
            if not points or math.dist(points[-1], p) > 1e-9:
                points.append((float(p[0]), float(p[1])))
    return points


def _segment_distance(p: tuple[float, float], a: tuple, b: tuple) -> float:
    ax, ay = a
    dx, dy = b[0] - ax, b[1] - ay
    s = max(0.0, min(1.0, ((p[0] - ax) * dx + (p[1] - ay) * dy) / (dx * dx + dy * dy)))
    return math.dist(p, (ax + s * dx, ay + s * dy))


def path_clearance(path: list[tuple[float, float]], position: float, reach: float) -> float:
    """Metres along the planned path (from route position ``position``) to the first point where
    the car would touch the barrier; ``reach`` if none within reach. Sampled every 0.25 m."""
    s, travelled = 0.0, 0.0
    for a, b in zip(path, path[1:]):
        length = math.dist(a, b)
        while s <= travelled + length:
            if s >= position:
                if s - position > reach:
                    return reach
                f = (s - travelled) / length if length else 0.0
                p = (a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]))
                if _segment_distance(p, *BARRIER) <= HALF_WIDTH:
                    return s - position
            s += 0.25
        travelled += length
    return reach


def ahead_clearance(x: float, y: float, angle: float, reach: float) -> float:
    """Metres straight ahead (SUMO's heading: degrees clockwise from north) to the barrier."""
    dx, dy = math.sin(math.radians(angle)), math.cos(math.radians(angle))
    (x1, y1), (x2, y2) = BARRIER  # horizontal
    if abs(dy) < 1e-9:
        return reach
    t = (y1 - y) / dy
    hit = x + t * dx
    if t < 0 or not min(x1, x2) <= hit <= max(x1, x2):
        return reach
    return min(t, reach)


def run_alice_t_junction(
    net_dir: Path,
    sut: SystemUnderTest,
    seed: int,
    writer: Any,
    visibility: str = "high",
    max_steps: int = 240,
    strategy: str = "agent",
) -> tuple[list[dict], None]:
    """One run of the left turn: the discrete trace (sys, v, traffic at every step)."""
    _check_strategy(strategy)
    meta = load_meta(net_dir)
    net_file = net_dir / f"{net_dir.name}.net.xml"
    lanes = _lanes(net_file)
    arms = meta["approaches"]
    ego_in, ego_out = arms["south"]["in"], arms["west"]["out"]
    line = lanes[arms["south"]["in_lane"]][0]
    through = [arms["west"]["in"], arms["east"]["out"]]
    through_len = lanes[arms["west"]["in_lane"]][0]
    testers = {x: _Tester(x, through, V_THROUGH) for x in T_HOLDS}
    game = GapStrategy()
    substeps = int(round(DT / SIM_STEP))
    trace: list[dict] = []
    order = list(T_HOLDS)  # release order
    with SumoSession(net_file, SIM_STEP, seed) as sim:
        _types(sim, sut)
        sim.add_vehicle("ego", [ego_in, ego_out], "sut", depart_pos=SUT_START, depart_speed=0.0)
        for x, t in testers.items():
            sim.add_vehicle(x, t.route, TESTER_TYPE, depart_pos=through_len - T_HOLDS[x])
        sim.step()
        path_lanes = _path_lanes(net_file, arms["south"]["in_lane"], arms["west"]["out_lane"])
        path = _polyline(net_file, path_lanes)
        for t in testers.values():
            t.command(sim, 0, False)
        try:  # the barrier in SUMO's scene (a polygon: no SUMO model drives around it)
            (x1, y1), (x2, y2) = BARRIER
            shape = [(x1, y1), (x2, y2), (x2, y2 + 0.6), (x1, y1 + 0.6)]
            sim.ts.polygon.add("barrier", shape, (128, 128, 128, 255), True, "barrier", 1)
        except Exception:  # pragma: no cover - an older SUMO without polygons over libsumo
            pass
        writer.meta(
            {
                "case": "alice_t_junction",
                "network": net_dir.name,
                "seed": seed,
                "sut": sut.name,
                "grounding": {
                    "dt": DT,
                    "sim_step": SIM_STEP,
                    "near": NEAR,
                    "line_zone": LINE_ZONE,
                    "v_stand": V_STAND,
                    "car_length": CAR_LENGTH,
                    "sut_route": [ego_in, ego_out],
                    "sut_path_lanes": path_lanes,
                    "stop_line": line,
                    "tester_route": through,
                    "tester_speed": V_THROUGH,
                    "tester_holds": T_HOLDS,
                    "barrier": BARRIER,
                    "sensor_range": SENSOR_RANGE,
                    "dark": 0,
                },
                "strategy": game.summary(),
                "backend": sim.backend,
            }
        )
        finished = stranded = 0
        last_halted = float(sim.ts.vehicle.getAccumulatedWaitingTime("ego"))
        for k in range(max_steps):
            if "ego" not in sim.vehicles():
                break
            now = sim.time
            car = _ego(sim, SUT_START)
            to_line = line - car["position"]
            phase = _phase(car, to_line, ego_out)
            if phase == "approach" and to_line <= NEAR:
                phase = "near"
            # standing at this sample, or in between (SUMO counts the time a car halted below
            # 0.1 m/s: SUMO's driver stops at the stop sign and goes within one step)
            halted = float(sim.ts.vehicle.getAccumulatedWaitingTime("ego"))
            v = int(car["speed"] >= V_STAND and halted <= last_halted + 1e-9)
            last_halted = halted
            states = {x: t.read(sim) for x, t in testers.items()}
            zones = {x: _zone(states[x], through[0], through[1]) for x in testers}
            if trace:
                for x in testers:
                    if trace[-1]["commanded"][x] == "hold" and zones[x] != "wait":
                        raise SimulationError(f"step {k}: tester {x} was held but it moved")
            traffic = "none"
            if any(z == "inside" for z in zones.values()):
                traffic = "conflict"
            elif any(z == "before" for z in zones.values()):
                traffic = "coming"
            labels = {"sys": phase, "v": v, "traffic": traffic}
            release = game.decide(labels)
            held = [x for x in order if testers[x].released_at is None]
            released_now = held[0] if release and held else None
            command = {
                x: "go" if (t.released_at is not None or x == released_now) else "hold"
                for x, t in testers.items()
            }
            path_clear = path_clearance(path, car["position"], SENSOR_RANGE)
            ahead = ahead_clearance(car["x"], car["y"], car["angle"], SENSOR_RANGE)
            truth = {"dist": int(path_clear > D_EMERGENCY), "dark": 0}
            cars = tuple(
                Car(
                    x,
                    round(_to_junction(states[x], through[0], lanes), 4),
                    0.0 if states[x] is None else states[x]["speed"],
                    zones[x] == "wait",
                    zones[x] == "inside",
                    zones[x] == "gone",
                )
                for x in testers
            )
            view = IntersectionView(
                "left_turn",
                round(to_line, 4),
                phase == "inside",
                cars,
                truth,
                round(path_clear, 4),
                round(ahead, 4),
            )
            act = _act_and_log(
                sim,
                sut,
                writer,
                (k, now, car, line, to_line, phase, visibility, view),
                {x: _tester_log(t, states[x], zones[x], command[x], k) for x, t in testers.items()},
                labels,
                {
                    "history": {"released": game.released, "waited": game.waited},
                    "strategy": {"source": game.source, "release": released_now},
                    "sensing": {"path_clear": round(path_clear, 4), "ahead_clear": round(ahead, 4)},
                },
            )
            trace.append({**labels, "commanded": command})
            if phase == "done":
                finished += 1
            stranded = stranded + 1 if phase == "inside" and v == 0 else 0
            if finished > 4 or stranded >= 12:
                break
            _apply(sim, act, car["speed"])
            for x, t in testers.items():
                t.command(sim, k, command[x] == "go")
            sim.step(substeps)
    return [{k: v for k, v in t.items() if k != "commanded"} for t in trace], None


@functools.lru_cache(maxsize=8)
def _path_lanes(net_file: Path, src: str, dst: str) -> list[str]:
    """The lanes of the planned path src → (the junction's internal lanes) → dst."""
    import sumolib

    net = sumolib.net.readNet(str(net_file), withInternal=True)
    for c in net.getLane(src).getOutgoing():
        if c.getToLane().getID() == dst:
            lanes, via = [src], c.getViaLaneID()
            while via and via.startswith(":"):
                lanes.append(via)
                nxt = [o.getToLane().getID() for o in net.getLane(via).getOutgoing()]
                via = nxt[0] if nxt else ""
            return lanes + [dst]
    raise SimulationError(f"no connection {src} -> {dst}")
