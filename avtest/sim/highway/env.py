"""What both highway-env groundings share: the environment's configuration, the tester vehicles,
reading and setting poses, rendering, the versions, and :class:`HighwayGrounding`.

highway-env (gymnasium API, headless) simulates the system under test, the *ego*, driven by a
policy ``obs -> action`` (:mod:`avtest.sim.highway.policy`): it gets highway-env's Kinematics
observation (absolute ``presence, x, y, vx, vy`` rows, the ego first, unnormalized) in a
:class:`~avtest.sim.views.KinematicsView` and returns an action of the environment's action
space (DiscreteMetaAction). The testers are kinematic highway-env vehicles
(:func:`tester_vehicle`, a :class:`~highway_env.vehicle.kinematics.Vehicle` stepped by
highway-env's own ``step()``), never highway-env's IDM: a small speed controller turns the
grounding's target speed into an acceleration every simulation step, rate-limited and clipped to
the tester's declared :class:`TesterLimits`. :func:`place` is for the start (reset) only.

One discrete step = one round of the game (Def. 3.14) = one ``env.step`` = DT seconds (policy
frequency 1 Hz, SIM_FREQUENCY simulation steps). The round is grounded as: the ego acts for DT;
its state is read back and abstracted; the strategy answers that state (the system moved, then
the testers, Def. 3.15) and the grounding puts each tester exactly on its commanded cell.
"""

from __future__ import annotations

import functools
import os
from abc import abstractmethod
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")  # headless pygame (rendering to arrays)
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")  # no banner on stdout

import numpy as np  # noqa: E402

from avtest.errors import SimulationError  # noqa: E402
from avtest.sim.engine import Grounding, RunSetup, Step  # noqa: E402
from avtest.sim.sut import Command  # noqa: E402
from avtest.sim.views import KinematicsView  # noqa: E402

__all__ = [
    "HighwayGrounding",
    "tester_class",
    "config",
    "tester",
    "tester_vehicle",
    "TesterLimits",
    "place",
    "pose",
    "frame",
    "versions",
    "kinematics_view",
    "DT",
    "SIM_FREQUENCY",
]

DT = 1.0  # seconds per discrete step (one env.step, policy frequency 1 Hz)
SIM_FREQUENCY = 10  # highway-env simulation steps per second
OBSERVED = 5  # rows of the Kinematics observation (the ego first)
FEATURES = ["presence", "x", "y", "vx", "vy"]


def config(speeds: list[float], extra: dict) -> dict:
    """The environment's configuration: the Kinematics observation, DT-second steps, the ego's
    target speeds (DiscreteMetaAction) and the case's own keys (``extra``; its ``action`` keys
    are added to the action's)."""
    return {
        "observation": {
            "type": "Kinematics",
            "features": FEATURES,
            "vehicles_count": OBSERVED,
            "absolute": True,
            "normalize": False,
            "clip": False,
            "see_behind": True,
            "order": "sorted",
        },
        "policy_frequency": int(round(1 / DT)),
        "simulation_frequency": SIM_FREQUENCY,
        "duration": 1000,
        "offscreen_rendering": True,
        **extra,
        "action": {
            "type": "DiscreteMetaAction",
            "target_speeds": speeds,
            **extra.get("action", {}),
        },
    }


def tester(road: Any, x: float, y: float, heading: float, size: float | None = None) -> Any:
    """A tester: a kinematic vehicle at rest that only avtest moves (``size``: a square object
    of that side, e.g. a pedestrian)."""
    from highway_env.vehicle.kinematics import Vehicle

    v = Vehicle(road, np.array([x, y], dtype=float), heading, 0.0)
    v.route = []  # not a leaving vehicle for highway-env's clean-up
    if size is not None:
        v.LENGTH = v.WIDTH = size
    return v


@dataclass(frozen=True)
class TesterLimits:
    """A tester's declared limits: top speed (m/s), strongest acceleration and braking (m/s²),
    and the rate its controller ramps the speed at (``rate`` <= both)."""

    max_speed: float
    accel: float
    decel: float
    rate: float

    def to_json(self) -> dict:
        return {
            "max_speed": self.max_speed,
            "accel": self.accel,
            "decel": self.decel,
            "rate": self.rate,
        }


@functools.cache
def tester_class() -> type:
    """The class of avtest's tester vehicles in highway-env (built once: highway-env is
    imported on first use); subclass it to give a tester another controller (``act``)."""
    from highway_env.vehicle.kinematics import Vehicle

    class TesterVehicle(Vehicle):
        """A kinematic vehicle driven by highway-env's ``step()`` with an acceleration from a
        speed controller: the speed ramps to ``target_speed`` at ``limits.rate``, the
        acceleration clipped to the declared limits; it records its motion per window."""

        limits: TesterLimits

        def act(self, action: dict | str | None = None) -> None:
            dt = 1.0 / SIM_FREQUENCY
            v, lim = float(self.speed), self.limits
            step = lim.rate * dt
            want = min(max(self.target_speed, v - step), v + step)
            want = min(max(want, 0.0), lim.max_speed)
            a = min(max((want - v) / dt, -lim.decel), lim.accel)
            self.action = {"steering": 0.0, "acceleration": a}

        def step(self, dt: float) -> None:
            a = float(self.action["acceleration"])
            super().step(dt)
            lo, hi = self.accel_range
            self.accel_range = (min(lo, a), max(hi, a))
            self.top_speed = max(self.top_speed, float(self.speed))

        def motion(self) -> dict:
            """The window's acceleration range and top speed (then a new window)."""
            lo, hi = self.accel_range
            out = {
                "accel_min": round(lo, 6),
                "accel_max": round(hi, 6),
                "max_speed": round(self.top_speed, 6),
            }
            self.accel_range, self.top_speed = (0.0, 0.0), float(self.speed)
            return out

    return TesterVehicle


