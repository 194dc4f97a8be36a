"""What one cut is: the physical move it blocks and where it stands (c9, Sec. 4.6).

A cut on an edge of G is one decision about a place-to-place move — in every history for a
static obstacle, in one history for a reactive one — never about a level of a state variable
such as fuel. The flow MILPs, the certificate and the SAT search over walls share these.
"""

from __future__ import annotations

from avtest.synthesis.product import ProductGraphs


def physical_move(pg: ProductGraphs, tr: tuple[str, str]) -> tuple[str, str]:
    """The place-to-place move of a transition of T: its states' positions (a state variable
    such as a fuel level is no place, so every fuel level's move between two cells is the
    same move)."""
    return pg.ts.position(tr[0]), pg.ts.position(tr[1])


def cut_key(
    pg: ProductGraphs, k: int, static_transitions: frozenset[tuple[str, str]]
) -> tuple[object, tuple[str, str]]:
    """The decision a cut on edge k of G is: its physical move, in every history for a static
    transition (c9: an obstacle that is there from the start), in the history of its source
    node otherwise (a reactive obstacle reacts to the history variable, not to fuel)."""
    tr = pg.G.transition(k)
    where = "static" if tr in static_transitions else pg.history(pg.G.edges[k][0])
    return where, physical_move(pg, tr)


def sys_move_walls(
    pg: ProductGraphs, group_of: dict[int, int], static_transitions: frozenset[tuple[str, str]]
) -> list[int | None]:
    """Per edge of G_sys, the static wall (cut group index, ``group_of`` maps G edges to
    groups) that blocks its move, or None: a harness move whose physical move is the move of
    some cut group's G edge (c9: a wall stands at every fuel level, also where G has no edge
    of that level)."""
    wall_of: dict[tuple[str, str], int] = {}
    for k, gi in group_of.items():
        wall_of.setdefault(cut_key(pg, k, static_transitions)[1], gi)
    Gs, harness = pg.G_sys, pg.ts.harness
    out: list[int | None] = []
    for a, b in Gs.edges:
        tr = (Gs.nodes[a][0], Gs.nodes[b][0])
        out.append(wall_of.get(physical_move(pg, tr)) if tr in harness else None)
    return out
