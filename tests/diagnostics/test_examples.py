"""The thesis's own numbers: Examples 5.1–5.5 and Alice's two intersections (Section 5.4)."""

import json

import pytest

from avtest.cli import main
from avtest.diagnostics.diagnose import Assignment, diagnose
from avtest.diagnostics.terms import parse_terms
from tests.diagnostics.conftest import SYSTEMS


def keyset(texts):
    return {t.key() for s in texts for t in parse_terms(s)}


def contract_keys(dg):
    v = dg.vertices
    return (
        {v[u].term.key() for u in dg.system.assumptions},
        {v[u].term.key() for u in dg.system.guarantees},
    )


# (system, inputs, outputs, assumptions, guarantees) as printed in Sections 5.2-5.4
THESIS = [
    ("example_5_1", ["i"], ["o2"], ["i <= 1"], ["i = o2"]),
    ("example_5_2", ["i"], ["o2"], ["i >= 0", "i <= 2"], ["i - 2o2 <= -3"]),
    (
        "example_5_3",
        ["i", "j"],
        ["o"],
        ["i >= 0", "i <= 2", "j >= 0", "i + j <= 10"],
        ["o - j <= -3", "i - o <= 0", "i + o <= 3"],
    ),
    ("example_5_5", ["i", "j"], ["o"], ["i <= 2", "i >= 0", "j <= 2", "j >= 0"], ["o <= 2"]),
    ("alice_four_way", ["n_T"], ["safe"], ["n_T >= 0", "n_T <= 1"], ["safe >= 0"]),
    (
        "alice_t_junction",
        ["dist", "dark"],
        ["safe_v", "safe_lights", "safe_omega"],
        ["dist >= 0", "dist <= 1", "dark >= 0", "dark <= 1"],
        ["safe_v >= 1", "safe_lights >= 1", "safe_omega >= 1"],
    ),
]


@pytest.mark.parametrize("name,ins,outs,a,g", THESIS, ids=[t[0] for t in THESIS])
def test_system_contract_as_printed(graphs, name, ins, outs, a, g):
    dg = graphs(name)
    assert sorted(dg.system.inputs) == sorted(ins)
    assert sorted(dg.system.outputs) == sorted(outs)
    assert contract_keys(dg) == (keyset(a), keyset(g))


def test_example_5_4_contract(graphs):
    # The thesis prints a = {j <= 1, i <= 2, i >= 0}; Pacti 0.3.1 also keeps C2's j >= 0.
    a, g = contract_keys(graphs("example_5_4"))
    assert g == keyset(["i - o <= 3", "o <= 5"])
    assert a == keyset(["j <= 1", "i <= 2", "i >= 0", "j >= 0"])


def cm(dg, guarantee: str):
    (key,) = keyset([guarantee])
    (g,) = [u for u in dg.system.guarantees if dg.vertices[u].term.key() == key]
    return g, {(v.term.key(), v.owner) for v in dg.diagnostics_map(g)}


def pairs(*items):
    return {(parse_terms(t)[0].key(), c) for t, c in items}


def run_values(dg, values):
    return diagnose(dg, Assignment({c.name: values for c in dg.spec.components}, values))


def test_example_5_4(graphs):
    dg = graphs("example_5_4")
    g, got = cm(dg, "i - o <= 3")
    assert got == pairs(("n + i <= 3", "C1"), ("n + o >= 0", "C4"))
    d = run_values(dg, dict(i=2, j=1, k=4, l=2, m=2, n=1, o=-2))
    assert d.violated == [g] and d.blamed == ["C4"]
    assert (d.checked, d.total) == (6, 21)


def test_example_5_5(graphs):
    dg = graphs("example_5_5")
    g, got = cm(dg, "o <= 2")
    assert got == pairs(("a <= 2", "C1"), ("o <= a", "C3"))
    d = run_values(dg, dict(i=1, j=1, a=2, b=7, o=3))
    assert d.blamed == ["C2"]
    failed = {(c.statement.component, str(c.statement)) for c in d.checks if not c.holds}
    assert failed == {("C3", "o <= a"), ("C3", "b <= 5"), ("C2", "b <= 3")}
    assert d.checked <= 7 and d.total == 10


def test_find_cause_for_assumption_example_5_5(graphs):
    dg = graphs("example_5_5")
    (b5,) = [s for s in dg.spec.component("C3").assumptions if str(s) == "b <= 5"]
    causes = dg.find_cause_for_assumption(b5.id)
    assert [str(dg.vertices[c]) for c in causes] == ["b <= 3"]
    assert {v.owner for c in causes for v in dg.diagnostics_map(c)} == {"C2"}


