"""What every SUMO grounding shares: the network's files and ids, the SUT's vehicle type, the
step sizes, deterministic testers, and driving a commanded speed within the car's limits."""

from __future__ import annotations

import functools
import json
import math
from pathlib import Path
from typing import Any

from avtest.errors import SimulationError
from avtest.sim.engine import Grounding, Step
from avtest.sim.sumo.places import Place, RoadNetwork
from avtest.sim.sumo.session import SumoSession
from avtest.sim.sut import Command
from avtest.sim.systems import is_own_driver

__all__ = [
    "SumoGrounding",
    "load_meta",
    "net_file",
    "network_name",
    "find_place",
    "first_place",
    "places_on",
    "sut_vehicle_type",
    "drive",
    "lane_table",
    "line_phase",
    "front_entry",
    "front_near",
    "all_way_stop_tester_types",
    "line_hold_type",
    "release_from_line",
    "Standing",
    "DT",
    "SIM_STEP",
    "ACCEL",
    "EMERGENCY_DECEL",
    "DETERMINISTIC_PEDESTRIANS",
    "PEDESTRIAN_TYPE",
]

DT = 0.25  # seconds per discrete step (every case but the lane change)
SIM_STEP = 0.05  # seconds per SUMO step
ACCEL = 2.5  # m/s², the car's strongest acceleration: one speed level per discrete step
EMERGENCY_DECEL = 9.0  # m/s², its strongest braking
PEDESTRIAN_TYPE = "tester_ped"
GEOMETRY_SAMPLES = 20  # samples per metre where the geometry searches along a lane's shape
CAR_LENGTH = 5.0  # SUMO's default passenger car
V_STAND = 0.05  # m/s: slower than this is standing
LINE_ZONE = 4.0  # metres before a stop line where a car has arrived at it
EGO = "ego"  # the system under test's vehicle id in every SUMO grounding
# the striping pedestrian model without random slow-downs (its default dawdling is 0.2)
DETERMINISTIC_PEDESTRIANS = (
    "--pedestrian.model",
    "striping",
    "--pedestrian.striping.dawdling",
    "0",
)


def load_meta(net_dir: Path) -> dict:
    """The ids a simulator needs (avtest/networks/<name>/meta.json)."""
    try:
        return json.loads((net_dir / "meta.json").read_text())
    except FileNotFoundError:
        raise SimulationError(f"network {net_dir.name} has no meta.json") from None


def net_file(network: Path) -> Path:
    """The .net.xml of a network: the file itself, or the one of a network folder."""
    path = Path(network)
    if path.name.endswith(".net.xml"):
        return path
    return path / f"{path.name}.net.xml"


@functools.lru_cache(maxsize=8)
def road_of(network: RoadNetwork) -> tuple[tuple, tuple]:
    """A network as the scene draws it: (shape, width, kind) of every lane (kind ``lane``,
    ``sidewalk`` or ``crossing``; walking areas and internal car lanes left out) and every
    junction's polygon, coordinates rounded to centimetres; tuples throughout (the run log
    keeps the road's message for the same objects: avtest.logs.mcap_log)."""

    def points(shape: Any) -> tuple[tuple[float, float], ...]:
        return tuple((round(x, 2), round(y, 2)) for x, y, *_ in shape)

    lanes = []
    for edge in network.net.getEdges(withInternal=True):
        function = edge.getFunction()
        if function in ("walkingarea", "internal"):
            continue
        for lane in edge.getLanes():
            if function == "crossing":
                kind = "crossing"
            else:
                kind = "lane" if lane.allows("passenger") else "sidewalk"
            lanes.append((points(lane.getShape()), round(lane.getWidth(), 2), kind))
    areas = tuple(points(n.getShape()) for n in network.net.getNodes() if len(n.getShape()) >= 3)
    return tuple(lanes), areas


def _shipped(net_file: Path) -> bool:
    """Whether a network file is one of the networks that ship with avtest."""
    return _shipped_path(str(net_file))


@functools.lru_cache(maxsize=64)
def _shipped_path(net_file: str) -> bool:
    # resolving the two paths costs a file-system walk each (0.5 ms a run): once per process
    from avtest.sim.networks import networks_dir

    path = Path(net_file).resolve()
    return (
        path.parent.parent == networks_dir().resolve()
        and path.name == f"{path.parent.name}.net.xml"
    )


