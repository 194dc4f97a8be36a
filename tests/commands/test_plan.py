"""`avtest plan FILE` as a user types it: the table, the JSON, the campaign it writes, and the
one-line errors after which nothing is written."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from avtest.campaign.files import load_campaign
from avtest.campaign.plan import plan_campaign
from avtest.cli import main
from avtest.commands.plan import default_out, toml_value
from avtest.tomlfile import tomllib  # tomli before Python 3.11

REPO = Path(__file__).resolve().parents[2]
UNITS = REPO / "campaigns" / "units.toml"
SYSTEM = REPO / "campaigns" / "systems" / "component_av_pedestrian.toml"

T2 = 't2 = { case = "pedestrian", unit = "t2" }\n'
BAD = (
    'bad = { arena = "pedestrian", objective = { guarantee = "G(vis = low) & G(vis = high)" }, '
    'system = { guarantee = "true" } }\n'
)


def files(folder: Path) -> set[Path]:
    """Every file below the folder, hidden ones included."""
    return {p.relative_to(folder) for p in folder.rglob("*") if p.is_file()}


def test_default_out():
    assert default_out(Path("campaigns/x.toml")) == Path("campaigns/x-plan.toml")


# --- the shipped units ----------------------------------------------------------------------


def test_plan_the_shipped_units(capsys, tmp_path):
    out = tmp_path / "p.toml"
    code = main(["plan", str(UNITS), "--out", str(out)])
    stdout, err = capsys.readouterr()
    assert code == 0, err
    assert "-> 6 runs per seed (cost 6); 9 of 9 units covered" in stdout
    assert "coverage (unit test -> runs that observe it):" in stdout
    assert "pairs not merged:" in stdout
    assert "t1 ‖ t2: disjoint objectives" in stdout
    assert "Proposition 3.3" in stdout
    assert f"wrote {out}" in stdout
    assert files(tmp_path) == {Path("p.toml")}  # no temporary file left behind

    # the shipped plan (campaigns/units-plan.toml) is what `avtest plan` writes today
    shipped = (REPO / "campaigns" / "units-plan.toml").read_text(encoding="utf-8")
    assert out.read_text(encoding="utf-8").split("\n", 1)[1] == shipped.split("\n", 1)[1]

    cf = load_campaign(out)
    assert cf.name == "units-plan"
    assert list(cf.tests) == list(load_campaign(UNITS).tests)
    planned = plan_campaign(cf)
    assert len(planned) == 6
    assert all(r.seed == 1 for r in planned)
    assert [r.test for r in planned] == [
        "t1",
        "t2 ‖ t3",
        "merge_front ‖ merge_behind",
        "wait_car ‖ wait_ped",
        "give_way",
        "turn",
    ]
    assert all(r.invalid is None for r in planned)


def test_plan_json(capsys, tmp_path):
    out = tmp_path / "p.toml"
    code = main(["plan", str(UNITS), "--out", str(out), "--json"])
    stdout, err = capsys.readouterr()
    assert code == 0, err
    d = json.loads(stdout)
    assert {"runs", "units", "pairs", "uncovered", "out"} <= set(d)
    assert d["out"] == str(out) and d["uncovered"] == {}
    assert len(d["runs"]) == 6 and d["total_cost"] == 6
    assert {"t2", "t3"} == set(next(r["units"] for r in d["runs"] if "t2" in r["units"]))
    assert {u["id"]: u["runs"] for u in d["units"]}["t3"] == [2]
    pairs = {(p["first"], p["second"]): p["status"] for p in d["pairs"]}
    assert pairs[("t1", "t2")] == "invalid" and pairs[("t2", "t3")] == "merged"
    assert out.is_file()


# --- toml_value -----------------------------------------------------------------------------

SCALARS = (
    st.text()
    | st.sampled_from(['"', "\\", "\x7f", "\x00", "\n\t\r", "'''", '"""', "é ‖ ∅ 🚗", "\u2028"])
    | st.integers(min_value=-(2**63), max_value=2**63 - 1)
    | st.floats(allow_nan=False, allow_infinity=False)
    | st.booleans()
)
VALUES = st.recursive(
    SCALARS,
    lambda children: (
        st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=8), children, max_size=4)
    ),
    max_leaves=20,
)


