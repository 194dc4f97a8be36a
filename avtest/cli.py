"""The ``avtest`` command: parse arguments, call one function, print.

Every error a user can cause is printed as one line ``error: …`` on stderr with exit code 2.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Callable, Sequence
from typing import Any

from avtest import __version__
from avtest.errors import AvtestError, TraceError


class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line ``error: …`` (exit 2) like every user error."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise _UsageError(f"{message} (see '{self.prog} --help')")


def _cmd_automaton(args: argparse.Namespace) -> int:
    from avtest.logic.automata import translate

    aut = translate(args.formula, reduce=not args.no_reduce, backend=args.backend)
    if args.json:
        print(json.dumps(aut.to_json(), indent=2))
    elif args.dot:
        sys.stdout.write(aut.to_dot())
    elif args.hoa:
        sys.stdout.write(aut.to_hoa())
    else:
        sys.stdout.write(aut.to_text())
    return 0


def _load_trace(path: str) -> tuple[list, list | None]:
    """A trace file: a JSON list of steps, or {"trace": [...]}, or {"prefix": [...], "loop": [...]}."""
    from avtest.jsonfile import read_json

    data = read_json(path, "trace file", TraceError)
    if isinstance(data, dict) and "loop" in data:
        prefix, loop = data.get("prefix", []), data["loop"]
        if not isinstance(prefix, list) or not isinstance(loop, list):
            raise TraceError(f"{path}: 'prefix' and 'loop' must be lists of steps")
        return prefix, loop
    if isinstance(data, dict) and "trace" in data:
        data = data["trace"]
    if not isinstance(data, list):
        raise TraceError(
            f"{path}: a trace is a JSON list of steps (each a list of propositions or an object "
            "of values), or an object with 'trace', or with 'prefix' and 'loop'"
        )
    return data, None


def _cmd_check(args: argparse.Namespace) -> int:
    from avtest.logic.ltl import parse
    from avtest.logic.monitor import evaluate_lasso, positions, progress

    formula = parse(args.formula)
    steps, loop = _load_trace(args.trace)
    if loop is not None:
        value = evaluate_lasso(formula, steps, loop)
        report = {"formula": str(formula), "value": value, "prefix": len(steps), "loop": len(loop)}
    else:
        if not steps:
            raise TraceError(f"{args.trace}: the trace is empty")
        pos = positions(formula, steps)
        value = pos[0]
        report = {"formula": str(formula), "value": value, "steps": len(steps)}
        if args.progress or args.json:
            report["progress"] = progress(formula, steps)
            report["positions"] = pos
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print("true" if value else "false")
        if args.progress and loop is None:
            for k, v in enumerate(report["progress"]):
                print(f"  after step {k}: {'true' if v else 'false'}")
    return 0


# the options of each benchmark suite (--json: all of them) and their defaults
_BENCH_OPTIONS = {
    "logic": ("repeats", "max_props"),
    "flow": ("sizes", "instances", "time_limit", "modes", "solver", "seed", "method"),
    "sim": ("repeats",),
    "strategy": ("repeats",),
    "agent": ("repeats",),
    "campaign": ("repeats",),
    "thesis": ("time_limit",),
    "search": ("repeats",),
}
_SUITE_DEFAULTS = {
    "campaign": {"repeats": 3},
    "sim": {"repeats": 15},  # a pair of runs takes 0.2–0.4 s; fewer medians swing by 0.3
    "thesis": {"time_limit": 120.0},
    "search": {"repeats": 10},
}
_BENCH_DEFAULTS = {
    "repeats": 5,
    "max_props": 6,
    "sizes": [5, 10],
    "instances": 2,
    "time_limit": 10.0,
    "modes": ["reactive", "static"],
    "solver": "auto",
    "seed": 0,
    "method": "auto",
}


def _bench_options(args: argparse.Namespace) -> None:
    """Refuse an option the suite does not take (one line naming the suites that do), then fill
    in the defaults of the ones not given."""
    allowed = _BENCH_OPTIONS[args.suite]
    for name in _BENCH_DEFAULTS:
        if getattr(args, name) is not None and name not in allowed:
            users = [suite for suite, opts in _BENCH_OPTIONS.items() if name in opts]
            flag = "--" + name.replace("_", "-")
            named = users[0] if len(users) == 1 else ", ".join(users[:-1]) + " and " + users[-1]
            raise _UsageError(f"bench {args.suite} takes no {flag} (an option of bench {named})")
        if getattr(args, name) is None:
            default = _SUITE_DEFAULTS.get(args.suite, {}).get(name, _BENCH_DEFAULTS[name])
            setattr(args, name, default)


def _cmd_bench(args: argparse.Namespace) -> int:
    _bench_options(args)
    if args.suite == "logic":
        from avtest.bench.logic import run_logic_bench

        return run_logic_bench(max_props=args.max_props, repeats=args.repeats, as_json=args.json)
    if args.suite == "flow":
        from avtest.bench.flow import run_flow_bench

        return run_flow_bench(
            sizes=args.sizes,
            instances=args.instances,
            time_limit=args.time_limit,
            modes=args.modes,
            solver=args.solver,
            seed=args.seed,
            method=args.method,
            as_json=args.json,
        )
    if args.suite == "strategy":
        from avtest.bench.strategy import run_strategy_bench

        return run_strategy_bench(repeats=args.repeats, as_json=args.json)
    if args.suite == "campaign":
        from avtest.bench.campaign import run_campaign_bench

        return run_campaign_bench(repeats=args.repeats, as_json=args.json)
    if args.suite == "agent":
        from avtest.bench.agent import run_agent_bench

        return run_agent_bench(repeats=args.repeats, as_json=args.json)
    if args.suite == "thesis":
        from avtest.bench.thesis import run_thesis_bench

        return run_thesis_bench(time_limit=args.time_limit, as_json=args.json)
    if args.suite == "search":
        from avtest.bench.search import run_search_bench

        return run_search_bench(seeds=args.repeats, as_json=args.json)
    if args.suite == "sim":
        from avtest.bench.sim import run_sim_bench

        return run_sim_bench(repeats=args.repeats, as_json=args.json)
    raise _UsageError(f"unknown benchmark {args.suite!r}")


def _cmd_synth(args: argparse.Namespace) -> int:
    from avtest.synthesis.problem import format_text, synthesize_file

    out = synthesize_file(
        args.problem,
        mode=args.mode,
        solver=args.solver,
        time_limit=args.time_limit,
        plot=args.plot,
        method=args.method,
    )
    print(json.dumps(out, indent=2) if args.json else format_text(out))
    return 0


def _cmd_structure(args: argparse.Namespace) -> int:
    from avtest.commands import structure as structures

    if args.action == "show":
        if len(args.ids) > 1:
            raise _UsageError("structure show takes at most one test id")
        result = structures.show(args.file, args.ids[0] if args.ids else None)
    elif args.action == "compose":
        if len(args.ids) < 2:
            raise _UsageError("structure compose needs at least two test ids")
        result = structures.compose(args.file, args.ids, not args.no_temporal_constraints)
    elif args.action == "split":
        if len(args.ids) != 2:
            raise _UsageError(
                "structure split needs two test ids: the test and the unit to split off"
            )
        result = structures.split(args.file, args.ids[0], args.ids[1], args.kind, not args.raw)
    else:
        if len(args.ids) != 2:
            raise _UsageError("structure compare needs two test ids")
        result = structures.compare(args.file, args.ids[0], args.ids[1])
    if args.json:
        print(json.dumps(result, indent=2, ensure_ascii=False))
    else:
        print(structures.render(result))
    return 0


def _cmd_plan(args: argparse.Namespace) -> int:
    from avtest.commands import plan as planner

    result = planner.plan(args.campaign, args.out, args.solver)
    if args.json:
        print(json.dumps(result, indent=2, ensure_ascii=False))
    else:
        print(planner.render(result))
    return 1 if result["uncovered"] else 0


def _cmd_networks(args: argparse.Namespace) -> int:
    from avtest.sim import networks

    if args.action == "build":
        for path in networks.build(args.name):
            print(path)
        return 0
    if args.action == "import":
        if args.name is None:
            raise _UsageError("networks import needs an OpenStreetMap file: FILE.osm")
        path = networks.import_osm(args.name, args.out)
        print(f"{path}  (places: avtest networks find {path})")
        return 0
    if args.out is not None:
        raise _UsageError("--out is for networks import")
    if args.name is None:
        raise _UsageError(f"networks {args.action} needs a network: a shipped name or a .net.xml")
    from avtest.sim import network_places

    if args.action == "find":
        if args.place is not None or args.plot is not None:
            raise _UsageError("networks find lists places; draw one with networks show --place")
        print(network_places.find(args.name, case=args.case, as_json=args.json))
        return 0
    if args.place is not None:
        shown = network_places.show_place(args.name, args.place, args.plot, args.json, args.case)
    else:
        if args.case is not None:
            raise _UsageError("networks show --case needs --place")
        shown = networks.show(args.name, plot_png=args.plot, as_json=args.json)
    print(shown)
    return 0


def _cmd_log(args: argparse.Namespace) -> int:
    from avtest.logs.mcap_log import show

    print(show(args.log, topic=args.topic, as_json=args.json))
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    from avtest.campaign.runner import run_campaign

    return _campaign_command(
        args, lambda executor: run_campaign(args.campaign, args.out, args.seed, executor)
    )


def _cmd_quick(args: argparse.Namespace) -> int:
    from avtest.campaign.runner import run_quick

    return _campaign_command(
        args,
        lambda executor: run_quick(
            args.campaign, args.out, args.seed, args.policy, args.render, executor
        ),
    )


def _campaign_command(args: argparse.Namespace, run: Callable[[Any], dict]) -> int:
    """``run`` and ``quick``: the campaign, its runs on the terminal, the exit status (0 all
    passed, 1 a run failed or broke, 128 + signal when interrupted)."""
    from avtest.campaign.executors import Executor
    from avtest.campaign.processes import CampaignInterrupted

    executor = Executor(args.workers, args.scheduler, args.dask_local)
    try:
        summary = run(executor)
    except CampaignInterrupted as e:
        summary = getattr(e, "summary", None)
        if summary is not None and not args.json:
            _print_runs(summary)
        elif summary is not None:
            print(json.dumps(summary, indent=2, ensure_ascii=False))
        print(f"error: interrupted ({e.name}): finished runs kept", file=sys.stderr)
        return e.exit_code
    if args.json:
        print(json.dumps(summary, indent=2, ensure_ascii=False))
    else:
        _print_runs(summary)
    return _exit_status(summary, args.strict)


def _print_runs(summary: dict) -> None:
    """One line per run (verdict, test, seed, system), then for a run that did not pass why,
    with the violated guarantee and the blamed component, wrapped to 100 columns."""
    import textwrap

    for r in summary["runs"]:
        faults = f" +{','.join(r['faults'])}" if r["faults"] else ""
        at = f"  at {r['place']}" if r.get("place") else ""
        print(f"{r['verdict']:<12} {r['test']}{at}  seed {r['seed']}  {r['sut']}{faults}")
        if r["verdict"] != "pass":
            why = r["reason"] + _blamed(r)
            print(textwrap.fill(why, 100, initial_indent=" " * 13, subsequent_indent=" " * 13))
    animation = next((r["animation"] for r in summary["runs"] if r.get("animation")), None)
    if animation:
        print(f"animation: {animation}")
    counts = ", ".join(f"{n} {v}" for v, n in summary["counts"].items() if n)
    print(counts)
    search = summary.get("search")
    if search and search.get("evaluations"):
        from avtest.campaign.search import search_lines

        print("\n".join(search_lines(search)))
    coverage = summary.get("coverage") or {}
    if coverage.get("units"):
        n, missing = len(coverage["units"]), coverage.get("unobserved", [])
        line = f"unit tests established by a passing run: {n - len(missing)} of {n}"
        print(line + (f" (not observed: {', '.join(missing)})" if missing else ""))
    print(f"results: {summary['out']} (summary.json, report.html, runs/)")


def _blamed(run: dict) -> str:
    """What the terminal says of a failed run's diagnosis (Chapter 5): the component to blame."""
    d = run.get("diagnosis")
    if not d:
        return ""
    if "error" in d:
        return f"; not diagnosed: {d['error']}"
    blamed = ", ".join(d.get("blamed") or []) or "no component"
    return f"; blamed: {blamed} (step {d.get('step')})"