def network_name(network: Path) -> str:
    """A network's name: its folder's, or its file's without ``.net.xml``."""
    return Path(network).name.removesuffix(".net.xml")


@functools.lru_cache(maxsize=64)
def _found(cls: type, network: RoadNetwork) -> list[Place] | None:
    return cls.places(network)


def places_on(cls: type, network: Path) -> list[Place] | None:
    """The places of grounding ``cls`` on a network, found once per process while the file is
    unchanged (None: the grounding does not find places)."""
    return _found(cls, RoadNetwork.open(net_file(network)))


def first_place(cls: type, network: str, usable: list[Place]) -> Place:
    """The place a run takes when the campaign names none: on the grounding's own shipped
    network its ``home_place`` (the one its documentation describes), else the first usable."""
    home = getattr(cls, "home_place", None)
    if network == cls.network and home is not None:
        for p in usable:
            if p.id == home:
                return p
    return usable[0]


def find_place(cls: type, network: Path | None, place: str | Place | None) -> Place | None:
    """The place of a run of grounding ``cls`` on ``network``: ``place`` itself when it is a
    Place, the one it names, else the first usable one (None for a grounding without a finder);
    SimulationError naming the places there is, or why none can be used."""
    if isinstance(place, Place):  # found already (by the campaign's planning)
        return place
    if network is None:
        return None
    found = places_on(cls, network)
    if found is None:
        if place is not None:
            raise SimulationError(f"case {cls.case} does not choose places (place = {place!r})")
        return None
    name = network_name(network)
    if place is None:
        usable = [p for p in found if p.usable]
        if usable:
            return first_place(cls, name, usable)
        if not found:
            raise SimulationError(f"network {name} has no place for case {cls.case}")
        why = "; ".join(f"{p.id}: {', '.join(p.problems)}" for p in found)
        raise SimulationError(f"network {name} has no usable place for case {cls.case} ({why})")
    for p in found:
        if p.id == place:
            if not p.usable:
                raise SimulationError(
                    f"network {name}: place {place} cannot hold case {cls.case} "
                    f"({', '.join(p.problems)})"
                )
            return p
    have = ", ".join(p.id for p in found) or "none"
    raise SimulationError(
        f"network {name} has no place {place!r} for case {cls.case} (it has: {have})"
    )


@functools.lru_cache(maxsize=8)
def lane_table(path: Path) -> dict[str, tuple[float, tuple]]:
    """Lane id -> (length, shape) of every lane of a network, internal ones included."""
    import sumolib

    net = sumolib.net.readNet(str(path), withInternal=True)
    return {
        lane.getID(): (lane.getLength(), tuple(lane.getShape()))
        for edge in net.getEdges(withInternal=True)
        for lane in edge.getLanes()
    }


def front_near(lane: Any, shape: Any, clearance: float, half_width: float) -> list[float]:
    """The offsets on ``lane`` (a sumolib lane a car drives along; GEOMETRY_SAMPLES per metre)
    where its front bumper (its centre and both front corners, ``half_width`` to either side)
    is within ``clearance`` metres of the polyline ``shape``: where its footprint is in that
    path."""
    from sumolib.geomhelper import (
        distancePointToPolygon,
        positionAtShapeOffset,
        rotationAtShapeOffset,
    )

    path, near, angle = lane.getShape(), [], 0.0
    for i in range(int(lane.getLength() * GEOMETRY_SAMPLES) + 1):
        d = i / GEOMETRY_SAMPLES
        x, y = positionAtShapeOffset(path, d)
        turned = rotationAtShapeOffset(path, d)  # None past the shape's end: keep the last
        angle = angle if turned is None else turned
        side = (-math.sin(angle) * half_width, math.cos(angle) * half_width)
        bumper = [(x, y), (x + side[0], y + side[1]), (x - side[0], y - side[1])]
        if min(distancePointToPolygon(p, shape) for p in bumper) <= clearance:
            near.append(d)
    return near


def front_entry(lane: Any, shape: Any, clearance: float, half_width: float, where: str) -> float:
    """The first offset of :func:`front_near`: where the car's footprint enters the path
    ``shape``. ``where`` names the lane for the error when it never does."""
    near = front_near(lane, shape, clearance, half_width)
    if not near:
        raise SimulationError(f"{where} crosses no tester path")
    return near[0]


