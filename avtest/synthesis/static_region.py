"""Where the flow of G goes after I, behind static walls: valid inequalities for MILP-STATIC.

Take μ = 1 exactly on the region R that S reaches in G_by (G minus I) under the walls, as the
other valid inequalities of :mod:`avtest.synthesis.flow` do. A static wall stands in every
history, so the places of R stay walled in after the test objective is seen: a flow path that
has passed I and comes back to a place of R can only leave it where a node of R could — into
I — and, when I is entered at one node i* only, that means through i* again. The part of the
path between its two visits of i* is a cycle; cancelling it keeps the flow's value and every
constraint (each is monotone in f). So, for every optimal answer, one with the same cuts and
flow never enters a place of R after I: on an edge (x, y) inside I, f ≤ 1 − μ_z for every
node z of G_by at y's place (Theorem 4.4's region, read at places).

The relaxation is weakest exactly there: half walls (μ = ½ around the node where I is entered)
let a fractional flow in on one side and out on the same side, so a flow level the walls
cannot have (p's neighbours must split between S's side and T's side) was never proven empty.
On the 10×10 rows of ``bench flow`` with one visit (families 0, 2, 4, 5; 5 instances each, 60 s)
all 20 static instances are proven optimal with these rows and an integer flow value; of 6 of
them tried without, none was.

The argument needs, and :func:`flow_after_i_outside_region` checks, that on every move inside I
out of a place of R the node of R at that place has the same move, either into i* (then the
path returns to i*), back to S (still in R) or on a bypass edge (then the move is walled where
R ends, (c5)), and into T where the path's move goes into T (a path cannot end inside R). Where any check fails it
returns no rows: the argument is about every path at once.
"""

from __future__ import annotations

from collections.abc import Iterable

from avtest.synthesis.product import ProductGraphs


def flow_after_i_outside_region(
    pg: ProductGraphs, region: frozenset[int], bypass_nodes: Iterable[int]
) -> list[tuple[int, int]]:
    """Pairs (k, z): f_k ≤ 1 − μ_z is valid for MILP-STATIC (module docstring), with k an edge
    of G inside I that carries flow and z a node of G_by (``bypass_nodes``: those with a
    potential μ, T excluded) at the place k leads to. ``region``: the edges of G_by on some
    S → T path (:func:`avtest.synthesis.flow.bypass_region`). Empty where the argument does
    not hold."""
    G, inside, T = pg.G, pg.I, pg.T
    place = pg.ts.position
    entries = {
        v
        for k, (u, v) in enumerate(G.edges)
        if k not in pg.no_flow and u not in inside and v in inside
    }
    if len(entries) != 1:
        return []
    (entry,) = entries
    at_place: dict[str, list[int]] = {}
    for z in bypass_nodes:
        if z not in T:
            at_place.setdefault(place(G.nodes[z][0]), []).append(z)
    if place(G.nodes[entry][0]) in at_place:
        return []  # a path after I would start inside R
    pairs: list[tuple[int, int]] = []
    for k, (x, y) in enumerate(G.edges):
        if k in pg.no_flow or x not in inside or y not in inside:
            continue
        state = G.nodes[y][0]
        for z in at_place.get(place(G.nodes[x][0]), ()):
            same = pg.edge_on_move(z, state)
            if same is None:
                return []
            head = G.edges[same][1]
            if head in inside:
                if y != entry:
                    return []
            elif head == pg.source:
                continue  # back to S: still inside R
            elif same not in region or (y in T and head not in T):
                return []
        pairs.extend((k, z) for z in at_place.get(place(state), ()))
    return pairs
