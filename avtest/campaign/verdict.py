"""Verdicts from a logged discrete trace (Def. 3.4): pass, fail, inconclusive, error.

The trace is judged with the monitors of :mod:`avtest.logic.monitor` (finite trace extended by
its last step). In order:

1. the system's assumptions: if the test environment broke them, the run says nothing about the
   system (``inconclusive``: a defect of the test);
2. the system's guarantees: one violated conjunct makes the run a ``fail``, named with the step
   where it first fails;
3. the test objective: not observed → ``inconclusive`` (never blamed on the system);
4. otherwise ``pass``: the objective was observed and the system was correct.

Besides the test structure's own guarantees, a run whose trace has the simulator's
``collision`` label (SUMO: the system's car in a collision SUMO reported, at any SUMO step) is
judged with the safety guarantee every system has, :data:`NO_COLLISION` (``G !collision``).
"""

from __future__ import annotations

from collections.abc import Sequence

from avtest.contracts.arena import Arena
from avtest.contracts.structure import TestStructure
from avtest.logic.ltl import TRUE, And, Formula, Globally, is_propositional
from avtest.logic.monitor import positions

__all__ = ["judge", "VERDICTS", "NO_COLLISION"]

NO_COLLISION = "G !collision"  # the safety guarantee of every system (simulator's collisions)

VERDICTS = ("pass", "fail", "inconclusive", "error")


def _conjuncts(f: Formula) -> list[Formula]:
    return list(f.args) if isinstance(f, And) else ([] if f == TRUE else [f])


def _rests_on(f: Formula, arena: Arena) -> str:
    """What a failure of ``f`` at its step rests on: ``step`` for G ψ with ψ a state formula
    (ψ is false there; a cause lies at or before it), ``suffix`` otherwise (the step and the
    steps after it: for G(p -> F q), p there and no q after)."""
    g = arena.expand(f)
    body = f.arg if isinstance(f, Globally) else g.arg if isinstance(g, Globally) else None
    return "step" if body is not None and is_propositional(arena.expand(body)) else "suffix"


def _first_failure(f: Formula, arena: Arena, trace: Sequence[dict]) -> int | None:
    """None if f holds on the trace; else the step where it fails (for G ψ: first step ψ fails)."""
    g = arena.expand(f)
    if positions(g, trace)[0]:
        return None
    if isinstance(f, Globally) or isinstance(g, Globally):  # also a name defined as G ψ
        inner = positions(arena.expand(f.arg if isinstance(f, Globally) else g.arg), trace)
        for k, ok in enumerate(inner):
            if not ok:
                return k
    return 0


def judge(structure: TestStructure, arena: Arena, trace: Sequence[dict]) -> dict:
    """The verdict of one run: verdict, reason, and every monitor's value (and failing step)."""
    monitors: list[dict] = []
    groups = (
        ("assumption", structure.system.assume),
        ("guarantee", structure.system.guarantee),
        ("objective", structure.objective.guarantee),
    )
    failed: dict[str, list[dict]] = {"assumption": [], "guarantee": [], "objective": []}
    for role, formula in groups:
        for c in _conjuncts(formula):
            step = _first_failure(c, arena, trace)
            entry = {"role": role, "formula": str(c), "holds": step is None, "step": step}
            if step is not None:
                entry["rests_on"] = _rests_on(c, arena)
            monitors.append(entry)
            if step is not None:
                failed[role].append(entry)
        if role == "guarantee" and trace and "collision" in trace[0]:
            step = next((k for k, s in enumerate(trace) if s["collision"]), None)
            entry = {"role": role, "formula": NO_COLLISION, "holds": step is None, "step": step}
            if step is not None:
                entry["rests_on"] = "step"
            monitors.append(entry)
            if step is not None:
                failed[role].append(entry)
    if failed["assumption"]:
        m = failed["assumption"][0]
        verdict = "inconclusive"
        reason = (
            f"the test environment broke the system's assumption {m['formula']} at step "
            f"{m['step']}: the run says nothing about the system"
        )
    elif failed["guarantee"]:
        m = failed["guarantee"][0]
        verdict = "fail"
        reason = f"the system violated its guarantee {m['formula']} at step {m['step']}"
        others = [f"{o['formula']} at step {o['step']}" for o in failed["guarantee"][1:]]
        if others:
            reason += "; also " + ", ".join(others)
    elif failed["objective"]:
        m = failed["objective"][0]
        verdict = "inconclusive"
        reason = (
            f"the test objective {m['formula']} was not observed (from step {m['step']}): "
            "a defect of the test, not of the system"
        )
    else:
        verdict = "pass"
        reason = "the test objective was observed and the system met its guarantees"
    return {"verdict": verdict, "reason": reason, "monitors": monitors, "steps": len(trace)}
