"""The route decision of ``component-av`` in the route tests (Chapter 4 on roads).

Each discrete step the planner sees the edge the car is on, the connections out of it that are
closed now (the road-works signs at the junction ahead), and the edges ahead with a vehicle
standing on them (a tester blocking the street: it takes the connection to such an edge as closed
too, so that it does not wait for the vehicle to leave). It keeps the closures it has seen, plans the
route with the fewest connections to its goal on the network's transition system minus what it
knows, and re-plans whenever that changes. A remembered closure may have been lifted (reactive
obstacles change with the test's history): when nothing is left with the remembered ones, it
forgets them and plans with what it sees now. Equal routes are told apart by small seeded
weights, so the seed picks one of them. It never knows the test objective.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from avtest.sim.views import RouteView

__all__ = ["RoutePlanner"]


@dataclass
class RoutePlanner:
    """Remember closures, plan the shortest open route, re-plan on news."""

    known: set[tuple[str, str]] = field(default_factory=set)

    def plan(self, view: RouteView) -> tuple[tuple[str, ...] | None, dict[str, dict[str, Any]]]:
        """The route to drive (None: keep SUMO's) and the components' inputs/outputs."""
        from avtest.synthesis.road_network import shortest_route

        seen = set(view.closed_ahead) | {(view.edge, t) for t in view.blocked_ahead}
        self.known |= seen
        path = shortest_route(view.ts, view.edge, view.goal, self.known, weights=view.weights)
        forgot = False
        if path is None:  # a remembered closure must have been lifted
            self.known = seen
            forgot = True
            path = shortest_route(view.ts, view.edge, view.goal, self.known, weights=view.weights)
        route = None if path is None or tuple(path) == view.route else tuple(path)
        components = {
            "perception": {
                "inputs": {"edge": view.edge},
                "outputs": {
                    "closed_ahead": sorted(list(t) for t in view.closed_ahead),
                    "blocked_ahead": sorted(view.blocked_ahead),
                },
            },
            "planner": {
                "inputs": {"edge": view.edge, "known_closures": len(self.known), "forgot": forgot},
                "outputs": {
                    "route": list(path) if path else [],
                    "replanned": route is not None,
                    "no_route": path is None,
                },
            },
        }
        return route, components