def tester_vehicle(
    road: Any, x: float, y: float, heading: float, limits: TesterLimits, size: float | None = None
) -> Any:
    """A tester moved by highway-env's dynamics: at rest at (x, y), its speed controller aimed
    at ``target_speed`` (0 until the grounding sets it); ``size``: a square object."""
    v = tester_class()(road, np.array([x, y], dtype=float), heading, 0.0)
    v.route = []
    v.limits, v.target_speed = limits, 0.0
    v.accel_range, v.top_speed = (0.0, 0.0), 0.0
    if size is not None:
        v.LENGTH = v.WIDTH = size
    return v


def place(v: Any, x: float, y: float, speed: float) -> None:
    """Put a vehicle at (x, y) with a speed (its collision flag cleared): for the start only."""
    v.position = np.array([x, y], dtype=float)
    v.speed = float(speed)
    v.crashed = False
    v.on_state_update()


def pose(v: Any) -> dict:
    """A vehicle's pose, speed and acceleration as highway-env has it, for the step message."""
    return {
        "x": round(float(v.position[0]), 4),
        "y": round(float(v.position[1]), 4),
        "speed": round(float(v.speed), 4),
        "heading": round(float(v.heading), 4),
        "acceleration": round(float(v.action.get("acceleration", 0.0)), 4),
    }


def frame(env: Any) -> np.ndarray:
    """The scene as an RGB array (highway-env's viewer draws nothing under SDL's dummy video
    driver unless told to: it is drawn offscreen here)."""
    base = env.unwrapped
    if base.viewer is None:
        env.render()
        base.viewer.enabled = True
    return env.render()


def versions() -> dict[str, str]:
    """The simulator's package versions, for the meta message."""
    from importlib.metadata import version

    from avtest import __version__

    return {
        "avtest": __version__,
        "highway-env": version("highway-env"),
        "gymnasium": version("gymnasium"),
    }


def kinematics_view(env: Any, obs: np.ndarray) -> KinematicsView:
    """The policy's view of a step: the observation, the action space and the actions' names."""
    return KinematicsView(obs, env.action_space, dict(env.unwrapped.action_type.actions))


ROAD_SAMPLE = 2.0  # metres between the points of a curved lane in the run's scene


class HighwayGrounding(Grounding):
    """A grounding in highway-env: the session builds the case's environment (rendering to
    arrays with the ``render`` option) and closes it; every observed step's scene is collected
    in ``frames`` when rendering; highway-env's collisions go to ``events``.

    Subclasses set ``env_name`` (the meta message's ``env``) and ``rule`` (the case's built-in
    policy: what a policy adapter given ``"rule"`` drives with), build the environment in
    :meth:`make_env` and read a step in :meth:`read`."""

    simulator = "highway-env"
    network = None
    dt = DT
    env_name: str = ""
    rule: Any = None  # the case's built-in policy obs -> action

    def __init__(self, setup: RunSetup):
        super().__init__(setup)
        use_rule = getattr(self.sut, "use_rule", None)
        if use_rule is not None:  # a policy adapter: "rule" is this case's built-in policy
            use_rule(self.rule)

    @property
    def render(self) -> bool:
        return bool(self.options.get("render"))

    @abstractmethod
    def make_env(self, render: bool) -> Any:
        """The case's environment (``render``: an ``rgb_array`` render mode)."""

    @abstractmethod
    def read(self, env: Any, k: int) -> Step | None:
        """Step k read from the environment, the testers placed (``observe`` without the
        frame)."""

    @contextmanager
    def session(self) -> Iterator[Any]:
        env = self.make_env(self.render)
        self._env = env  # the road of the run's scene is read from it
        try:
            yield env
        finally:
            env.close()
            self._env = None

    def road(self) -> tuple[list, list] | None:
        """The environment's lanes (highway-env's road network) for the run's scene: each lane
        as its centre line (a straight lane its two ends, a curved one a point every
        ROAD_SAMPLE metres) and as wide as the lane, in highway-env's own coordinates (those
        of the actors' x/y)."""
        from highway_env.road.lane import StraightLane

        env = getattr(self, "_env", None)
        if env is None:
            return None
        lanes = []
        for lane in env.unwrapped.road.network.lanes_list():
            length = float(lane.length)
            if isinstance(lane, StraightLane) or length <= ROAD_SAMPLE:
                at = [0.0, length]
            else:
                n = min(int(length // ROAD_SAMPLE) + 1, 400)
                at = [length * i / n for i in range(n + 1)]
            shape = [tuple(float(c) for c in lane.position(s, 0.0)) for s in at]
            lanes.append((shape, float(lane.width_at(0.0)), "lane"))
        return lanes, []

    def observe(self, env: Any, k: int) -> Step | None:
        step = self.read(env, k)
        if step is not None and self.render:
            self.frames.append(frame(env))
        return step

    def apply(self, env: Any, step: Step, command: Command | None) -> None:
        """One ``env.step`` with the system's action."""
        if command is None or command.action is None:
            raise SimulationError(
                f"step {step.state.get('k')}: the system under test {self.sut.name!r} gave no "
                "action (highway-env needs Command(action=…))"
            )
        env.step(command.action)

    def meta(self, env: Any) -> dict:
        return {
            "env": self.env_name,
            "network": None,
            "versions": versions(),
            "policy": self.sut.name,
            "step_length": self.dt,
        }
