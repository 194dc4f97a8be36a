"""Planning a campaign: every run it asks for, checked before anything runs.

One plan for every simulator. A run is a test structure (a library unit, inline contracts, a
composition or a split), a seed, a system under test and a tester strategy, on the grounding of
its case in the campaign's simulator (``sumo``, or ``highway-env`` for ``avtest quick`` and
``quick = true``). In highway-env the system under test is a policy ``obs -> action``: what a
SUMO campaign says that it cannot honour is noted, not an error (the ``[sut]`` and ``[[run]]``
system keys are ignored, runs that then differ in nothing are run once, a strategy the
grounding lacks runs as the case's default).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from avtest.campaign.files import CampaignFile
from avtest.contracts.structure import TestStructure, temporal_constraint_refinement
from avtest.errors import AvtestError, CampaignError, SpecError
from avtest.scenarios import case as library_case
from avtest.sim.component_av import ComponentAV
from avtest.sim.groundings import grounding_class
from avtest.sim.systems import check_sut_spec

__all__ = ["PlannedRun", "plan_campaign", "campaign_simulator", "structure_of"]

HIGHWAY = "highway-env"


@dataclass
class PlannedRun:
    """One run of the campaign: a test structure, a seed, a system under test, a simulator."""

    index: int
    test: str
    structure: TestStructure | None
    case: str
    seed: int
    sut: str  # a SUMO system kind, or the highway-env policy
    faults: list[str]
    params: dict[str, Any]
    strategy: str
    invalid: str | None = None
    system_file: Path | None = None  # components to diagnose a failure with (Chapter 5)
    simulator: str = "sumo"
    network: Path | None = None  # the network: a folder or a .net.xml (SUMO)
    place: Any = None  # the Place on it (a case whose grounding finds places), found once here
    render: str | None = None  # write an animation of this run there (highway-env)
    scenario: dict[str, Any] = field(default_factory=dict)  # parameters fixed or narrowed
    number: int | None = None  # its number in the campaign (its log's prefix); None: its place


def campaign_simulator(cf: CampaignFile, simulator: str | None = None) -> str:
    """The simulator the campaign runs in: given, else highway-env for ``quick = true``."""
    if simulator is not None:
        return simulator
    return HIGHWAY if cf.settings.get("quick", False) else "sumo"


def _network_dir(cf: CampaignFile, name: str) -> Path:
    from avtest.sim.networks import networks_dir

    beside = cf.path.resolve().parent.parent / "networks" / name
    if (beside / f"{name}.net.xml").is_file():
        return beside
    return networks_dir() / name


def plan_campaign(
    cf: CampaignFile,
    seed: int | None = None,
    simulator: str | None = None,
    policy: str = "rule",
    notes: list[str] | None = None,
) -> list[PlannedRun]:
    """Every run the campaign asks for, checked; CampaignError (file, line) on a bad input.

    ``notes`` (a list) receives what the simulator ignores (highway-env: the SUMO system keys).
    """
    simulator = campaign_simulator(cf, simulator)
    notes = notes if notes is not None else []
    if not cf.runs:
        raise CampaignError("the campaign has no [[run]] entries: nothing to run", cf.path)
    seeds = [seed] if seed is not None else list(cf.settings.get("seeds", [1]))
    highway = simulator == HIGHWAY
    if highway:
        _note_ignored(cf, policy, notes)
    else:
        _check_sut(cf)
    system_file = None if highway else _system_file(cf)
    sut_kind = cf.sut.get("kind", "component-av")
    planned: list[PlannedRun] = []
    seen: set[tuple] = set()
    for spec in cf.runs:
        s = spec.spec
        where = f"[[run]] {spec.index + 1}" + (f" (line {spec.line})" if spec.line else "")
        structure, name, case, invalid = structure_of(cf, s)
        try:
            grounding = grounding_class(case, simulator)
        except SpecError as e:
            raise CampaignError(e.one_line(), cf.path, spec.line) from None
        strategy = _strategy(cf, spec, case, highway, where, notes)
        if highway:
            keys = [k for k in ("sut", "faults") if k in s]
            if keys:
                notes.append(f"{where}: {', '.join(keys)} ignored (the policy is the system)")
            kind, faults, params, net_dir, places = policy, [], {}, None, [None]
        else:
            kind, faults, params = _run_system(cf, spec, case)
            net_dir, places = _run_places(cf, spec, case, grounding, notes)
        scenario = _scenario(cf, spec, case)
        run_seeds = s.get("seeds", seeds) if seed is None else seeds
        if invalid is not None:
            run_seeds = run_seeds[:1]  # an invalid test is reported once, and not run
        dropped: list[int] = []
        if highway or invalid is not None:
            places = places[:1]
        for place in places:
            for sd in run_seeds:
                key = (name, case, strategy, sd, kind, tuple(faults))
                if highway and key in seen:
                    dropped.append(sd)
                    continue
                seen.add(key)
                planned.append(
                    PlannedRun(
                        spec.index,
                        name,
                        structure,
                        case,
                        sd,
                        kind,
                        faults,
                        params,
                        strategy,
                        invalid,
                        system_file if kind == sut_kind else None,
                        simulator,
                        net_dir,
                        place,
                        scenario=scenario,
                    )
                )
        if dropped:
            notes.append(
                f"{where}: not run again, the same test and strategy already run with seeds "
                f"{', '.join(map(str, dropped))}"
            )
    _check_scenario_keys(cf, {pr.case for pr in planned})
    return planned


def _note_ignored(cf: CampaignFile, policy: str, notes: list[str]) -> None:
    ignored = sorted(k for k in ("kind", "faults", "params", "system") if k in cf.sut)
    if ignored:
        notes.append(
            f"[sut] {', '.join(ignored)} ignored: in highway-env the system under test is the "
            f"policy {policy!r}"
        )
    if "network" in cf.settings:
        notes.append(
            f"[campaign] network {cf.settings['network']!r} ignored: highway-env builds each "
            "case's own road"
        )


def _check_sut(cf: CampaignFile) -> None:
    network = cf.settings.get("network")  # optional: each case has its own network
    if network is not None:
        _network_path(cf, network, cf.line("campaign", "network"))
    kind = cf.sut.get("kind", "component-av")
    try:
        check_sut_spec(kind, list(cf.sut.get("faults", [])), cf.path.resolve().parent)
    except AvtestError as e:
        raise CampaignError(e.one_line(), cf.path, cf.line("sut")) from None


def _check_run_sut(cf: CampaignFile, spec: Any, kind: str, faults: list[str], case: str) -> None:
    """The run's system and faults: known, and every fault one that acts in the run's case."""
    try:
        check_sut_spec(kind, faults, cf.path.resolve().parent, case)
    except AvtestError as e:
        s = spec.spec
        about_faults = "fault" in str(e) and "cannot import" not in str(e)
        if about_faults:
            where = ("run", spec.index, "faults") if "faults" in s else ("sut", "faults")
        else:
            where = ("run", spec.index, "sut") if "sut" in s else ("sut", "kind")
        line = cf.line(*where) or spec.line
        raise CampaignError(e.one_line(), cf.path, line) from None


def _scenario(cf: CampaignFile, spec: Any, case: str) -> dict[str, Any]:
    """The scenario parameters a run fixes or narrows ([[run]] scenario over [scenario]),
    checked against the case's (a [scenario] key the case does not sample is left to the
    cases that do)."""
    common = dict(cf.settings.get("scenario", {}))
    own = dict(spec.spec.get("scenario", {}))
    c = library_case(case)
    sampled = {n for n, p in c.parameters.items() if p.sampled}
    given = {k: v for k, v in common.items() if k in sampled}
    given.update(own)
    for key, value in given.items():  # names and ranges, one at a time for the line
        try:
            c.sample(0, {key: value})
        except SpecError as e:
            where = ("run", spec.index, "scenario") if key in own else ("scenario", key)
            raise CampaignError(e.one_line(), cf.path, cf.line(*where) or spec.line) from None
    return given


def _check_scenario_keys(cf: CampaignFile, cases: set[str]) -> None:
    """Every [scenario] key is a parameter that some case of the campaign samples."""
    sampled = {n for c in cases for n, p in library_case(c).parameters.items() if p.sampled}
    for key in cf.settings.get("scenario", {}):
        if key not in sampled:
            raise CampaignError(
                f"[scenario] {key!r} is no scenario parameter of this campaign's cases "
                f"(they sample: {', '.join(sorted(sampled)) or 'none'})",
                cf.path,
                cf.line("scenario", key),
            )


def _run_system(cf: CampaignFile, spec: Any, case: str) -> tuple[str, list[str], dict]:
    """A SUMO run's system under test: its kind, faults and params ([[run]] over [sut]),
    checked."""
    s = spec.spec
    kind = s.get("sut", cf.sut.get("kind", "component-av"))
    faults = list(s.get("faults", cf.sut.get("faults", [])))
    params = dict(cf.sut.get("params", {}))
    _check_run_sut(cf, spec, kind, faults, case)
    _check_params(cf, case, params, kind)
    return kind, faults, params


def _check_params(cf: CampaignFile, case: str, params: dict[str, Any], kind: str) -> None:
    """[sut] params that are parameters of the run's case must be in their range; those of a
    built-in system must be its own (numbers)."""
    c = library_case(case)
    if params.get("visibility", "high") not in ("low", "high"):
        raise CampaignError(
            f"[sut] params visibility must be low or high, not {params['visibility']!r}",
            cf.path,
            cf.line("sut", "params"),
        )
    if kind == "component-av":
        try:
            own = tuple(n for n, p in c.parameters.items() if not p.sampled)
            ComponentAV.check_params(params, own)
        except SpecError as e:
            raise CampaignError(e.one_line(), cf.path, cf.line("sut", "params")) from None
    for key, parameter in c.parameters.items():
        if key in params:
            try:
                parameter.check(params[key], f"[sut] params {key} of case {case}")
            except SpecError as e:
                raise CampaignError(e.one_line(), cf.path, cf.line("sut", "params")) from None


def _strategy(
    cf: CampaignFile, spec: Any, case: str, lenient: bool, where: str, notes: list[str]
) -> str:
    """The run's tester strategy: given or the case's default; one the case lacks is an error,
    or (``lenient``: highway-env) a note and the default."""
    c = library_case(case)
    default = c.default_strategy()
    strategy = spec.spec.get("strategy", default)
    if strategy in c.strategies:
        return strategy
    if lenient:
        notes.append(
            f"{where}: strategy {strategy!r} has no highway-env grounding for {case}; "
            f"runs with {default!r}"
        )
        return default
    raise CampaignError(
        f"strategy {strategy!r} is not available for {case} yet "
        f"(available: {', '.join(c.strategies)})",
        cf.path,
        spec.line,
    )


def _network_path(cf: CampaignFile, network: str, line: int | None) -> Path:
    """A network a campaign names: a ``.net.xml`` path (relative to the campaign file's folder)
    or the name of a shipped network (its folder); CampaignError when there is none."""
    if network.endswith(".net.xml") or "/" in network or "\\" in network:
        path = Path(network).expanduser()
        path = path if path.is_absolute() else cf.path.resolve().parent / path
        if not path.is_file():
            raise CampaignError(f"network {network!r}: no such file ({path})", cf.path, line)
        return path
    net_dir = _network_dir(cf, network)
    if not (net_dir / f"{network}.net.xml").is_file():
        raise CampaignError(
            f"network {network!r} not found (looked in {net_dir.parent}; a file of your own: "
            'network = "path/to/road.net.xml", relative to the campaign file)',
            cf.path,
            line,
        )
    return net_dir


def _run_places(
    cf: CampaignFile, spec: Any, case: str, grounding: Any, notes: list[str]
) -> tuple[Path | None, list[Any]]:
    """The network of a [[run]] (its ``network``, else [campaign]'s, else the case's own) and
    its places (``place``: an id, "all" or a list; none given: the first usable place), checked
    with the case's finder; CampaignError naming the places there are, or why none fits."""
    s = spec.spec
    network = s.get("network", cf.settings.get("network"))
    place = s.get("place", cf.settings.get("place"))
    line = spec.line if "network" in s or "place" in s else cf.line("campaign", "network")
    finds = getattr(grounding, "finds_places", lambda: False)()
    if not finds:
        if place is not None and "place" in s:
            raise CampaignError(f"case {case} does not choose places", cf.path, spec.line)
        own = grounding.network
        if own is None:
            return None, [None]
        if network is not None and network != own:
            raise CampaignError(
                f"case {case} runs on network {own} only, not {network}", cf.path, line
            )
        return _network_path(cf, own, spec.line), [None]
    if network is None:
        if grounding.network is None:
            raise CampaignError(f"case {case} needs a network = …", cf.path, spec.line)
        network = grounding.network
    path = _network_path(cf, network, line)
    from avtest.sim.sumo.common import first_place, places_on

    try:
        found = places_on(grounding, path)
    except AvtestError as e:
        raise CampaignError(e.one_line(), cf.path, line) from None
    usable = [p for p in found if p.usable]
    name = Path(network).name.removesuffix(".net.xml")
    why = "; ".join(f"{p.id}: {', '.join(p.problems)}" for p in found if not p.usable)
    if not found:
        raise CampaignError(f"network {name} has no place for case {case}", cf.path, line)
    if place is None:
        if not usable:
            raise CampaignError(
                f"network {name} has no usable place for case {case} ({why})", cf.path, line
            )
        return path, [first_place(grounding, name, [p for p in found if p.usable])]
    if place == "all":
        if not usable:
            raise CampaignError(
                f"network {name} has no usable place for case {case} ({why})", cf.path, line
            )
        if why:
            notes.append(f"[[run]] {spec.index + 1}: {case} not run at {why}")
        return path, [p for p in found if p.usable]
    wanted = [place] if isinstance(place, str) else list(place)
    chosen = []
    for ident in wanted:
        match = next((p for p in found if p.id == ident), None)
        if match is None:
            raise CampaignError(
                f"network {name} has no place {ident!r} for case {case} "
                f"(it has: {', '.join(p.id for p in found)})",
                cf.path,
                line,
            )
        if not match.usable:
            raise CampaignError(
                f"network {name}: place {ident} cannot hold case {case} "
                f"({', '.join(match.problems)})",
                cf.path,
                line,
            )
        chosen.append(match)
    return path, chosen


def _system_file(cf: CampaignFile) -> Path | None:
    """The [sut] system file (components for diagnostics), checked; None if not given."""
    name = cf.sut.get("system")
    if name is None:
        return None
    from avtest.diagnostics.system_file import load_system

    path = Path(name)
    if not path.is_absolute():
        beside = cf.path.resolve().parent / path
        path = beside if beside.exists() else path
    if not path.is_file():
        raise CampaignError(f"system file {name!r} not found", cf.path, cf.line("sut", "system"))
    load_system(path)  # its own errors name its file and line
    return path


def structure_of(cf: CampaignFile, s: dict) -> tuple[TestStructure, str, str, str | None]:
    """A [[run]]'s test structure, its name, its case and why it is invalid (None: valid)."""
    if "test" in s:
        lt = cf.test(s["test"])
        structure, name = lt.structure, s["test"]
        arena = lt.arena
    elif "compose" in s:
        parts = [cf.test(i) for i in s["compose"]]
        arena = parts[0].arena
        structure = parts[0].structure
        for p in parts[1:]:
            structure = structure.compose(p.structure)
        structure, _ = temporal_constraint_refinement(
            structure, [p.structure for p in parts], arena
        )
        name = " ‖ ".join(s["compose"])
    else:
        whole, unit = (cf.test(i) for i in s["split"])
        arena = whole.arena
        structure = whole.structure.refined_split(unit.structure, s.get("kind", "both"))
        name = f"{s['split'][0]} / {s['split'][1]}"
    validity = structure.check(arena)
    invalid = None if validity.valid else "; ".join(validity.reasons)
    return structure, name, arena.name, invalid
