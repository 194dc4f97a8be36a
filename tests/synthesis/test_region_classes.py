"""The region-class inequalities (flow.py, ``_region_classes``) cut off no answer.

Truth is the MILP without any valid inequality (``strengthen=False``: the thesis's constraints
(c1)–(c9) only). On random grids in every mode, with random harnesses and static parts, its
optimal cut set must stay feasible in the strengthened model (fixed with ``fix_cuts``), and both
models must agree on the optimum (flow, cuts). A strengthened model that removed a valid answer
would fail the first check even where a tie hid it from the second.
"""

from __future__ import annotations

import random

import pytest

from avtest.bench.flow import random_layout
from avtest.errors import Inconsistent, Infeasible, SpecError
from avtest.synthesis.flow import solve_flow
from avtest.synthesis.product import build_product_graphs
from avtest.synthesis.transition_system import from_grid

from .instances import random_instance

SPECS = [
    ("F goal", "F p1", ["p1"]),
    ("F goal", "F p1 & F p2", ["p1", "p2"]),
    ("F goal & G(p2 -> F q2)", "F p2", ["p2", "q2"]),
    ("F goal & G !p2", "F p0", ["p0", "p2"]),
]


def _grid_case(seed: int):
    """A 4×4 open grid of the bench's families, a random harness, a random mode."""
    rng = random.Random(seed)
    phi_sys, phi_test, props = SPECS[seed % len(SPECS)]
    text, labels = random_layout(4, props, rng)
    ts = from_grid(text, cell_labels=labels)
    mode = rng.choice(["static", "reactive", "mixed"])
    keep = [m for m in sorted(ts.harness) if rng.random() < 0.9]
    ts = ts.with_harness(keep)
    static = frozenset(m for m in keep if rng.random() < 0.5) if mode == "mixed" else frozenset()
    return ts, phi_sys, phi_test, mode, static


def _cases():
    for seed in range(40):
        yield ("small", seed, *random_instance(seed))
    for seed in range(48):
        yield ("grid", seed, *_grid_case(seed))


@pytest.mark.parametrize("case", list(_cases()), ids=lambda c: f"{c[0]}-{c[1]}")
def test_strengthened_model_keeps_the_plain_optimum(case):
    _, seed, ts, phi_sys, phi_test, mode, static = case
    try:
        pg = build_product_graphs(ts, phi_sys, phi_test)
        plain = solve_flow(pg, mode, static, strengthen=False, method="levels")
    except (Inconsistent, Infeasible, SpecError):
        # no answer to keep; the strengthened model must agree that there is none
        with pytest.raises((Inconsistent, Infeasible, SpecError)):
            pg = build_product_graphs(ts, phi_sys, phi_test)
            solve_flow(pg, mode, static, method="levels", region_classes=True)
        return
    assert plain.optimal
    kept = solve_flow(pg, mode, static, fix_cuts=plain.cuts, method="direct", region_classes=True)
    assert (kept.flow, kept.cuts) == (plain.flow, plain.cuts), f"{mode}: the answer was cut off"
    strong = solve_flow(pg, mode, static, method="levels", region_classes=True)
    assert strong.optimal
    assert (strong.flow, strong.n_cuts) == (plain.flow, plain.n_cuts), mode
