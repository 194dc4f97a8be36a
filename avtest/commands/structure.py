"""``avtest structure show|compose|split|compare``: test structures of a campaign file, judged.

Each function returns a JSON-ready dict with at least ``valid``, ``reasons`` (sentences),
``objective``, ``system`` and ``tester``; :func:`render` turns it into text for people.
"""

from __future__ import annotations

from collections.abc import Sequence

from avtest.campaign.files import CampaignFile, LoadedTest, load_campaign
from avtest.contracts.arena import Arena
from avtest.contracts.structure import KINDS, TestStructure, temporal_constraint_refinement
from avtest.errors import CampaignError

__all__ = ["show", "compose", "split", "compare", "render"]


def _describe(t: TestStructure, arena: Arena) -> dict:
    validity = t.check(arena)
    tester = t.tester()
    return {
        "name": t.name,
        "arena": arena.name,
        "valid": validity.valid,
        "reasons": validity.reasons,
        "cores": [[{"from": o, "formula": f} for o, f in core] for core in validity.cores],
        "objective": t.objective.to_json(),
        "system": t.system.to_json(),
        "tester": tester.to_json(),
        "environment": str(t.environment_spec()),
        "witness": None if validity.witness is None else validity.witness.to_json(),
        "witness_text": None if validity.witness is None else str(validity.witness),
    }


def show(path: str, test_id: str | None = None) -> dict:
    """Every test of the file (or one), with its contracts and validity."""
    cf = load_campaign(path)
    ids = [test_id] if test_id is not None else list(cf.tests)
    out = []
    for tid in ids:
        lt = cf.test(tid)
        d = _describe(lt.structure, lt.arena)
        d.update(id=tid, source=lt.source, notes=lt.notes)
        out.append(d)
    if test_id is not None:
        return out[0]
    return {"campaign": cf.name, "valid": all(d["valid"] for d in out), "reasons": [], "tests": out}


def _tests(cf: CampaignFile, ids: Sequence[str]) -> list[LoadedTest]:
    tests = [cf.test(i) for i in ids]
    for t in tests[1:]:
        if t.arena is not tests[0].arena:
            raise CampaignError(
                f"tests {tests[0].id} and {t.id} are over different arenas "
                f"({tests[0].arena.name}, {t.arena.name})",
                cf.path,
            )
    return tests


def compose(path: str, ids: Sequence[str], temporal_constraints: bool = True) -> dict:
    """t1 ‖ … ‖ tn (Def. 3.9) with Section 3.4's checks and Proposition 3.3's refinement."""
    cf = load_campaign(path)
    if len(ids) < 2:
        raise CampaignError("compose needs at least two test ids", cf.path)
    tests = _tests(cf, ids)
    arena = tests[0].arena
    composed = tests[0].structure
    for t in tests[1:]:
        composed = composed.compose(t.structure)
    notes: list[str] = []
    unrefined = None
    if temporal_constraints:
        refined, notes = temporal_constraint_refinement(
            composed, [t.structure for t in tests], arena
        )
        if notes:
            unrefined, composed = composed, refined
    d = _describe(composed, arena)
    d.update(operation="compose", tests=list(ids), notes=notes)
    if unrefined is not None:
        d["unrefined_objective"] = unrefined.objective.to_json()
    return d


def split(path: str, whole: str, unit: str, kind: str = "both", refine: bool = True) -> dict:
    """t / t1 (Proposition 3.2) or Section 3.5's objective/system quotient, refined as in Ex. 3.2."""
    cf = load_campaign(path)
    if kind not in KINDS:
        raise CampaignError(f"unknown split kind {kind!r}: use one of {', '.join(KINDS)}", cf.path)
    t, t1 = _tests(cf, [whole, unit])
    raw = t.structure.split(t1.structure, kind)
    result = t.structure.refined_split(t1.structure, kind) if refine else raw
    d = _describe(result, t.arena)
    d.update(operation="split", tests=[whole, unit], kind=kind)
    d["quotient"] = {"objective": raw.objective.to_json(), "system": raw.system.to_json()}
    if refine:
        d["refines_quotient"] = bool(result.refines(raw, t.arena))
    return d


def compare(path: str, a: str, b: str) -> dict:
    """Refinement both ways (Def. 3.7): equivalent, strictly below, strictly above, or incomparable."""
    cf = load_campaign(path)
    ta, tb = _tests(cf, [a, b])
    arena = ta.arena
    ab = ta.structure.refines(tb.structure, arena)
    ba = tb.structure.refines(ta.structure, arena)
    if ab and ba:
        relation = f"{a} and {b} are equivalent"
    elif ab:
        relation = f"{a} < {b}: {a} strictly refines {b}"
    elif ba:
        relation = f"{b} < {a}: {b} strictly refines {a}"
    else:
        relation = f"{a} and {b} are incomparable"
    d = {
        "operation": "compare",
        "tests": [a, b],
        "valid": True,
        "reasons": [relation],
        "relation": relation,
        "a_refines_b": ab.holds,
        "b_refines_a": ba.holds,
        "counterexample_a_refines_b": None if ab.lasso is None else str(ab.lasso),
        "counterexample_b_refines_a": None if ba.lasso is None else str(ba.lasso),
        "a": {
            "objective": ta.structure.objective.to_json(),
            "system": ta.structure.system.to_json(),
        },
        "b": {
            "objective": tb.structure.objective.to_json(),
            "system": tb.structure.system.to_json(),
        },
    }
    d["objective"], d["system"] = d["a"]["objective"], d["a"]["system"]
    d["tester"] = ta.structure.tester().to_json()
    return d


def _contract_text(c: dict) -> str:
    return f"assume {c['assume']}\n               guarantee {c['guarantee']}"


def render(d: dict) -> str:
    """A result as text: contracts, verdict, reasons, notes, a witness or counterexample."""
    if (
        "tests" in d
        and isinstance(d["tests"], list)
        and d["tests"]
        and isinstance(d["tests"][0], dict)
    ):
        return "\n".join(render(t) for t in d["tests"])
    lines = []
    op = d.get("operation")
    if op == "compare":
        lines.append(d["relation"])
        for key, label in (
            ("counterexample_a_refines_b", "a ≤ b"),
            ("counterexample_b_refines_a", "b ≤ a"),
        ):
            if d[key]:
                lines.append(f"  {label} fails on: {d[key]}")
        return "\n".join(lines)
    title = d.get("id") or d.get("name") or ""
    if op == "compose":
        title = " ‖ ".join(d["tests"])
    elif op == "split":
        title = f"{d['tests'][0]} / {d['tests'][1]} ({d['kind']})"
    lines.append(f"{title}: {'valid' if d['valid'] else 'INVALID'} (arena {d['arena']})")
    for note in d.get("notes", []):
        lines.append(f"  note: {note}")
    lines.append(f"  objective    {_contract_text(d['objective'])}")
    lines.append(f"  system       {_contract_text(d['system'])}")
    lines.append(f"  tester       {_contract_text(d['tester'])}")
    if "quotient" in d:
        lines.append(f"  quotient     objective {d['quotient']['objective']}")
        lines.append(f"               system    {d['quotient']['system']}")
    for r in d["reasons"]:
        lines.append(f"  reason: {r}")
    if d.get("witness_text"):
        lines.append(f"  example execution: {d['witness_text']}")
    return "\n".join(lines)
