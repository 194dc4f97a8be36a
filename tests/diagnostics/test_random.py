"""Random compositions of 3–6 small components with single injected faults (Theorem 5.2).

Every component but the faulty one keeps its contract (a component whose assumptions fail may
do anything), so whenever a system-level guarantee fails under satisfied system assumptions,
DIAGNOSE must blame exactly the faulty component, with L <= K (Proposition 5.1).
"""

import random

from avtest.diagnostics.diagnose import Assignment, diagnose
from avtest.diagnostics.graph import build_graph
from avtest.errors import CampaignError
from tests.diagnostics.randsys import inject_fault, random_system


def everywhere(spec, values):
    return Assignment({c.name: values for c in spec.components}, values)


def test_single_faults_are_blamed_on_the_faulty_component():
    rng = random.Random(20261213)
    systems = violating = via_assumption = 0
    for _ in range(45):
        spec, nominal = random_system(rng, rng.randint(3, 6))
        try:
            dg = build_graph(spec)
        except CampaignError:  # Pacti cannot eliminate a variable for this random system
            continue
        systems += 1
        d = diagnose(dg, everywhere(spec, nominal))
        assert d.status in ("no-failure", "assumptions-violated")  # nominal values are correct
        assert d.blamed == []
        for f, comp in enumerate(spec.components):
            faulty = inject_fault(rng, spec, nominal, f)
            if faulty is None:
                continue
            d = diagnose(dg, everywhere(spec, faulty))
            assert d.checked <= d.total == len(spec.statements)
            if d.status != "diagnosed":
                continue
            violating += 1
            assert d.blamed == [comp.name], (f, [str(dg.vertices[g]) for g in d.violated])
            if any(not c.holds and c.statement.kind == "assumption" for c in d.checks):
                via_assumption += 1
    # the property was exercised, also through violated assumptions (FINDCAUSEFORASSUMPTION)
    assert systems >= 12 and violating >= 12 and via_assumption >= 1, (
        systems,
        violating,
        via_assumption,
    )
