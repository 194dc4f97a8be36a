"""The contract algebra of Section 2.1 and Propositions 3.1–3.2 on random contracts (fixed seeds)."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from avtest.contracts.algebra import Contract
from avtest.contracts.arena import Arena, Boolean, IntRange
from avtest.contracts.structure import Campaign, TestStructure
from avtest.logic.ltl import TRUE
from avtest.logic.monitor import evaluate_lasso
from tests.logic.strategies import fragment

ARENA = Arena({"a": Boolean(), "b": Boolean(), "c": Boolean(), "x": IntRange(0, 2)}, name="small")
RANDOM = settings(
    max_examples=150, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck)
)

contracts = st.builds(Contract, fragment(max_leaves=2), fragment(max_leaves=2))
objectives = st.builds(lambda g: Contract(TRUE, g), fragment(max_leaves=2))
structures = st.builds(TestStructure, objectives, contracts)


def equivalent(c1: Contract, c2: Contract) -> bool:
    return bool(c1.equivalent(c2, ARENA))


@RANDOM
@given(contracts, contracts)
def test_composition_is_commutative(c1, c2):
    assert equivalent(c1.compose(c2), c2.compose(c1))


@RANDOM
@given(contracts, contracts, contracts)
def test_composition_is_associative(c1, c2, c3):
    assert equivalent(c1.compose(c2).compose(c3), c1.compose(c2.compose(c3)))


@RANDOM
@given(contracts)
def test_reciprocal_is_an_involution(c):
    assert equivalent(c.reciprocal().reciprocal(), c)


@RANDOM
@given(contracts)
def test_simplification_keeps_the_saturated_meaning(c):
    s = Contract.simplified(c.assume, c.saturated_guarantee)
    assert ARENA.equivalent(s.assume, c.assume)
    assert ARENA.equivalent(s.saturated_guarantee, c.saturated_guarantee)


@RANDOM
@given(objectives, objectives, contracts, contracts)
def test_proposition_3_1_merging_testers_is_the_quotient_of_compositions(o1, o2, s1, s2):
    merged = TestStructure(o1, s1).tester().merge(TestStructure(o2, s2).tester())
    quotient = o1.compose(o2).quotient(s1.compose(s2))
    assert equivalent(merged, quotient)


@RANDOM
@given(structures, structures, structures)
def test_proposition_3_2_split_is_the_quotient(t, t1, t2):
    left = t2.compose(t1).refines(t, ARENA)
    right = t2.refines(t.split(t1), ARENA)
    assert bool(left) == bool(right)


@RANDOM
@given(contracts, contracts, contracts)
def test_quotient_is_the_largest_contract(c, c1, candidate):
    q = c.quotient(c1)
    assert c1.compose(q).refines(c, ARENA)
    if c1.compose(candidate).refines(c, ARENA):
        assert candidate.refines(q, ARENA)


@RANDOM
@given(contracts, contracts)
def test_meet_refines_both_and_merge_implements_both(c1, c2):
    m = c1.meet(c2)
    assert m.refines(c1, ARENA) and m.refines(c2, ARENA)
    merged = c1.merge(c2)
    # an implementation of the merge implements both contracts where both assumptions hold
    assert ARENA.implies(merged.assume, c1.assume) and ARENA.implies(merged.assume, c2.assume)


@RANDOM
@given(contracts, contracts)
def test_refinement_counterexamples_are_real(c1, c2):
    v = c1.refines(c2, ARENA)
    if not v:
        p, lp = v.lasso.prefix, v.lasso.loop
        a_fails = evaluate_lasso(c2.assume, p, lp) and not evaluate_lasso(c1.assume, p, lp)
        g_fails = evaluate_lasso(c1.saturated_guarantee, p, lp) and not evaluate_lasso(
            c2.saturated_guarantee, p, lp
        )
        assert a_fails or g_fails


def test_formulas_of_section_2_1():
    a, g = Contract("G a", "F b"), Contract("F c", "G b")
    assert str(a.reciprocal()) == "(G a -> F b, G a)"
    assert str(Contract("true", "F b").compose(Contract("true", "F c"))) == "(true, F b & F c)"
    q = Contract("true", "F b & F c").quotient(Contract("true", "F b"))
    assert str(q) == "(F b, F c)"
    assert g.consistent(ARENA) and g.compatible(ARENA)
    assert not Contract("G a & F !a", "true").compatible(ARENA)
    assert not Contract("true", "G a & F !a").consistent(ARENA)


def test_campaign_order():
    t1 = TestStructure(Contract("true", "F a"), Contract("true", "G(a -> F b)"))
    t2 = TestStructure(Contract("true", "F b"), Contract("true", "G(b -> F c)"))
    both, one = Campaign((t1, t2)), Campaign((t1,))
    assert both.refines(one, ARENA)
    assert not one.refines(both, ARENA)
    assert str(both.structure().objective.guarantee) == "F a & F b"
