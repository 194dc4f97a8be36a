"""``avtest bench logic``: LTL → deterministic Büchi translation of the Table 4.1 patterns.

For each pattern and number of propositions n, the median translation time (full alphabet,
bisimulation reduction included) and the automaton's [states, edges].
"""

from __future__ import annotations

import json

from avtest.bench.table import format_table, median_seconds, progress_bar
from avtest.logic.automata import translate


def table_4_1_patterns(n: int) -> dict[str, str | None]:
    """Table 4.1's patterns (4.1)–(4.5) over n propositions (reactions use n/2 pairs p_i, q_i)."""
    props = [f"p{i}" for i in range(1, n + 1)]
    pairs = [(f"p{i}", f"q{i}") for i in range(1, n // 2 + 1)] if n % 2 == 0 else None
    sequenced = props[-1]
    for p in reversed(props[:-1]):
        sequenced = (
            f"F({p} & {sequenced})" if sequenced.startswith("F(") else f"F({p} & F {sequenced})"
        )
    if n == 1:
        sequenced = "F p1"
    return {
        "visit (4.1)": " & ".join(f"F {p}" for p in props),
        "sequenced visit (4.2)": sequenced,
        "safety (4.3)": " & ".join(f"G !{p}" for p in props),
        "instantaneous reaction (4.4)": None
        if pairs is None
        else " & ".join(f"G({p} -> {q})" for p, q in pairs),
        "delayed reaction (4.5)": None
        if pairs is None
        else " & ".join(f"G({p} -> F {q})" for p, q in pairs),
    }


TARGET = "F p1 & G(p2 -> F q2) & G(p3 -> F q3)"
TARGET_SECONDS = 0.5


def run_logic_bench(max_props: int = 6, repeats: int = 5, as_json: bool = False) -> int:
    """Print the table; returns the exit code (1 if the target formula misses its time)."""
    jobs: list[tuple[str, int, str]] = []
    for n in range(1, max_props + 1):
        for name, formula in table_4_1_patterns(n).items():
            if formula is not None:
                jobs.append((name, n, formula))
    jobs.append(("mixed (issue target)", 5, TARGET))
    rows = []
    with progress_bar("translating", len(jobs), lines=True) as advance:
        for name, n, formula in jobs:
            seconds, aut = median_seconds(lambda f=formula: translate(f), repeats)
            rows.append(
                {
                    "pattern": name,
                    "props": n,
                    "formula": formula,
                    "states": aut.n_states,
                    "edges": aut.n_edges,
                    "ms": 1000 * seconds,
                }
            )
            advance()
    target = rows[-1]
    ok = target["ms"] / 1000 < TARGET_SECONDS
    if as_json:
        print(json.dumps({"rows": rows, "repeats": repeats, "target_ok": ok}, indent=2))
    else:
        short = lambda f: f if len(f) <= 48 else f[:45] + "..."  # noqa: E731
        print(f"LTL -> deterministic Buchi automaton, full alphabet, median of {repeats}")
        print(
            format_table(
                ["pattern", "props", "states", "edges", "ms", "formula"],
                [
                    [
                        r["pattern"],
                        r["props"],
                        r["states"],
                        r["edges"],
                        r["ms"],
                        short(r["formula"]),
                    ]
                    for r in rows
                ],
            )
        )
        verdict = "ok" if ok else "TOO SLOW"
        print(
            f"\ntarget: {TARGET} in {target['ms']:.1f} ms (< {1000 * TARGET_SECONDS:.0f} ms: {verdict})"
        )
    return 0 if ok else 1
