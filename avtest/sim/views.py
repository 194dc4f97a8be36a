"""The case views of an :class:`~avtest.sim.sut.Observation`: what a grounding adds to the ego's
own state at one discrete step. One view per kind of situation; a system under test reads the
ones it supports.

* :class:`ConflictView` — obstacles on the ego's path and where it must stop for them (the
  pedestrian at the crosswalk; with ``stop_line`` also the left turn at the all-way stop and the
  stop sign);
* :class:`MergeView` — the lane change's cells and the testers' next positions;
* :class:`IntersectionView` — Alice's intersections (the all-way stop, the T junction);
* :class:`RouteView` — the route tests: the road network, the closures and blocked edges ahead;
* :class:`KinematicsView` — highway-env's Kinematics observation and its action space (for a
  policy ``obs -> action``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "Obstacle",
    "ConflictView",
    "MergeView",
    "Car",
    "IntersectionView",
    "RouteView",
    "KinematicsView",
]


@dataclass(frozen=True)
class Obstacle:
    """Something on or near the ego's path: distance ahead along the path (m) and along heading."""

    id: str
    kind: str  # "pedestrian" | "vehicle" | "barrier"
    path_distance: float  # metres along the planned path to the conflict point
    heading_distance: float  # metres straight ahead along the current heading
    on_path: bool  # in the conflict zone now


@dataclass(frozen=True)
class ConflictView:
    """Obstacles on the ego's path, where it must stop for a conflict (metres along its route),
    and a stop line it must stop at before going on (None: no stop line)."""

    stop_position: float
    obstacles: tuple[Obstacle, ...] = ()
    stop_line: float | None = None


@dataclass(frozen=True)
class MergeView:
    """The lane change (Example 3.3): the ego's cell and lane in the game's coordinates, and the
    testers' cells and front bumpers at the next step (the game's system knows them)."""

    cell: int  # the system's cell (the game's coordinates)
    lane: int  # 1: the top lane it starts in, 2: the target lane
    track: int  # the merge zone's last cell
    cell_length: float  # metres
    cruise: float  # m/s: one cell per discrete step
    length: float  # the cars' length (m)
    testers_next: tuple[int, ...]  # the testers' cells (target lane) at the next step
    testers_next_position: tuple[float, ...]  # their front bumpers there (m along the road)


@dataclass(frozen=True)
class Car:
    """Another car as the simulator reports it (ground truth; perception may lose it)."""

    id: str
    to_junction: float  # metres from its front to the junction (negative once past its entry)
    speed: float
    waiting: bool  # standing at its stop line
    inside: bool  # in the junction
    cleared: bool  # it has left the junction


@dataclass(frozen=True)
class IntersectionView:
    """Alice's intersections (Section 5.4), besides the ego's own state.

    ``rule`` is "all_way_stop" or "left_turn"; ``to_line`` the metres from the ego's front to
    its stop line (negative once past); ``truth`` the real-world values of the case's system
    file inputs (n_T; dist and dark), which the stack reports with its components; ``path_clear``
    and ``ahead_clear`` the metres to the nearest static obstacle along the planned path and
    straight along the heading (capped at the sensor range).
    """

    rule: str
    to_line: float
    inside: bool
    cars: tuple[Car, ...]
    truth: dict[str, int]
    path_clear: float = 50.0
    ahead_clear: float = 50.0


@dataclass(frozen=True)
class RouteView:
    """The route tests (Chapter 4 on roads): the car's edge and goal, the network as a transition
    system (its map), closed connections out of its edge (the signs at the junction ahead) and the
    edges ahead with a vehicle standing on them."""

    edge: str
    goal: str
    ts: Any  # avtest.synthesis.transition_system.TransitionSystem
    closed_ahead: frozenset[tuple[str, str]]
    blocked_ahead: frozenset[str]
    weights: dict[tuple[str, str], float] = field(default_factory=dict)  # seeded tie-breaks
    route: tuple[str, ...] = ()  # the route SUMO is driving now


@dataclass(frozen=True)
class KinematicsView:
    """highway-env: the Kinematics observation (rows ``presence, x, y, vx, vy``, absolute and
    unnormalized, the ego first) and the environment's discrete action space with the actions'
    meanings."""

    observation: Any  # numpy array
    action_space: Any  # gymnasium.spaces.Discrete
    actions: dict[int, str]
