"""Random small flow-synthesis instances (≤ 12 transition-system states), seeded."""

from __future__ import annotations

import random

from avtest.synthesis.transition_system import TransitionSystem, from_grid

FAMILIES = [
    ("F goal", "F I"),
    ("F goal", "F I & F J"),
    ("F goal", "F(I & F J)"),
    ("F goal & G(p -> F q)", "F p"),
    ("F goal & G !u", "F I"),
]


def random_grid(rng: random.Random, family: int) -> tuple[str, dict[str, list[str]]]:
    """Grid text with 2..3 rows, ≤ 12 cells, walls, S, one or two T and letters for the family."""
    rows = rng.choice([2, 3])
    cols = rng.choice([3, 4]) if rows == 3 else rng.choice([3, 4, 5, 6])
    cells = [(r, c) for r in range(rows) for c in range(cols)]
    grid = [["." for _ in range(cols)] for _ in range(rows)]
    for r, c in rng.sample(cells, rng.randint(0, 2)):
        grid[r][c] = "#"
    free = [(r, c) for r, c in cells if grid[r][c] == "."]
    picks = rng.sample(free, min(len(free), 6))
    need = {0: "i", 1: "ij", 2: "ij", 3: "pq", 4: "iu"}[family]
    letters: dict[str, list[str]] = {"i": ["I"], "j": ["J"], "p": ["p"], "q": ["q"], "u": ["u"]}
    r, c = picks.pop()
    grid[r][c] = "S"
    for _ in range(rng.choice([1, 1, 2])):
        r, c = picks.pop()
        grid[r][c] = "T"
    for ch in need:
        for _ in range(rng.choice([1, 1, 2])):
            if not picks:
                break
            r, c = picks.pop()
            grid[r][c] = ch
    text = "\n".join("".join(row) for row in grid)
    return text, {k: v for k, v in letters.items() if k in need}


def random_instance(seed: int) -> tuple[TransitionSystem, str, str, str, frozenset]:
    """(T, φ_sys, φ_test, mode, static transitions for mixed) — harness is a random subset."""
    rng = random.Random(seed)
    family = rng.randrange(len(FAMILIES))
    text, letters = random_grid(rng, family)
    ts = from_grid(text, letters)
    moves = sorted(ts.harness)
    mode = rng.choice(["static", "reactive", "mixed"])
    share = {"static": 0.85, "mixed": 0.6, "reactive": 0.45}[mode]
    keep = [m for m in moves if rng.random() < share]
    ts = ts.with_harness(keep)
    static = frozenset(m for m in keep if rng.random() < 0.5) if mode == "mixed" else frozenset()
    phi_sys, phi_test = FAMILIES[family]
    return ts, phi_sys, phi_test, mode, static
