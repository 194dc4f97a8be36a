"""Random small systems with a consistent assignment and single injected faults (tests only)."""

from __future__ import annotations

import random
from fractions import Fraction

from avtest.diagnostics.system_file import parse_system, tomllib


def _lin(coefs: dict[str, int]) -> str:
    out = ""
    for v, c in coefs.items():
        if c == 0:
            continue
        mag = "" if abs(c) == 1 else str(abs(c))
        if not out:
            out = f"{'-' if c < 0 else ''}{mag}{v}"
        else:
            out += f" {'-' if c < 0 else '+'} {mag}{v}"
    return out or "0"


def random_system(rng: random.Random, n: int):
    """A chain-like DAG of *n* components with one output each; its text and nominal values."""
    values: dict[str, int] = {}
    sys_inputs = [f"x{q}" for q in range(rng.randint(1, 2))]
    for x in sys_inputs:
        values[x] = rng.randint(-2, 2)
    free = list(sys_inputs)  # variables not yet consumed by a component
    comps = []
    for j in range(n):
        y = f"y{j}"
        pool = [v for v in free]
        k = min(len(pool), rng.randint(1, 2))
        ins = rng.sample(pool, k)
        if j > 0 and f"y{j - 1}" in free and f"y{j - 1}" not in ins:
            ins[0] = f"y{j - 1}"  # keep the chain connected
        for v in ins:
            if v.startswith("y"):
                free.remove(v)  # each output feeds at most one later component
        coefs = {v: rng.choice([-1, 1, 1, 1, 2]) for v in ins}
        base = sum(c * values[v] for v, c in coefs.items())
        lo, hi = rng.randint(0, 2), rng.randint(0, 2)
        values[y] = base + rng.randint(-lo, hi) if lo + hi else base
        lin = _lin(coefs)
        guarantees = [f"{y} <= {lin} + {hi}", f"{y} >= {lin} - {lo}"]
        if rng.random() < 0.5:
            guarantees.append(f"{y} <= {values[y] + rng.randint(0, 3)}")
        assumptions = []
        for v in ins:
            wide = 0 if v.startswith("x") else rng.choice([1, 2, 3])
            r1, r2 = rng.randint(0, 2) + wide, rng.randint(0, 2) + wide
            assumptions += [f"{v} <= {values[v] + r1}", f"{v} >= {values[v] - r2}"]
        comps.append((f"M{j}", ins, [y], assumptions, guarantees))
        free.append(y)
    lines = [
        "[system]",
        f'name = "random-{n}"',
        f"order = {[c[0] for c in comps]!r}".replace("'", '"'),
    ]
    for name, ins, outs, a, g in comps:
        lines += [
            "",
            f"[components.{name}]",
            f"inputs = {ins!r}".replace("'", '"'),
            f"outputs = {outs!r}".replace("'", '"'),
            f"assumptions = {a!r}".replace("'", '"'),
            f"guarantees = {g!r}".replace("'", '"'),
        ]
    text = "\n".join(lines) + "\n"
    spec = parse_system(tomllib.loads(text), text, "<random>")
    return spec, {v: Fraction(x) for v, x in values.items()}


def _interval(comp, vals) -> tuple[Fraction, Fraction]:
    """The values of the component's single output its guarantees allow, given its inputs."""
    (y,) = comp.outputs
    lo, hi = Fraction(-(10**9)), Fraction(10**9)
    for s in comp.guarantees:
        c = s.term.coeff(y)
        rest = s.term.const - sum((k * vals[v] for v, k in s.term.coeffs if v != y), Fraction(0))
        if c > 0:
            hi = min(hi, rest / c)
        elif c < 0:
            lo = max(lo, rest / c)
        elif rest < 0:
            return Fraction(1), Fraction(0)
    return lo, hi


def inject_fault(rng: random.Random, spec, values, faulty: int):
    """Values where only component *faulty* breaks its contract; None if not possible."""
    vals = dict(values)
    comp = spec.components[faulty]
    (y,) = comp.outputs
    lo, hi = _interval(comp, vals)
    if lo > hi:
        return None
    delta = rng.randint(1, 3)
    vals[y] = (hi + delta) if rng.random() < 0.5 or lo < -(10**8) else (lo - delta)
    if hi > 10**8 and vals[y] > hi:
        vals[y] = lo - delta
    for later in spec.components[faulty + 1 :]:
        ok = all(s.term.holds(vals) for s in later.assumptions)
        (z,) = later.outputs
        if ok:
            lo, hi = _interval(later, vals)
            if lo > hi:
                return None
            choice = (
                [lo, hi, (lo + hi) / 2]
                if hi < 10**8 and lo > -(10**8)
                else [lo if lo > -(10**8) else hi]
            )
            vals[z] = rng.choice(choice)
        else:
            vals[z] = vals[z] + rng.randint(-3, 3)  # any behaviour is allowed
    return vals