def _exit_status(summary: dict, strict: bool = False) -> int:
    """0 unless a run failed or broke (``error``), so that ``avtest run`` can gate CI; with
    ``--strict`` an inconclusive or invalid run counts too."""
    bad = {"fail", "error"} | ({"inconclusive", "invalid"} if strict else set())
    return 1 if any(r["verdict"] in bad for r in summary["runs"]) else 0


def _cmd_diagnose(args: argparse.Namespace) -> int:
    from avtest.diagnostics.diagnose import format_text
    from avtest.diagnostics.log_diagnosis import diagnose_file

    out = diagnose_file(args.system, args.run, args.values, args.step, args.report)
    print(json.dumps(out, indent=2, ensure_ascii=False) if args.json else format_text(out))
    return 0


def _cmd_strategy(args: argparse.Namespace) -> int:
    from avtest.commands.strategy import find_strategy, render

    out = find_strategy(
        args.case,
        args.rollouts,
        args.seed,
        args.track,
        plot=args.plot,
        conflict_rounds=args.conflict_rounds,
    )
    print(json.dumps(out, indent=2) if args.json else render(out))
    return 0


def _grid_sizes(text: str) -> list[int]:
    """``--sizes 5,10,15``: grid sizes of at least 3 (a start, a goal and a test location)."""
    try:
        sizes = [int(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a list of integers: {text!r}") from None
    if not sizes or any(n < 3 or n > 60 for n in sizes):
        raise argparse.ArgumentTypeError(f"grid sizes must be between 3 and 60: {text!r}")
    return sizes


def _seconds(text: str) -> float:
    """A time limit: more than 0 and at most a day."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number of seconds: {text!r}") from None
    if not 0 < value <= 86400:
        raise argparse.ArgumentTypeError(f"must be more than 0 and at most 86400 s: {text!r}")
    return value


def _flow_modes(text: str) -> list[str]:
    """A comma-separated list of flow MILPs: static, reactive, mixed."""
    modes = [m.strip() for m in text.split(",") if m.strip()]
    bad = [m for m in modes if m not in ("static", "reactive", "mixed")]
    if not modes or bad:
        raise argparse.ArgumentTypeError(
            f"modes are static, reactive or mixed, comma-separated, not {text!r}"
        )
    return modes


def _bounded_int(low: int, high: int) -> Callable[[str], int]:
    """An integer option within [low, high]."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"must be between {low} and {high}: {text!r}")
        return value

    return parse


def _executor_options(p: argparse.ArgumentParser) -> None:
    """Where a campaign's runs execute, and the exit status (the same for ``run`` and
    ``quick``)."""
    p.add_argument(
        "--strict",
        action="store_true",
        help="exit 1 also when a run is inconclusive or invalid (default: only a failed or "
        "broken run does)",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=1,
        metavar="N",
        help="run N simulations at once in local processes (default 1: one after the other)",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on this Dask scheduler (e.g. tcp://host:8786; the results folder must be "
        "shared with its workers)",
    )
    p.add_argument(
        "--dask-local",
        type=int,
        metavar="N",
        help="start a local Dask cluster of N worker processes and run on it",
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``avtest`` command."""
    parser = _Parser(
        prog="avtest",
        description=(
            "Scenario tester for autonomous driving built on formal methods. "
            "Formulas use Spot's LTL syntax: true false, propositions, comparisons (x <= 3), "
            "! & | -> <-> xor, X F G U R W M."
        ),
    )
    parser.add_argument("--version", action="version", version=f"avtest {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    p = sub.add_parser(
        "automaton",
        help="translate an LTL formula to a deterministic Büchi automaton",
        description=(
            "Translate an LTL formula into a complete deterministic automaton with state-based "
            "Büchi acceptance (formula progression, reduced by bisimulation). Prints states, "
            "edges (pairs of states with some letter between them) and acceptance."
        ),
    )
    p.add_argument("formula", help='LTL formula, e.g. "F goal & G !empty"')
    fmt = p.add_mutually_exclusive_group()
    fmt.add_argument("--json", action="store_true", help="print one JSON object")
    fmt.add_argument("--dot", action="store_true", help="print Graphviz dot")
    fmt.add_argument("--hoa", action="store_true", help="print the HOA format (for Spot)")
    p.add_argument("--no-reduce", action="store_true", help="skip the bisimulation reduction")
    p.add_argument(
        "--backend",
        choices=["auto", "avtest", "spot"],
        default="auto",
        help="auto: own translator, Spot outside its fragment when installed (default)",
    )
    p.set_defaults(func=_cmd_automaton)

    p = sub.add_parser(
        "check",
        help="evaluate an LTL formula on a trace",
        description=(
            "Evaluate an LTL formula on a finite trace extended by its last step forever "
            '(Sec. 4.2), or on a lasso {"prefix": [...], "loop": [...]}. A step is a list of '
            'the propositions that hold (["a", "goal"]) or an object of values ({"x": 3}). '
            "Prints true or false."
        ),
    )
    p.add_argument("formula", help="LTL formula")
    p.add_argument("--trace", required=True, metavar="FILE", help="JSON trace file")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--progress", action="store_true", help="also print the verdict after each step")
    p.set_defaults(func=_cmd_check)

    p = sub.add_parser(
        "run",
        help="run a campaign file in SUMO: test, judge, log, report",
        description=(
            "Validate a campaign file, build its test structures (compositions and splits "
            "through the contract algebra; invalid ones are reported and skipped), run every "
            "test in SUMO with the tester strategy and the system under test, judge each logged "
            "run (pass, fail, inconclusive, error) and write results/<campaign>/<timestamp>/ with "
            "summary.json (with the unit tests the passing runs established), report.html and "
            "one MCAP log per run. A campaign with [search] runs its one [[run]] in rounds, the "
            "scenario parameters of each round chosen from the runs so far (random, "
            "cross-entropy or Bayesian optimisation on the runs' robustness or difficulty), and "
            "reports the failures it found. Each run executes in its own "
            "process: a crashing system under test loses only its own run. Ctrl-C or SIGTERM "
            "stops the campaign: running runs are killed, finished ones kept (the rest are "
            "'interrupted' in summary.json); a second Ctrl-C stops at once. Exit status: 0 "
            "when no run failed or broke (inconclusive and invalid runs are reported; --strict "
            "counts them too), 1 when any did, 2 on a usage error (nothing is run), 130 "
            "(143) when interrupted by Ctrl-C (SIGTERM)."
        ),
    )
    p.add_argument("campaign", help="campaign file (TOML), e.g. campaigns/demo.toml")
    p.add_argument(
        "--out", metavar="DIR", help="results folder (default results/<campaign>/<time>)"
    )
    p.add_argument(
        "--seed",
        type=int,
        help="run this seed only, instead of the file's seeds (a [search] campaign: the search's own seed, instead of its seed key)",
    )
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    _executor_options(p)
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser(
        "quick",
        help="run a campaign's tests in highway-env: a quick check of a test idea or a policy",
        description=(
            "The campaign's tests with the same test structures, tester strategies, verdicts, "
            "MCAP logs and report as `avtest run`, simulated in highway-env (lane_change, "
            "left_turn). The system under test is a policy obs -> action: the built-in "
            "rule-based one, or --policy package.module:callable. SUMO system keys ([sut], "
            "sut, faults) are ignored with a note. `quick = true` in [campaign] makes "
            "`avtest run` do the same. Exit status as for `avtest run`."
        ),
    )
    p.add_argument("campaign", help="campaign file (TOML), e.g. campaigns/lane_change.toml")
    p.add_argument(
        "--out", metavar="DIR", help="results folder (default results/<campaign>/<time>)"
    )
    p.add_argument("--seed", type=int, help="run this seed only, instead of the file's seeds")
    p.add_argument(
        "--policy",
        metavar="MODULE:CALLABLE",
        help="the system under test: a callable obs -> action (default: the built-in rule)",
    )
    p.add_argument("--render", metavar="GIF", help="write an animation of the first run")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    _executor_options(p)
    p.set_defaults(func=_cmd_quick)

    p = sub.add_parser(
        "strategy",
        help="the testers' strategy for a case's combined test (winning set + Monte Carlo)",
        description=(
            "Build the case's game graph (Defs. 3.14, 3.15), the testers' exact winning set "
            "(a test they cannot force is rejected, Lemma 3.4), and play the Monte Carlo "
            "strategy over winning moves against the case's system model; print the execution "
            "and its difficulty (Def. 3.18). Cases: lane_change, left_turn (with the temporal "
            "constraint of Example 3.4: the system must wait for the car alone and for the "
            "pedestrian alone)."
        ),
    )
    p.add_argument("case", help="library case: lane_change or left_turn")
    p.add_argument("--rollouts", type=int, default=200, help="rollouts per decision (default 200)")
    p.add_argument("--seed", type=int, default=0, help="seed of the search and the system model")
    p.add_argument(
        "--track", type=int, help="lane change: last cell of the merge zone (default 10, 3-40)"
    )
    p.add_argument(
        "--conflict-rounds",
        type=int,
        help="left turn: rounds a tester may stay in the system's path (default 3, 1-8)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="PNG", help="draw the execution to this PNG file")
    p.set_defaults(func=_cmd_strategy)

    p = sub.add_parser(
        "structure",
        help="show, compose, split and compare test structures of a campaign file",
        description=(
            "Test structures (Def. 3.3) of a campaign file's [tests]: show them with their "
            "tester contracts (Eq. 3.1); compose unit tests into one (Def. 3.9, with the checks "
            "of Section 3.4 and the temporal constraint of Proposition 3.3); split a unit off a "
            "test (Proposition 3.2, Section 3.5); compare two by refinement (Def. 3.7). Invalid "
            "combinations are explained, with an unsatisfiable core."
        ),
    )
    p.add_argument("action", choices=["show", "compose", "split", "compare"])
    p.add_argument("file", help="campaign file (TOML)")
    p.add_argument("ids", nargs="*", metavar="ID", help="test ids from the file's [tests]")
    p.add_argument(
        "--kind",
        choices=["both", "objective", "system"],
        default="both",
        help="split: quotient of both contracts (Prop. 3.2), or only one (Section 3.5)",
    )
    p.add_argument("--raw", action="store_true", help="split: the plain quotient, not refined")
    p.add_argument(
        "--no-temporal-constraints",
        action="store_true",
        help="compose: do not apply Proposition 3.3",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_structure)

    p = sub.add_parser(
        "plan",
        help="the fewest runs that cover a campaign's unit tests, written as a campaign",
        description=(
            "Read the unit tests of a campaign file ([tests]: library units and inline "
            "contracts; its compositions, splits and [[run]] entries are not read), compose "
            "every subset of the units over one arena (Def. 3.9, with Proposition 3.3's "
            "temporal constraint where it applies), check each for validity (Section 3.4), "
            "drop units refined by others (Def. 3.7), and pick the cheapest set of runs that "
            "covers every unit: an exact set cover (MILP, HiGHS). A run costs [plan] cost of "
            "its case (default 1) plus [plan] unit_cost of each unit in it (default 0) plus "
            "[plan] merge_cost for each unit beyond the first (default 0). "
            "Prints the runs, which runs observe each unit, and why each pair of units was "
            "not merged; writes a campaign file that `avtest run` takes (checked before it "
            "is written). Exit status: 0, 1 when some unit cannot be covered (it is not a "
            "valid test), 2 on a usage error (nothing is written)."
        ),
    )
    p.add_argument("campaign", help="campaign file (TOML) with the unit tests in [tests]")
    p.add_argument(
        "--out",
        metavar="FILE",
        help="where to write the planned campaign (default: beside the input, NAME-plan.toml)",
    )
    p.add_argument(
        "--solver",
        choices=["auto", "highs", "cbc", "gurobi"],
        default="auto",
        help="MILP solver of the cover (default auto: HiGHS)",
    )
    p.add_argument("--json", action="store_true", help="print the plan as one JSON object")
    p.set_defaults(func=_cmd_plan)

    p = sub.add_parser(
        "bench",
        help="run a benchmark and print its table",
        description="Benchmarks print tables of medians over repeats (they are not tests).",
    )
    p.add_argument(
        "suite",
        choices=["logic", "flow", "sim", "strategy", "agent", "campaign", "thesis", "search"],
        help="logic: LTL translation of Table 4.1 patterns; flow: random grids of Sec. 4.10; "
        "sim: a pedestrian run in SUMO against bare libsumo stepping; "
        "strategy: the lane-change (track lengths 5-13) and left-turn test strategies; "
        "agent: the test-agent problems of Exp. 4.9-4.11 beside Tables A.4/A.5 and a harder one "
        "of ours (rounds of Algorithm 4.2, total time); "
        "campaign: runs per minute on 1 and 2 local processes and on Dask; "
        "thesis: every experiment of Sec. 4.9 from its problem file beside Tables A.1-A.6; "
        "search: how often random sampling, the cross-entropy method and Bayesian optimisation "
        "find the failure of campaigns/search.toml within its budget (--repeats: search seeds)",
    )
    p.add_argument(
        "--repeats",
        type=_bounded_int(1, 100),
        help="logic, sim, strategy, agent, campaign: repeats per row, the median reported "
        "(1-100, default 5; campaign: 3, interleaved); search: search seeds per method "
        "(default 10)",
    )
    p.add_argument(
        "--max-props",
        type=_bounded_int(1, 12),
        help="logic: largest number of propositions (1-12, default 6)",
    )
    p.add_argument("--json", action="store_true", help="print the rows as JSON")
    p.add_argument(
        "--sizes",
        type=_grid_sizes,
        help="flow: grid sizes n for n×n grids, comma-separated (default 5,10; the thesis: 5,10,15,20)",
    )
    p.add_argument(
        "--instances",
        type=_bounded_int(1, 1000),
        help="flow: instances per row (1-1000, default 2; the thesis: 25)",
    )
    p.add_argument(
        "--time-limit",
        type=_seconds,
        help="flow, thesis: seconds per MILP (up to 86400; flow: default 10, the thesis: 60; "
        "thesis: default 120)",
    )
    p.add_argument(
        "--modes",
        type=_flow_modes,
        help="flow: MILPs to run, comma-separated from static, reactive, mixed (default "
        "reactive,static)",
    )
    p.add_argument(
        "--solver",
        choices=["auto", "highs", "cbc", "gurobi"],
        help="flow: auto, highs, cbc or gurobi (default auto)",
    )
    p.add_argument(
        "--seed", type=_bounded_int(0, 2**31 - 1), help="flow: seed of the random grids (default 0)"
    )
    p.add_argument(
        "--method",
        choices=["auto", "levels", "direct"],
        help="flow: levels (the MILP solved flow level by level, fewest cuts per level), "
        "direct (the objective (4.9) handed to the solver at once) or auto (default: levels "
        "without a time limit, direct with one)",
    )
    p.set_defaults(func=_cmd_bench)

    p = sub.add_parser(
        "synth",
        help="synthesize a test environment for a discrete problem file (flow MILP, Ch. 4)",
        description=(
            "Build the product graphs of a problem file, solve MILP-STATIC, -REACTIVE or -MIXED, "
            "check the answer with an independent certificate and print the cuts, obstacles "
            "and reactive map. Mode agent (Algorithm 4.2) solves MILP-AGENT, synthesizes the "
            "[tester] agent's strategy with GR(1) and excludes cut sets it cannot realize until "
            "one is realizable."
        ),
    )
    p.add_argument("problem", help="problem file (TOML, see DESIGN.md)")
    p.add_argument(
        "--mode",
        choices=["static", "reactive", "mixed", "agent"],
        help="override [problem] mode (agent: MILP-AGENT + GR(1) test agent, needs [tester])",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="PNG", help="draw grid, obstacles and cuts per history")
    p.add_argument(
        "--solver",
        choices=["auto", "highs", "cbc", "gurobi"],
        default="auto",
        help="MILP solver (default: HiGHS, CBC if HiGHS is missing)",
    )
    p.add_argument(
        "--time-limit",
        type=_seconds,
        default=None,
        help="seconds (up to 86400); the best solution found is returned with its gap (anytime)",
    )
    p.add_argument(
        "--method",
        choices=["auto", "levels", "direct"],
        default="auto",
        help="levels: the MILP solved flow level by level (each level above the answer proven "
        "empty, then the fewest cuts; with a time limit a level gets at most a quarter of it); "
        "direct: the objective (4.9) at once; auto (default): levels without a time limit, "
        "direct with one",
    )
    p.set_defaults(func=_cmd_synth)

    p = sub.add_parser(
        "networks",
        help="find where each case can run on a SUMO network; build and show networks",
        description=(
            "find: list the places of each case on a network (a shipped name or any "
            ".net.xml), usable or not, and why: crossings for the pedestrian, all-way-stop "
            "left turns with an oncoming lane and an exit crossing for the left turn, two "
            "neighbouring car lanes for the lane change. show: a network's edges, lanes, "
            "junctions and crossings (with --place: one place's ids), and with --plot a "
            "drawing (the place highlighted). import: build a .net.xml from an OpenStreetMap "
            "file (.osm) with the wheel's netconvert: car roads, guessed sidewalks and "
            "crossings, OSM's signals and stop signs. build: run netconvert on a shipped "
            "network's plain-XML sources (all networks without NAME)."
        ),
    )
    p.add_argument("action", choices=["find", "show", "build", "import"])
    p.add_argument(
        "name",
        nargs="?",
        metavar="NET",
        help="a shipped network (e.g. crosswalk) or a .net.xml (import: a .osm file)",
    )
    p.add_argument("--case", metavar="CASE", help="find/show: only this case's places")
    p.add_argument("--place", metavar="ID", help="show: this place (ids from networks find)")
    p.add_argument("--plot", metavar="PNG", help="show: draw the network to this PNG file")
    p.add_argument("--json", action="store_true", help="find/show: print one JSON object")
    p.add_argument(
        "--out", metavar="NET", help="import: the .net.xml to write (default: beside the .osm)"
    )
    p.set_defaults(func=_cmd_networks)

    p = sub.add_parser(
        "log",
        help="show an MCAP run log",
        description=(
            "show: the summary of a run log (campaign, test, seed, steps, duration, topics, "
            "verdict), or with --topic the messages of one topic."
        ),
    )
    p.add_argument("action", choices=["show"])
    p.add_argument("log", metavar="RUN.mcap", help="an MCAP run log written by avtest")
    p.add_argument("--topic", metavar="NAME", help="dump this topic (e.g. /avtest/step, or step)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_cmd_log)

    p = sub.add_parser(
        "diagnose",
        help="find the component to blame for a failed system-level guarantee (Ch. 5)",
        description=(
            "Compose the components of a system file with Pacti in its composition order "
            "(Def. 5.4), build the diagnostics graph and map (Def. 5.5, Eq. 5.2) from exact "
            "Farkas certificates, and run DIAGNOSE (Alg. 5.2) on a run log's component topics "
            "(the first step where a system-level guarantee fails under satisfied system "
            "assumptions, or --step) or on one assignment of values (--values). Prints the "
            "violated guarantee, its diagnostics map, every statement checked, the components "
            "blamed and L of K statements checked (Prop. 5.1)."
        ),
    )
    p.add_argument("run", nargs="?", metavar="RUN.mcap", help="an MCAP run log written by avtest")
    p.add_argument("--system", required=True, metavar="SYSTEM.toml", help="system file")
    p.add_argument("--values", metavar="FILE", help="JSON object variable -> value (one instant)")
    p.add_argument("--step", type=int, metavar="N", help="diagnose step k = N of the log")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--report", metavar="HTML", help="also write an HTML report with the graph")
    p.set_defaults(func=_cmd_diagnose)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``avtest`` console script."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if getattr(args, "func", None) is None:
            parser.print_help()
            return 2
        return args.func(args)
    except _UsageError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except AvtestError as e:
        print(f"error: {e.one_line()}", file=sys.stderr)
        return 2
    except RecursionError:  # an input nested deeper than any reasonable one
        print("error: the input is nested too deeply", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into head & co.: stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
