"""`avtest structure …` as a user types it: the thesis's verdicts, in words and as JSON."""

from __future__ import annotations

import json
from pathlib import Path

from avtest.cli import main

REPO = Path(__file__).resolve().parents[2]
PED = str(REPO / "campaigns" / "pedestrian.toml")
LEFT = str(REPO / "campaigns" / "left_turn.toml")
AIR = str(REPO / "campaigns" / "aircraft.toml")


def run_json(capsys, *argv):
    code = main(["structure", *argv, "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    return json.loads(out)


def test_compose_json_has_the_documented_keys(capsys):
    d = run_json(capsys, "compose", PED, "t2", "t3")
    assert d["valid"] is True and d["reasons"] == []
    for key in ("objective", "system", "tester"):
        assert set(d[key]) == {"assume", "guarantee"}
    assert "F(v = 4 & brake_within)" in d["objective"]["guarantee"]


def test_invalid_compositions_say_why(capsys):
    d = run_json(capsys, "compose", PED, "t1", "t2")
    assert d["valid"] is False and "objective is unsatisfiable" in d["reasons"][0]
    assert "G(vis = low)" in d["reasons"][0] and "G(vis = high)" in d["reasons"][0]
    main(["structure", "compose", PED, "t1", "t3"])
    out, _ = capsys.readouterr()
    assert "INVALID" in out and "disjoint" in out and "v <= 2" in out


def test_left_turn_compare_refined_below_parallel(capsys):
    d = run_json(capsys, "compose", LEFT, "wait_car", "wait_ped")
    assert d["notes"] and "Proposition 3.3" in d["notes"][0]
    c = run_json(capsys, "compare", LEFT, "both", "both_parallel")
    assert c["a_refines_b"] is True and c["b_refines_a"] is False
    assert "strictly refines" in c["relation"]


def test_split_aircraft(capsys):
    d = run_json(capsys, "split", AIR, "swap_cw", "a1_cw")
    assert d["objective"]["guarantee"] == "F cw_a2" and d["refines_quotient"] is True
    d = run_json(capsys, "split", AIR, "swap_cw", "a1", "--kind", "system")
    assert "swap_a1" in d["system"]["assume"]


def test_show_all_and_errors(capsys):
    d = run_json(capsys, "show", AIR)
    assert {t["id"] for t in d["tests"]} >= {"swap_cw", "case_1", "case_2", "case_3"}
    code = main(["structure", "compose", PED, "t1"])
    _, err = capsys.readouterr()
    assert code == 2 and err.startswith("error: ") and err.count("\n") == 1
    code = main(["structure", "compose", PED, "t1", "zz"])
    _, err = capsys.readouterr()
    assert code == 2 and "no test 'zz'" in err
