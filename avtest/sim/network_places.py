"""Every case's places on a SUMO network: ``avtest networks find`` and ``networks show --place``.

Each SUMO grounding that finds its places (:mod:`avtest.sim.sumo.places`) is asked for them, in
the registry's order of cases; a place is shown with why it can or cannot hold its case.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from avtest.errors import SimulationError
from avtest.sim.groundings import grounded_cases, grounding_class
from avtest.sim.networks import display_name, network_file, plot
from avtest.sim.sumo.places import RoadNetwork

__all__ = ["places_by_case", "network_places", "find", "place_of", "show_place"]


def places_by_case(network: str | Path, case: str | None = None) -> dict[str, list[Any]]:
    """Case → its places on a network, for every case that finds its places (or ``case``), in
    the registry's order of cases (:mod:`avtest.sim.sumo.places`)."""
    road = RoadNetwork.open(network_file(network))
    cases = grounded_cases("sumo") if case is None else (case,)
    found: dict[str, list[Any]] = {}
    for name in cases:
        cls = grounding_class(name, "sumo")
        places = cls.places(road)
        if places is None:
            if case is not None:
                raise SimulationError(
                    f"case {name} does not find places (it runs on {cls.network})"
                )
            continue
        found[name] = places
    return found


def network_places(network: str | Path, case: str | None = None) -> list[Any]:
    """Every case's places on a network (:func:`places_by_case`, flat)."""
    return [p for group in places_by_case(network, case).values() for p in group]


def find(network: str | Path, case: str | None = None, as_json: bool = False) -> str:
    """What ``avtest networks find`` prints: every place per case, usable or not, with why."""
    by_case = places_by_case(network, case)
    places = [p for group in by_case.values() for p in group]
    if as_json:
        return json.dumps(
            {"network": str(network_file(network)), "places": [p.to_json() for p in places]},
            indent=2,
            ensure_ascii=False,
        )
    lines = [f"network {display_name(network)} ({network_file(network)})"]
    for name, group in by_case.items():
        if not group:
            looks_for = grounding_class(name, "sumo").looks_for
            lines.append(f"{name}: no places (it looks for {looks_for})")
            continue
        usable = sum(p.usable for p in group)
        lines.append(f"{name}: {usable} of {len(group)} places usable")
        for p in group:
            mark = "ok " if p.usable else "no "
            lines.append(f"  {mark} {p.id:<28} {p.why}")
            for problem in p.problems:
                lines.append(f"        - {problem}")
            if p.usable and p.ranges:
                fits = ", ".join(f"{k} {lo}..{hi}" for k, (lo, hi) in p.ranges.items())
                lines.append(f"        fits: {fits}")
    return "\n".join(lines)


def place_of(network: str | Path, ident: str, case: str | None = None) -> Any:
    """The place ``ident`` on a network (of ``case`` when given); SimulationError listing the
    network's places when there is none, or asking for the case when two cases share it."""
    places = [p for p in network_places(network, case) if p.id == ident]
    if len(places) == 1:
        return places[0]
    if places:
        cases = ", ".join(p.case for p in places)
        raise SimulationError(f"place {ident} is a place of {cases}: say which with --case")
    have = ", ".join(p.id for p in network_places(network, case)) or "none"
    raise SimulationError(
        f"network {display_name(network)} has no place {ident!r} (it has: {have})"
    )


def show_place(
    network: str | Path,
    place: str,
    plot_png: str | Path | None = None,
    as_json: bool = False,
    case: str | None = None,
) -> str:
    """What ``avtest networks show NET --place ID`` prints: the place's case, why, ranges and
    ids, as text or JSON; draws *plot_png* (the network, the place highlighted)."""
    chosen = place_of(network, place, case)
    data = {"network": display_name(network), **chosen.to_json()}
    if plot_png is not None:
        data["plot"] = str(plot(network, plot_png, chosen))
    if as_json:
        return json.dumps(data, indent=2, ensure_ascii=False)
    text = _format_place(chosen)
    return text + (f"\nplot written to {data['plot']}" if plot_png is not None else "")


def _format_place(place: Any) -> str:
    lines = [f"{place.case} at {place.id}: {place.why}"]
    lines += [f"  cannot be used: {p}" for p in place.problems]
    for key, (lo, hi) in place.ranges.items():
        lines.append(f"  {key} fits {lo}..{hi}")
    for key, value in place.ids.items():
        lines.append(f"  {key}: {value}")
    return "\n".join(lines)