def test_alice_four_way(graphs):
    dg = graphs("alice_four_way")
    _, got = cm(dg, "safe >= 0")
    assert got == pairs(
        ("1 - n_T - v <= safe", "safety"),
        ("v <= turn", "tracker"),
        ("n_P + turn <= 1", "planner"),
        ("n_T <= n_P", "perception"),
    )
    d = run_values(dg, dict(n_T=1, n_P=0, turn=1, v=1, safe=-1))
    assert d.blamed == ["perception"] and d.checked <= d.total == 12


def test_alice_t_junction(graphs):
    dg = graphs("alice_t_junction")
    _, got = cm(dg, "safe_v >= 1")
    assert got == pairs(
        ("safe_v >= v - dist + 1", "safety"),
        ("dist <= v_safe", "emergency"),
        ("v_safe <= v", "tracker"),
    )
    values = dict(dist=1, v_safe=0, v_max=1, v=0, t=0, omega=0, dark=0, lights=0)
    values.update(safe_v=0, safe_lights=1, safe_omega=101)
    d = run_values(dg, values)
    assert [str(dg.vertices[u]) for u in d.violated] == ["safe_v >= 1"]
    assert d.blamed == ["emergency"] and d.checked <= d.total


def test_no_failure_and_violated_system_assumption(graphs):
    dg = graphs("alice_four_way")
    assert run_values(dg, dict(n_T=1, n_P=1, turn=0, v=0, safe=0)).status == "no-failure"
    d = run_values(dg, dict(n_T=2, n_P=2, turn=0, v=1, safe=-2))
    assert d.status == "assumptions-violated" and d.blamed == [] and d.checked == 0


def test_cli_values_json(tmp_path, capsys):
    values = tmp_path / "v.json"
    values.write_text(json.dumps(dict(i=2, j=1, k=4, l=2, m=2, n=1, o=-2)))
    code = main(
        [
            "diagnose",
            "--values",
            str(values),
            "--system",
            str(SYSTEMS / "example_5_4.toml"),
            "--json",
        ]
    )
    out, err = capsys.readouterr()
    assert code == 0 and err == ""
    data = json.loads(out)
    assert data["violated"] == ["i - o <= 3"]
    assert sorted(map(tuple, data["map"])) == [("i + n <= 3", "C1"), ("n + o >= 0", "C4")]
    assert data["blamed"] == ["C4"] and (data["checked"], data["total"]) == (6, 21)
    code = main(
        ["diagnose", "--values", str(values), "--system", str(SYSTEMS / "example_5_4.toml")]
    )
    out, _ = capsys.readouterr()
    assert code == 0 and "blamed    C4" in out and "L = 6 of K = 21" in out


def test_two_independent_faults_are_both_blamed(graphs):
    # T-junction: the emergency stop brakes on a clear path, and the lights are on by day
    dg = graphs("alice_t_junction")
    values = dict(dist=1, v_safe=0, v_max=1, v=0, t=0, omega=0, dark=0, lights=1)
    values.update(safe_v=0, safe_lights=0, safe_omega=101)
    d = run_values(dg, values)
    assert sorted(str(dg.vertices[u]) for u in d.violated) == ["safe_lights >= 1", "safe_v >= 1"]
    assert d.blamed == ["emergency", "lights"] and d.checked <= d.total


def test_compositions_from_the_disk_cache_are_pactis(tmp_path, monkeypatch):
    """The compositions kept on disk are exactly what Pacti computes; a damaged entry is
    computed again."""
    from avtest.diagnostics import graph as graph_module
    from avtest.diagnostics.system_file import load_system

    monkeypatch.setenv("AVTEST_CACHE_DIR", str(tmp_path))
    spec = load_system(SYSTEMS / "component_av_pedestrian.toml")
    fresh = graph_module._compose_with_pacti(spec)
    assert graph_module.compositions(spec) == fresh  # computed, then stored
    stored = list(tmp_path.rglob("*.json"))
    assert len(stored) == 1
    assert graph_module.compositions(spec) == fresh  # read back
    stored[0].write_text('[{"inputs": 1}]')
    assert graph_module.compositions(spec) == fresh  # damaged: computed again
    assert len(fresh) == len(spec.components) - 1