def same(a, b) -> bool:
    """Equal, and of the same types all the way down (True is not 1, 1.0 is not 1)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, dict):
        return list(a) == list(b) and all(same(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float):
        return a == b and math.copysign(1, a) == math.copysign(1, b)
    return a == b


@settings(max_examples=300, deadline=None)
@given(VALUES)
def test_toml_value_round_trips(value):
    text = toml_value(value)
    assert "\n" not in text  # one line: a key = value line of the campaign file
    assert same(tomllib.loads("x = " + text)["x"], value)


def test_toml_value_special_floats_and_errors():
    assert tomllib.loads("x = " + toml_value(float("inf")))["x"] == float("inf")
    assert tomllib.loads("x = " + toml_value(float("-inf")))["x"] == float("-inf")
    assert math.isnan(tomllib.loads("x = " + toml_value(float("nan")))["x"])
    assert toml_value(("a", 1)) == '["a", 1]'
    with pytest.raises(TypeError):
        toml_value(None)


# --- errors: one line, exit 2, nothing written ----------------------------------------------


@pytest.mark.parametrize(
    "text,needle",
    [
        (T2 + "\n[plan]\ncolour = 1\n", "unknown key 'colour' in [plan]"),
        (T2 + "\n[plan]\ncost = { nosuchcase = 1 }\n", "unknown case 'nosuchcase'"),
        (T2 + "\n[plan]\nunit_cost = { t2 = -1 }\n", "unit_cost t2 must be a finite number >= 0"),
        (T2 + "\n[plan]\nunit_cost = { t9 = 1 }\n", "unknown test 't9'"),
        (T2 + "\n[plan]\nmerge_cost = true\n", "merge_cost must be a finite number >= 0"),
        (T2 + "\n[plan]\nmerge_cost = inf\n", "merge_cost must be a finite number >= 0"),
        (T2 + '\n[plan]\ncost = "cheap"\n', "cost must be a table"),
        ("plan = 1\n[tests]\n" + T2, "[plan] must be a table"),
        ('[campaign]\nname = "x"\n', "no unit tests to plan"),
        ("[tests]\n", "no unit tests to plan"),
    ],
)
def test_bad_campaigns_are_one_line_errors(capsys, tmp_path, text, needle):
    if text.startswith("t2"):
        text = "[tests]\n" + text
    path = tmp_path / "c.toml"
    path.write_text(text, encoding="utf-8")
    code = main(["plan", str(path), "--out", str(tmp_path / "p.toml")])
    out, err = capsys.readouterr()
    assert code == 2 and out == ""
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert needle in err, err
    assert files(tmp_path) == {Path("c.toml")}


def test_bad_out_is_a_one_line_error(capsys, tmp_path, monkeypatch):
    path = tmp_path / "c.toml"
    path.write_text("[tests]\n" + T2, encoding="utf-8")
    for out, needle in [
        (str(path), "--out is the campaign file itself"),
        (str(tmp_path / "." / "c.toml"), "--out is the campaign file itself"),
        (str(tmp_path / "nope" / "p.toml"), "does not exist"),
    ]:
        code = main(["plan", str(path), "--out", out])
        stdout, err = capsys.readouterr()
        assert code == 2 and stdout == ""
        assert err.startswith("error: ") and err.count("\n") == 1, err
        assert needle in err, err
    monkeypatch.chdir(tmp_path)  # the same file by a relative name
    code = main(["plan", str(path), "--out", "c.toml"])
    _, err = capsys.readouterr()
    assert code == 2 and "the campaign file itself" in err
    assert files(tmp_path) == {Path("c.toml")}
    assert path.read_text(encoding="utf-8") == "[tests]\n" + T2


def test_a_missing_campaign_is_a_one_line_error(capsys, tmp_path):
    code = main(["plan", str(tmp_path / "none.toml")])
    _, err = capsys.readouterr()
    assert code == 2 and err.startswith("error: ") and err.count("\n") == 1
    assert files(tmp_path) == set()


# --- a unit that is not a valid test --------------------------------------------------------


def test_an_invalid_unit_is_not_covered(capsys, tmp_path):
    path = tmp_path / "c.toml"
    path.write_text("[tests]\n" + T2 + BAD, encoding="utf-8")
    out = tmp_path / "p.toml"
    code = main(["plan", str(path), "--out", str(out)])
    stdout, err = capsys.readouterr()
    assert code == 1, err
    assert "1 of 2 units covered" in stdout
    line = next(line for line in stdout.splitlines() if line.strip().startswith("bad "))
    assert "not covered: it is not a valid test on its own" in line
    assert "the test objective is unsatisfiable" in line
    cf = load_campaign(out)
    assert [r.spec for r in cf.runs] == [{"test": "t2"}]
    assert [r.test for r in plan_campaign(cf)] == ["t2"]

    code = main(["plan", str(path), "--out", str(out), "--json"])
    stdout, _ = capsys.readouterr()
    d = json.loads(stdout)
    assert code == 1 and list(d["uncovered"]) == ["bad"]
    assert {u["id"]: u["runs"] for u in d["units"]} == {"t2": [1], "bad": []}


def test_no_valid_unit_writes_nothing(capsys, tmp_path):
    path = tmp_path / "c.toml"
    path.write_text("[tests]\n" + BAD, encoding="utf-8")
    code = main(["plan", str(path), "--out", str(tmp_path / "p.toml")])
    stdout, _ = capsys.readouterr()
    assert code == 1
    assert "wrote nothing" in stdout
    assert files(tmp_path) == {Path("c.toml")}


# --- the [sut] system file ------------------------------------------------------------------


def test_the_system_file_is_found_from_the_written_campaign(capsys, tmp_path):
    (tmp_path / "systems").mkdir()
    (tmp_path / "in").mkdir()
    (tmp_path / "out").mkdir()
    shutil.copy(SYSTEM, tmp_path / "systems" / "x.toml")
    path = tmp_path / "in" / "c.toml"
    path.write_text(
        '[campaign]\nname = "sys"\nseeds = [3, 4]\n\n[sut]\nsystem = "../systems/x.toml"\n'
        'params = { visibility = "high" }\n\n[tests]\n' + T2,
        encoding="utf-8",
    )
    out = tmp_path / "out" / "plan.toml"
    code = main(["plan", str(path), "--out", str(out)])
    _, err = capsys.readouterr()
    assert code == 0, err
    written = tomllib.loads(out.read_text(encoding="utf-8"))
    system = Path(written["sut"]["system"])
    assert not system.is_absolute()
    assert (out.parent / system).resolve() == (tmp_path / "systems" / "x.toml").resolve()
    assert written["sut"]["params"] == {"visibility": "high"}
    assert written["campaign"] == {"name": "sys-plan", "seeds": [3, 4]}
    planned = plan_campaign(load_campaign(out))
    assert [(r.test, r.seed) for r in planned] == [("t2", 3), ("t2", 4)]
    assert all(r.system_file.resolve() == (tmp_path / "systems" / "x.toml") for r in planned)
    assert files(tmp_path / "out") == {Path("plan.toml")}


def test_a_system_file_relative_to_the_working_folder(capsys, tmp_path, monkeypatch):
    for sub in ("systems", "in", "out"):
        (tmp_path / sub).mkdir()
    shutil.copy(SYSTEM, tmp_path / "systems" / "x.toml")
    path = tmp_path / "in" / "c.toml"
    path.write_text('[sut]\nsystem = "systems/x.toml"\n\n[tests]\n' + T2, encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    runnable = path.read_text(encoding="utf-8") + '\n[[run]]\ntest = "t2"\n'
    (tmp_path / "in" / "r.toml").write_text(runnable, encoding="utf-8")
    assert plan_campaign(load_campaign("in/r.toml"))[0].system_file is not None  # run takes it
    code = main(["plan", "in/c.toml", "--out", "out/plan.toml"])
    _, err = capsys.readouterr()
    assert code == 0, err


def test_too_many_units_over_one_arena(capsys, tmp_path):
    path = tmp_path / "c.toml"
    units = "".join(f'u{i} = {{ case = "route_static", unit = "school" }}\n' for i in range(13))
    path.write_text("[tests]\n" + units, encoding="utf-8")
    code = main(["plan", str(path), "--out", str(tmp_path / "p.toml")])
    _, err = capsys.readouterr()
    assert code == 2 and err.startswith("error: ") and err.count("\n") == 1
    assert "13 unit tests over arena route_static" in err and "at most 12" in err
    assert files(tmp_path) == {Path("c.toml")}


def test_the_planned_campaign_passes_with_the_fault_free_system(tmp_path):
    """#20: the campaign `avtest plan` writes for the shipped units runs, every run passes
    with component-av, and every unit test is established."""
    from avtest.campaign.runner import run_campaign

    out = tmp_path / "p.toml"
    assert main(["plan", str(UNITS), "--out", str(out)]) == 0
    summary = run_campaign(out, tmp_path / "results")
    assert [r["verdict"] for r in summary["runs"]] == ["pass"] * 6
    assert summary["coverage"]["unobserved"] == []