def sut_vehicle_type(sim: SumoSession, max_speed: float) -> None:
    """The vehicle type ``sut`` of the cases at a crossing or junction: the grounding's
    acceleration and braking limits, no driver imperfection (sigma 0), no random speed factor."""
    sim.vehicle_type(
        "sut",
        accel=ACCEL,
        decel=5.0,
        emergency_decel=EMERGENCY_DECEL,
        max_speed=max_speed,
        sigma=0.0,
        speed_factor=1.0,
        speed_deviation=0.0,
    )


def drive(sim: SumoSession, command: Command | None, speed: float, dt: float = DT) -> None:
    """Drive the ego at the commanded speed within the car's physics (ACCEL up, EMERGENCY_DECEL
    down), spread over the discrete step; no speed (SUMO's own driver): leave it to SUMO."""
    if command is None or command.speed is None:
        return
    reachable = min(max(command.speed, speed - EMERGENCY_DECEL * dt), speed + ACCEL * dt)
    sim.command_speed("ego", max(reachable, 0.0), dt)


def line_phase(car: dict, to_line: float, exit_edge: str, line_zone: float = LINE_ZONE) -> str:
    """Where a car is with respect to a stop line, from its front: ``approach``; ``line``
    (within ``line_zone`` metres before it); ``inside`` (past it, in the junction); ``done``
    (its rear has left the junction: its front CAR_LENGTH into the exit edge)."""
    if car["lane"].startswith(exit_edge + "_") and car["lane_pos"] >= CAR_LENGTH:
        return "done"
    if to_line < 0:
        return "inside"
    return "line" if to_line <= line_zone else "approach"


def tester_vehicle_type(
    sim: SumoSession,
    name: str,
    max_speed: float,
    accel: float,
    decel: float,
    junction: dict[str, float] | None = None,
) -> None:
    """A deterministic tester vehicle type within its declared limits: no driver imperfection
    or speed deviation, braking (also in an emergency) at most ``decel`` (``junction``: SUMO
    junction-model parameters, see :meth:`SumoSession.vehicle_type`)."""
    sim.vehicle_type(
        name,
        junction=junction,
        accel=accel,
        decel=decel,
        emergency_decel=decel,
        max_speed=max_speed,
        sigma=0.0,
        speed_factor=1.0,
        speed_deviation=0.0,
    )


#: jmAllwayStopWait of a tester car held at an all-way stop's line: longer than any run
LINE_HOLD_SECONDS = 3600.0


def line_hold_type(name: str) -> str:
    """The vehicle type of tester type ``name`` while it is held at an all-way stop's line."""
    return f"{name}_held"


def all_way_stop_tester_types(
    sim: SumoSession, name: str, max_speed: float, accel: float, decel: float
) -> None:
    """Tester type ``name`` (:func:`tester_vehicle_type`) and its held twin
    (:func:`line_hold_type`): the same car whose full stop at an all-way stop lasts longer than
    any run. SUMO's own driver holds a car of the twin type at its line, so the car keeps the
    right of way it has by arriving first and SUMO's drivers see it as about to go; a car held
    by a speed command (``vehicle.setSpeed(0)``) asks the junction for nothing, and SUMO's
    drivers would drive through its path. :func:`release_from_line` sends it on."""
    tester_vehicle_type(sim, name, max_speed, accel, decel)
    hold = {"jmAllwayStopWait": LINE_HOLD_SECONDS}
    tester_vehicle_type(sim, line_hold_type(name), max_speed, accel, decel, junction=hold)


def release_from_line(sim: SumoSession, vid: str, name: str, speed_mode: int) -> bool:
    """Hand a tester car held at its line (type ``line_hold_type(name)``) to avtest's speed
    commands: its moving type ``name`` and SUMO speed mode ``speed_mode``. True when it was
    held (and is released now)."""
    if sim.ts.vehicle.getTypeID(vid) != line_hold_type(name):
        return False
    sim.ts.vehicle.setType(vid, name)
    sim.ts.vehicle.setSpeedMode(vid, speed_mode)
    return True


class Standing:
    """Whether the ego stood still at a discrete step: slower than V_STAND at the sample, or
    SUMO counted halting time (below 0.1 m/s) since the last step — SUMO's own driver may stop
    at a line and go again within one discrete step."""

    def __init__(self, sim: SumoSession, vid: str = "ego"):
        self.vid = vid
        self.halted = self._halted(sim)

    def _halted(self, sim: SumoSession) -> float:
        return float(sim.ts.vehicle.getAccumulatedWaitingTime(self.vid))

    def update(self, sim: SumoSession, speed: float) -> bool:
        """Read this step: True if the car stood since the last call."""
        halted = self._halted(sim)
        standing = speed < V_STAND or halted > self.halted + 1e-9
        self.halted = halted
        return standing


