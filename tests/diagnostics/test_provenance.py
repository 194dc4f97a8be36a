"""Farkas certificates: exact, and of minimal support (brute force on small instances)."""

import random
from fractions import Fraction

import pytest

from avtest.diagnostics.provenance import (
    brute_force_min_support,
    check_certificate,
    implication_certificate,
)
from avtest.diagnostics.terms import Term, parse_terms


def t(text: str) -> Term:
    (term,) = parse_terms(text)
    return term


def test_example_5_4_guarantee_certificate():
    cands = [("a", t("i <= 2")), ("b", t("n + i <= 3")), ("c", t("n + o >= 0")), ("d", t("o <= 5"))]
    cert = implication_certificate(t("i - o <= 3"), cands)
    assert cert is not None and sorted(cert.ids) == ["b", "c"]
    assert dict(cert.support) == {"b": Fraction(1), "c": Fraction(1)}


def test_not_implied_gives_none():
    cands = [("a", t("x <= 2")), ("b", t("y <= 1"))]
    assert implication_certificate(t("x - y <= 0"), cands) is None


def test_check_is_exact():
    assert check_certificate(t("x <= 1"), [(t("3x <= 3"), Fraction(1, 3))])
    assert not check_certificate(t("x <= 1"), [(t("3x <= 3"), Fraction(333333, 1000000))])
    assert not check_certificate(t("x <= 1"), [(t("3x <= 4"), Fraction(1, 3))])


def test_minimal_support_against_brute_force():
    rng = random.Random(5)
    variables = ["x", "y", "z"]
    tried = found = 0
    for _ in range(60):
        cands = []
        for j in range(rng.randint(3, 7)):
            coeffs = {v: Fraction(rng.choice([-2, -1, 0, 0, 1, 1, 2])) for v in variables}
            if not any(coeffs.values()):
                coeffs["x"] = Fraction(1)
            cands.append((f"t{j}", Term.make(coeffs, Fraction(rng.randint(-2, 4)))))
        # a target that is a positive combination of two or three of the candidates, loosened
        picks = rng.sample(range(len(cands)), rng.randint(2, 3))
        coeffs: dict[str, Fraction] = {}
        const = Fraction(rng.randint(0, 2))
        for j in picks:
            lam = Fraction(rng.randint(1, 3))
            for v, c in cands[j][1].coeffs:
                coeffs[v] = coeffs.get(v, Fraction(0)) + lam * c
            const += lam * cands[j][1].const
        target = Term.make(coeffs, const)
        if not target.coeffs:
            continue
        tried += 1
        cert = implication_certificate(target, cands)
        best = brute_force_min_support(target, cands)
        assert (cert is None) == (best is None)
        if cert is not None:
            found += 1
            assert len(cert.support) == best
            lookup = dict(cands)
            assert check_certificate(target, [(lookup[i], lam) for i, lam in cert.support])
    assert tried > 40 and found > 30


@pytest.mark.parametrize(
    "name", ["example_5_2", "example_5_3", "example_5_4", "example_5_5", "alice_four_way"]
)
def test_recorded_certificates_are_exact_and_minimal(graphs, name):
    dg = graphs(name)
    n = 0
    for step in dg.steps:
        res_a = step.result.assumptions
        for t, cert in step.generation.items():
            cands = step.left.all + step.right.all + res_a
            pairs = [(u, dg.vertices[u].term) for u in cands]
            used = [(dg.vertices[u].term, lam) for u, lam in cert.support]
            assert check_certificate(dg.vertices[t].term, used)
            assert len(cert.support) == brute_force_min_support(dg.vertices[t].term, pairs)
            n += 1
        for x, cert in step.causes.items():
            other = step.right if x in step.left.all else step.left
            pairs = [(u, dg.vertices[u].term) for u in res_a + other.all]
            assert cert is not None  # every operand assumption is discharged (Pacti is sound)
            used = [(dg.vertices[u].term, lam) for u, lam in cert.support]
            assert check_certificate(dg.vertices[x].term, used)
            assert len(cert.support) == brute_force_min_support(dg.vertices[x].term, pairs)
            n += 1
    assert n >= 4
