"""A SUMO session in process (libsumo), with tester vehicles, pedestrians and the system under test.

libsumo runs SUMO inside this Python process: no TraCI socket, no second process. Only one
libsumo simulation can run per process, so :class:`SumoSession` is a context manager that always
closes the simulation, even on errors, and refuses to start a second one while one is open.
When libsumo cannot be imported, the session falls back to ``traci`` over a socket and says so.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType

from avtest.errors import SimulationError

__all__ = ["SumoSession", "sumo_binary", "backend_name"]

_OPEN: list[SumoSession] = []


def _load_backend() -> tuple[ModuleType, str]:
    try:
        import libsumo

        return libsumo, "libsumo"
    except Exception as e:  # pragma: no cover - depends on the machine
        try:
            import traci
        except Exception:
            raise SimulationError(f"neither libsumo nor traci can be imported ({e})") from None
        warnings.warn(f"libsumo cannot be loaded ({e}); using traci over a socket", stacklevel=2)
        return traci, "traci"


def backend_name() -> str:
    """Which SUMO binding the sessions use: libsumo (in process) or traci (socket fallback)."""
    return _load_backend()[1]


def sumo_binary() -> str:
    """The sumo executable of the eclipse-sumo wheel (used by the traci fallback)."""
    try:
        import sumo

        return str(Path(sumo.SUMO_HOME) / "bin" / "sumo")
    except Exception:  # pragma: no cover
        return "sumo"


class SumoSession:
    """One running SUMO simulation of a network (context manager; closes on every exit)."""

    def __init__(
        self,
        net_file: str | Path,
        step_length: float = 0.1,
        seed: int = 1,
        extra: Sequence[str] = (),
    ):
        self.net_file = Path(net_file)
        if not self.net_file.is_file():
            raise SimulationError(f"network file {self.net_file} does not exist")
        self.step_length = step_length
        self.seed = seed
        self.extra = list(extra)
        self.ts, self.backend = _load_backend()
        self._running = False
        self._commanded: set[str] = set()  # vehicles whose speed mode is already 0
        self._collisions: list[tuple[str, str]] = []

    def __enter__(self) -> SumoSession:
        if _OPEN:
            raise SimulationError("a SUMO simulation is already running in this process")
        args = [
            sumo_binary(),
            "-n",
            str(self.net_file),
            "--step-length",
            str(self.step_length),
            "--seed",
            str(self.seed),
            "--no-step-log",
            "true",
            "--no-warnings",
            "true",
            "--collision.action",
            "warn",
            "--collision.check-junctions",
            "true",
            "--time-to-teleport",
            "-1",
            *self.extra,
        ]
        try:
            self.ts.start(args)
        except Exception as e:
            raise SimulationError(f"SUMO did not start: {_message(e)}") from None
        self._running = True
        _OPEN.append(self)
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Close the simulation (safe to call twice)."""
        if self._running:
            self._running = False
            try:
                self.ts.close()
            except Exception:  # pragma: no cover - closing after a SUMO error
                pass
            finally:
                if self in _OPEN:
                    _OPEN.remove(self)

    # --- time -----------------------------------------------------------------------------------

    @property
    def time(self) -> float:
        """Simulation time in seconds."""
        return float(self.ts.simulation.getTime())

    def step(self, n: int = 1) -> None:
        """Advance n simulation steps, one ``simulationStep`` call each, collecting SUMO's
        collision reports of every step (:meth:`collisions`)."""
        step, collisions, seen = self.ts.simulationStep, self.ts.simulation.getCollisions, []
        try:
            for _ in range(n):
                step()
                seen.extend(collisions())
        except Exception as e:
            raise SimulationError(f"SUMO stopped at t={self.time:.2f} s: {_message(e)}") from None
        for c in seen:
            pair = (c.collider, c.victim)
            if pair not in self._collisions:
                self._collisions.append(pair)

    # --- actors ---------------------------------------------------------------------------------

    def add_vehicle(
        self,
        vid: str,
        edges: Sequence[str],
        vtype: str = "DEFAULT_VEHTYPE",
        depart_pos: float = 0.0,
        depart_speed: float = 0.0,
        depart_lane: str = "first",
        depart: float | None = None,
    ) -> None:
        """Insert a vehicle on a route given by its edges, now or at time ``depart`` (s)."""
        route = f"route_{vid}"
        self._commanded.discard(vid)
        try:
            self.ts.route.add(route, list(edges))
            self.ts.vehicle.add(
                vid,
                route,
                typeID=vtype,
                depart="now" if depart is None else str(depart),
                departPos=str(depart_pos),
                departSpeed=str(depart_speed),
                departLane=depart_lane,
            )
        except Exception as e:
            raise SimulationError(
                f"cannot add vehicle {vid} on {list(edges)}: {_message(e)}"
            ) from None

    def vehicle_type(
        self,
        name: str,
        base: str = "DEFAULT_VEHTYPE",
        junction: dict[str, float] | None = None,
        **params: float,
    ) -> None:
        """A vehicle type copied from SUMO's default (or ``base``, e.g. ``DEFAULT_PEDTYPE`` for a
        pedestrian type) with the given parameters (accel, decel, …) and junction-model
        parameters (``junction``, SUMO's names: ``{"jmAllwayStopWait": 5.0}``)."""
        v = self.ts.vehicletype
        v.copy(base, name)
        for key, value in (junction or {}).items():
            v.setParameter(name, f"junctionModel.{key}", str(value))
        setters = {
            "accel": v.setAccel,
            "decel": v.setDecel,
            "emergency_decel": v.setEmergencyDecel,
            "max_speed": v.setMaxSpeed,
            "length": v.setLength,
            "min_gap": v.setMinGap,
            "tau": v.setTau,
            "sigma": v.setImperfection,
            "speed_factor": v.setSpeedFactor,
            "speed_deviation": v.setSpeedDeviation,
        }
        for key, value in params.items():
            setters[key](name, value)

    def add_person(
        self,
        pid: str,
        edge: str,
        pos: float,
        walk: Sequence[str],
        arrival: float,
        depart: float | None = None,
        ptype: str = "DEFAULT_PEDTYPE",
    ) -> None:
        """Insert a pedestrian of type ``ptype`` on an edge's sidewalk with one walking stage along
        ``walk``, now or at time ``depart`` (s)."""
        try:
            if depart is None:
                self.ts.person.add(pid, edge, pos, typeID=ptype)
            else:
                self.ts.person.add(pid, edge, pos, depart=depart, typeID=ptype)
            self.ts.person.appendWalkingStage(pid, list(walk), arrivalPos=arrival)
        except Exception as e:
            raise SimulationError(f"cannot add person {pid} on {edge}: {_message(e)}") from None

    def vehicles(self) -> tuple[str, ...]:
        return tuple(self.ts.vehicle.getIDList())

    def persons(self) -> tuple[str, ...]:
        return tuple(self.ts.person.getIDList())

    def has_vehicle(self, vid: str) -> bool:
        """Whether the vehicle is on the network now (departed and not arrived)."""
        return vid in self.ts.vehicle.getIDList()

    def has_person(self, pid: str) -> bool:
        """Whether the pedestrian is on the network now."""
        return pid in self.ts.person.getIDList()

    def vehicle_state(self, vid: str) -> dict:
        """Lane, lane position, distance driven, speed, x/y of its front bumper and heading
        (``angle``: SUMO's degrees clockwise from north) of a vehicle."""
        v = self.ts.vehicle
        x, y = v.getPosition(vid)
        return {
            "lane": v.getLaneID(vid),
            "lane_pos": float(v.getLanePosition(vid)),
            "distance": float(v.getDistance(vid)),
            "speed": float(v.getSpeed(vid)),
            "x": float(x),
            "y": float(y),
            "angle": round(float(v.getAngle(vid)), 3),
        }

    def person_state_if_present(self, pid: str) -> dict | None:
        """:meth:`person_state`, None when the pedestrian is not on the network (one query
        fewer than :meth:`has_person` first: that lists every person of the network)."""
        try:
            return self.person_state(pid)
        except self.ts.TraCIException:
            return None

    def person_state(self, pid: str) -> dict:
        """Edge, position on it, speed and x/y of a pedestrian."""
        p = self.ts.person
        x, y = p.getPosition(pid)
        return {
            "edge": p.getRoadID(pid),
            "lane_pos": float(p.getLanePosition(pid)),
            "speed": float(p.getSpeed(pid)),
            "x": float(x),
            "y": float(y),
        }

    def command_speed(self, vid: str, speed: float, duration: float = 0.0) -> None:
        """Drive a vehicle at a speed, overriding SUMO's car-following safety checks.

        With ``duration`` the change is spread over that many seconds (slowDown).
        """
        v = self.ts.vehicle
        if vid not in self._commanded:  # set once: it stays 0 until release_speed
            v.setSpeedMode(vid, 0)  # all checks off: the commanding agent is responsible
            self._commanded.add(vid)
        if duration > 0:
            v.slowDown(vid, max(speed, 0.0), duration)
        else:
            v.setSpeed(vid, max(speed, 0.0))

    def release_speed(self, vid: str) -> None:
        """Give the vehicle back to SUMO's own driver model."""
        self.ts.vehicle.setSpeed(vid, -1)
        self.ts.vehicle.setSpeedMode(vid, 31)
        self._commanded.discard(vid)

    def set_person_speed(self, pid: str, speed: float) -> None:
        """The pedestrian's walking speed from the next step on (0: it stands still)."""
        self.ts.person.setSpeed(pid, speed)

    def collisions(self) -> list[tuple[str, str]]:
        """SUMO's collisions (collider, victim) reported at any step since
        :meth:`clear_collisions` (vehicles and pedestrians, on lanes and in junctions)."""
        return list(self._collisions)

    def clear_collisions(self) -> None:
        """Start collecting collisions afresh (the engine does it after every discrete step)."""
        self._collisions.clear()


def _message(e: BaseException) -> str:
    text = " ".join(str(e).split())
    return text or e.__class__.__name__