class SumoGrounding(Grounding):
    """A grounding on SUMO: a session on the run's network at SIM_STEP, DT-second discrete steps
    of ``substeps`` SUMO steps; ``extra`` SUMO options of the case.

    A grounding that finds its places on any network overrides :meth:`places` (its finder);
    the run's place (``self.place``) is then chosen before the scenario is drawn, and the
    scenario's ranges are narrowed to the place's."""

    simulator = "sumo"
    dt = DT
    extra: tuple[str, ...] = ()
    #: the place on its shipped network a run takes when none is named (None: the first usable)
    home_place: str | None = None
    #: what its finder looks for on a network (said when a network has none)
    looks_for = "a place for the case"

    def __init__(self, setup: Any):
        self.place = find_place(type(self), setup.network, setup.place)
        super().__init__(setup)

    @classmethod
    def places(cls, network: RoadNetwork) -> list[Place] | None:
        """The places of this case on ``network``, usable or not, with why (None: the case
        runs on its shipped network only, from its meta.json)."""
        return None

    def road(self) -> tuple[tuple, tuple] | None:
        """The network's lanes (car lanes, sidewalks, crossings) and junction areas, for the
        run's scene (read once per network and process)."""
        return road_of(RoadNetwork.open(self.net_file))

    @classmethod
    def finds_places(cls) -> bool:
        """Whether the grounding finds its places on any network (it overrides :meth:`places`)."""
        return cls.places.__func__ is not SumoGrounding.places.__func__

    def scenario_given(self) -> dict[str, Any]:
        """The campaign's scenario values within the place's ranges (SimulationError naming the
        place for a value that does not fit there)."""
        given = dict(self.setup.scenario)
        if self.place is None:
            return given
        for name, (low, high) in self.place.ranges.items():
            value = given.get(name)
            where = f"{self.case} at place {self.place.id}"
            if value is None:
                given[name] = [low, high]
            elif isinstance(value, (int, float)) and not isinstance(value, bool):
                if not low - 1e-9 <= value <= high + 1e-9:
                    raise SimulationError(
                        f"{where}: {name} = {value} does not fit there (it takes {low}..{high})"
                    )
            elif isinstance(value, (list, tuple)) and len(value) == 2:
                lo, hi = max(low, value[0]), min(high, value[1])
                if lo > hi:
                    raise SimulationError(
                        f"{where}: {name} in {list(value)} does not fit there "
                        f"(it takes {low}..{high})"
                    )
                given[name] = [lo, hi]
        return given

    @property
    def substeps(self) -> int:
        return int(round(self.dt / SIM_STEP))

    @property
    def net_file(self) -> Path:
        return net_file(self.setup.network)

    @property
    def own_driver(self) -> bool:
        """SUMO's own driver model is the system under test."""
        return is_own_driver(self.setup.sut)

    def session(self) -> SumoSession:
        return SumoSession(self.net_file, SIM_STEP, self.setup.seed, extra=self.extra)

    #: the ``collision`` label (SUMO's collision reports of the system's car) judges the run
    #: (G !collision, :mod:`avtest.campaign.verdict`); False where the case's own labels judge
    #: collisions with who caused them (the lane change)
    collision_label = True

    def meta(self, sim: Any) -> dict:
        keys = {"network": network_name(self.setup.network), "backend": sim.backend}
        if not _shipped(self.net_file):  # a network of the user's own: where it is
            keys["network_file"] = str(Path(self.net_file).resolve())
        if self.place is not None:
            keys["place"] = self.place.id
        return keys

    def annotate(self, sim: SumoSession, step: Step) -> Step:
        """SUMO's collisions since the last discrete step (every SUMO step in between), in the
        record (``sumo_collisions``) and, as ``collision`` (the system's car in one), in the
        labels; then collected afresh."""
        pairs = sim.collisions()
        sim.clear_collisions()
        step.record["sumo_collisions"] = [list(p) for p in pairs]
        if self.collision_label:
            step.labels["collision"] = any(EGO in p for p in pairs)
        return step
