"""``avtest plan FILE``: the fewest runs that cover a campaign's unit tests, as a campaign file.

Reads the unit tests of a campaign file (its ``[tests]`` library units and inline contracts;
compositions, splits and ``[[run]]`` entries are not read), finds the cheapest set of runs that
covers every unit (:mod:`avtest.campaign.cover`), and writes a runnable campaign with one
``[[run]]`` per chosen combination, the input's ``[campaign]``, ``[sut]`` and ``[scenario]``
settings, and a comment on what each run covers. The written file is checked as
``avtest run`` would check it before it is renamed into place.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path
from typing import Any

from avtest.atomic import temporary_path
from avtest.campaign.cover import CoverPlan, plan_cover, subset_count, unit_tests
from avtest.campaign.files import load_campaign
from avtest.errors import AvtestError, CampaignError
from avtest.progress import progress_bar
from avtest.tomlfile import read_toml

__all__ = ["plan", "render", "default_out", "toml_value"]


def default_out(path: Path) -> Path:
    """``campaigns/x.toml`` → ``campaigns/x-plan.toml``."""
    return path.with_name(f"{path.stem}-plan.toml")


def plan(path: str | Path, out: str | Path | None = None, solver: str = "auto") -> dict:
    """Plan the campaign at ``path`` and write the planned campaign to ``out`` (default
    :func:`default_out`); the plan as a JSON-ready dict (``runs``, ``units`` with the runs
    that observe each, ``pairs``, ``uncovered``, ``out``)."""
    path = Path(path)
    cf = load_campaign(path)
    out_path = Path(out) if out is not None else default_out(path)
    if out_path.resolve() == path.resolve():
        raise CampaignError("--out is the campaign file itself: choose another name", path)
    if not out_path.parent.is_dir():
        raise CampaignError(f"--out: the folder {str(out_path.parent)!r} does not exist", path)
    costs = cf.settings.get("plan", {})
    total = subset_count(unit_tests(cf))
    with progress_bar("checking combinations", total, lines=True) as advance:
        cover = plan_cover(
            cf,
            costs.get("cost"),
            costs.get("unit_cost"),
            costs.get("merge_cost", 0.0),
            advance=advance,
            solver=solver,
        )
    result = _result(cf.name, path, cover, cf.settings.get("seeds", [1]))
    if cover.chosen:
        text = campaign_text(path, out_path, cover, result)
        _write_checked(out_path, text)
        result["out"] = str(out_path)
    else:
        result["out"] = None
    return result


def _result(name: str, path: Path, cover: CoverPlan, seeds: list[int]) -> dict:
    coverage = cover.coverage()
    return {
        "campaign": name,
        "file": str(path),
        "units": [
            {
                "id": u,
                "arena": arena,
                "refines": cover.refines.get(u, []),
                "runs": [i + 1 for i in coverage[u]],
            }
            for u, arena in cover.units.items()
        ],
        "runs": [
            {
                "index": i + 1,
                "units": list(c.units),
                "arena": c.arena,
                "covers": [u for u in cover.units if u in c.covers],
                "cost": cover.costs[c.units],
                "notes": list(c.notes),
            }
            for i, c in enumerate(cover.chosen)
        ],
        "pairs": [
            {"first": p.first, "second": p.second, "status": p.status, "reason": p.reason}
            for p in cover.pairs
        ],
        "uncovered": cover.uncovered,
        "arenas": sorted(set(cover.units.values())),
        "checked": len(cover.combinations),
        "valid": sum(c.valid for c in cover.combinations),
        "total_cost": round(cover.total_cost, 9),
        "seeds": list(seeds),
        "solver": cover.solver,
    }


# --- the planned campaign file ----------------------------------------------------------------

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def toml_value(value: Any) -> str:
    """A value as TOML text (strings, numbers, booleans, lists, tables as inline tables)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if value != value:
            return "nan"
        if value in (float("inf"), float("-inf")):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        # JSON's escapes are TOML's basic-string escapes; TOML also wants DEL escaped
        return json.dumps(value, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        if not value:
            return "{}"
        return "{ " + ", ".join(f"{_key(k)} = {toml_value(v)}" for k, v in value.items()) + " }"
    raise TypeError(f"no TOML form for a {type(value).__name__}")


def _key(key: str) -> str:
    return key if _BARE_KEY.fullmatch(key) else toml_value(key)


def campaign_text(path: Path, out: Path, cover: CoverPlan, result: dict) -> str:
    """The planned campaign: the input's settings and unit tests, one ``[[run]]`` per chosen
    combination, with comments on what each covers."""
    data, _, _ = read_toml(path, "campaign file")
    settings = dict(data.get("campaign", {}))
    settings["name"] = f"{settings.get('name', path.stem)}-plan"
    sut = dict(data.get("sut", {}))
    if "system" in sut:  # found as `avtest run` finds it: keep it pointing at the same file
        system = Path(sut["system"])
        if not system.is_absolute():
            beside = path.resolve().parent / system
            target = beside if beside.exists() else system.resolve()
            sut["system"] = os.path.relpath(target.resolve(), out.resolve().parent)
    n_units, n_runs = len(cover.units), len(cover.chosen)
    lines = [
        f"# Planned by `avtest plan {path}`: {n_runs} run{'s' * (n_runs != 1)} "
        f"cover{'s' * (n_runs == 1)} "
        f"{n_units - len(cover.uncovered)} of {n_units} unit tests "
        f"(cost {result['total_cost']:g} per seed; {result['checked']} combinations checked, "
        f"{result['valid']} valid).",
        "# A combination is composed (Def. 3.9) with Proposition 3.3's temporal constraint",
        "# where it applies; a unit refined by another (Def. 3.7) is covered by it.",
        "#",
        "# unit test -> runs that observe it",
    ]
    for u in result["units"]:
        runs = ", ".join(map(str, u["runs"])) or "none: " + cover.uncovered.get(u["id"], "")
        lines.append(f"#   {u['id']}: {runs}")
    lines += ["", "[campaign]"]
    lines += [f"{_key(k)} = {toml_value(v)}" for k, v in settings.items()]
    if sut:
        lines += ["", "[sut]"] + [f"{_key(k)} = {toml_value(v)}" for k, v in sut.items()]
    scenario = data.get("scenario", {})
    if scenario:
        lines += ["", "[scenario]"] + [f"{_key(k)} = {toml_value(v)}" for k, v in scenario.items()]
    raw_tests = data.get("tests", {})
    lines += ["", "[tests]"]
    lines += [f"{_key(u)} = {toml_value(raw_tests[u])}" for u in cover.units]
    for run in result["runs"]:
        covers = ", ".join(run["covers"])
        lines += [
            "",
            f"# run {run['index']} ({run['arena']}, cost {run['cost']:g}): covers {covers}",
        ]
        lines += [f"# {note}" for note in run["notes"]]
        lines.append("[[run]]")
        if len(run["units"]) == 1:
            lines.append(f"test = {toml_value(run['units'][0])}")
        else:
            lines.append(f"compose = {toml_value(run['units'])}")
    return "\n".join(lines) + "\n"


def _write_checked(out: Path, text: str) -> None:
    """Write the planned campaign to a temporary name, check it as ``avtest run`` would (every
    key, structure, strategy, network and system), then rename it onto ``out``."""
    from avtest.campaign.plan import plan_campaign

    tmp = temporary_path(out.with_suffix(".toml"))
    try:
        tmp.write_text(text, encoding="utf-8")
        checked = tmp.with_name(f".{out.stem}.check.toml")
        os.replace(tmp, checked)  # a .toml name: read as a campaign file
        tmp = checked
        try:
            plan_campaign(load_campaign(checked))
        except AvtestError as e:  # pragma: no cover - a planner bug, not a user error
            raise CampaignError(f"the planned campaign does not load: {e.one_line()}") from None
        os.replace(checked, out)
    finally:
        tmp.unlink(missing_ok=True)


# --- text --------------------------------------------------------------------------------------


def render(result: dict) -> str:
    """The plan for people: the runs, the coverage table, the pairs not merged and why."""
    n_units, runs = len(result["units"]), result["runs"]
    covered = n_units - len(result["uncovered"])
    head = (
        f"{result['file']}: {n_units} unit tests over {len(result['arenas'])} arena"
        f"{'s' * (len(result['arenas']) != 1)} -> {len(runs)} run{'s' * (len(runs) != 1)} per "
        f"seed (cost {result['total_cost']:g}); {covered} of {n_units} units covered; "
        f"{result['checked']} combinations checked, {result['valid']} valid"
    )
    lines = [head, "", "runs:"]
    width = max((len(" ‖ ".join(r["units"])) for r in runs), default=4)
    for r in runs:
        name = " ‖ ".join(r["units"])
        extra = [u for u in r["covers"] if u not in r["units"]]
        also = f"  (also covers {', '.join(extra)}: refined)" if extra else ""
        lines.append(f"  {r['index']:>2}  {name:<{width}}  {r['arena']}, cost {r['cost']:g}{also}")
        lines += [f"        {note}" for note in r["notes"]]
    lines += ["", "coverage (unit test -> runs that observe it):"]
    uw = max(len(u["id"]) for u in result["units"])
    for u in result["units"]:
        runs_of = ", ".join(map(str, u["runs"]))
        why = result["uncovered"].get(u["id"])
        lines.append(f"  {u['id']:<{uw}}  {runs_of if runs_of else 'not covered: ' + str(why)}")
    apart = [p for p in result["pairs"] if p["status"] != "merged"]
    if apart:
        lines += ["", "pairs not merged:"]
        for p in apart:
            lines.append(f"  {p['first']} ‖ {p['second']}: {p['reason']}")
    by_arena: dict[str, list[str]] = {}
    for u in result["units"]:
        by_arena.setdefault(u["arena"], []).append(u["id"])
    if len(by_arena) > 1:
        groups = "; ".join(f"{a}: {', '.join(ids)}" for a, ids in by_arena.items())
        lines += [
            "",
            "units over different arenas never compose (different systems and roads): " + groups,
        ]
    lines.append("")
    lines.append(
        f"wrote {result['out']}  (avtest run {result['out']})"
        if result["out"]
        else "wrote nothing: no unit test can be run"
    )
    return "\n".join(lines)
