"""Solve a flow MILP until its answer is certified (Algorithm 4.1 with Remark 4.3).

The MILPs guarantee the system a path from the first states of every history (Theorem 4.5,
(c6)–(c8)), but no new dead ends only for systems whose moves can be undone (Lemma 4.3, Sec.
4.2): a fuel level or a road without U-turns is not one. When the certificate finds only dead
ends, the states it found trapped join the sources of (c6)–(c8) (lazy constraints: they too
must keep a path to the goal) and the MILP is solved again, until the certificate holds, the
MILP has no answer any more (Infeasible: no cut set leaves those states a way), or
``max_excluded`` rounds. Any other failed check is a defect, never retried.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

from avtest.synthesis.certificate import Certificate, certify_result
from avtest.synthesis.flow import FlowResult, solve_flow
from avtest.synthesis.product import ProductGraphs

__all__ = [
    "CertifiedAnswer",
    "MAX_EXCLUDED",
    "add_dead_ends",
    "only_dead_ends",
    "solve_certified",
]

MAX_EXCLUDED = 50  # re-solves for cuts that would trap the system (Remark 4.3)


@dataclass
class CertifiedAnswer:
    """The last answer, its certificate, the cut sets excluded on the way and the time spent
    in the solver and the certificate (seconds)."""

    result: FlowResult
    certificate: Certificate
    excluded: list[list[int]] = field(default_factory=list)
    solve_seconds: float = 0.0
    certificate_seconds: float = 0.0
    rounds: int = 0  # re-solves with the dead ends found so far as constraints


def only_dead_ends(cert: Certificate) -> bool:
    """The certificate fails on dead ends (Cor. 4.6) alone: excluding the cut set may help."""
    return (
        not cert.no_new_dead_ends
        and cert.bypass_flow == 0
        and cert.flow_ok
        and cert.system_paths_ok
        and cert.grouping_ok
        and cert.harness_ok
    )


def add_dead_ends(keep_live: dict[int, set[int]], cert: Certificate) -> bool:
    """Add the states the certificate found trapped to ``keep_live`` (history → G_sys nodes
    that must keep a way to the goal where the test can reach them); whether any was new."""
    new = [(q, x) for q, x in cert.dead_ends if x not in keep_live.get(q, set())]
    for q, x in new:
        keep_live.setdefault(q, set()).add(x)
    return bool(new)


def solve_certified(
    pg: ProductGraphs,
    mode: str,
    static: frozenset[tuple[str, str]] = frozenset(),
    *,
    bidirectional: bool = False,
    solver: str = "auto",
    time_limit: float | None = None,
    max_excluded: int = MAX_EXCLUDED,
    progress: Callable[[int], None] | None = None,
    method: str = "auto",
) -> CertifiedAnswer:
    """MILP-STATIC/REACTIVE/MIXED on ``pg``, re-solved without each cut set whose certificate
    finds only dead ends (``progress`` is told how many are excluded). The caller decides what
    an uncertified last answer means; Infeasible and Inconsistent propagate. ``method``: as
    :func:`avtest.synthesis.flow.solve_flow`."""
    excluded: list[list[int]] = []
    keep_live: dict[int, set[int]] = {}
    t_solve = t_cert = 0.0
    rounds = 0
    flow_at_most: int | None = None  # each round only adds constraints: the flow cannot grow
    while True:
        res = solve_flow(
            pg,
            mode,
            static,
            bidirectional=bidirectional,
            solver=solver,
            time_limit=time_limit,
            exclude=excluded,
            keep_live=keep_live,
            flow_at_most=flow_at_most,
            method=method,
        )
        if res.optimal:
            flow_at_most = res.flow
        t_solve += res.seconds
        t0 = time.perf_counter()
        cert = certify_result(pg, res)
        t_cert += time.perf_counter() - t0
        answer = CertifiedAnswer(res, cert, list(excluded), t_solve, t_cert, rounds)
        if cert.holds or not only_dead_ends(cert) or rounds >= max_excluded:
            return answer
        rounds += 1
        # lazy constraints: the states found trapped must keep a path to the goal, as the
        # first states of their history do ((c6)–(c8)); a cut set that traps only states
        # already required (it cannot happen with exact constraints) is excluded (c15)
        if not add_dead_ends(keep_live, cert):
            excluded.append(list(res.cuts))
        if progress is not None:
            progress(rounds)
