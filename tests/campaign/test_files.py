"""Campaign files: the shipped ones load; every user error is one line with file and line."""

from __future__ import annotations

from pathlib import Path

import pytest

from avtest.campaign.files import load_campaign
from avtest.cli import main
from avtest.errors import CampaignError

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("name", ["pedestrian", "lane_change", "left_turn", "aircraft"])
def test_shipped_campaigns_load(name):
    cf = load_campaign(REPO / "campaigns" / f"{name}.toml")
    assert cf.name == name and cf.tests


def test_derived_tests():
    cf = load_campaign(REPO / "campaigns" / "left_turn.toml")
    assert cf.tests["both"].notes and cf.tests["both"].unrefined is not None
    assert cf.tests["both_parallel"].notes == []
    aircraft = load_campaign(REPO / "campaigns" / "aircraft.toml")
    assert str(aircraft.tests["case_1"].structure.objective.guarantee) == "F cw_a2"


GOOD = """[campaign]
name = "mine"

[tests]
t1 = { case = "pedestrian", unit = "t1" }
{line}
"""


@pytest.mark.parametrize(
    "line,needle",
    [
        ('t9 = { compose = ["t1", "nope"] }', "unknown test 'nope'"),
        ('t9 = { case = "pedestrian", unit = "t7" }', "no unit 't7'"),
        ('t9 = { case = "bicycle", unit = "t1" }', "unknown case"),
        (
            't9 = { arena = "pedestrian", objective = { guarantee = "F (ped_cw" } }',
            "syntax error at column",
        ),
        (
            't9 = { arena = "pedestrian", objective = { guarantee = "F speed = 3" } }',
            "unknown name speed",
        ),
        (
            't9 = { arena = "pedestrian", objective = { guarantee = "F vis = foggy" } }',
            "not one of low|high",
        ),
        ('t9 = { case = "pedestrian", unit = "t1", colour = "red" }', "unknown key 'colour'"),
        ('t9 = "t1"', "must be an inline table"),
    ],
)
def test_errors_name_file_and_line(tmp_path, capsys, line, needle):
    path = tmp_path / "c.toml"
    path.write_text(GOOD.replace("{line}", line))
    with pytest.raises(CampaignError) as info:
        load_campaign(path)
    assert info.value.line == 6 and needle in str(info.value)
    code = main(["structure", "show", str(path)])
    out, err = capsys.readouterr()
    assert code == 2 and out == ""
    assert err.startswith(f"error: {path}:6: ") and err.count("\n") == 1 and needle in err


def test_run_entries_are_checked(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text(GOOD.replace("{line}", "") + '\n[[run]]\ncompose = ["t1", "t2"]\n')
    with pytest.raises(CampaignError, match="unknown test 't2'") as info:
        load_campaign(path)
    assert info.value.line == 9
    path.write_text(GOOD.replace("{line}", "") + '\n[[run]]\ntest = "t1"\nstrategy = "magic"\n')
    with pytest.raises(CampaignError, match="unknown strategy") as info:
        load_campaign(path)
    assert info.value.line == 10


def test_unknown_tables_and_bad_toml(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text("[campaign]\nname = 'x'\n\n[sutt]\nkind = 'a'\n")
    with pytest.raises(CampaignError, match=r"unknown table \[sutt\]") as info:
        load_campaign(path)
    assert info.value.line == 4
    path.write_text("[campaign]\nname = \n")
    with pytest.raises(CampaignError, match="not valid TOML") as info:
        load_campaign(path)
    assert info.value.line == 2
    with pytest.raises(CampaignError, match="no such campaign file"):
        load_campaign(tmp_path / "missing.toml")


BASE = """[campaign]
name = "v"
seeds = [1]

[sut]
kind = "component-av"

[tests]
t2 = { case = "pedestrian", unit = "t2" }

[[run]]
test = "t2"
"""


@pytest.mark.parametrize(
    "old, new, line, needle",
    [
        ("seeds = [1]", "seeds = []", 3, "non-empty list"),
        ("seeds = [1]", "seeds = [2.5]", 3, "must be integers"),
        ("seeds = [1]", "seeds = [3000000000]", 3, "between 0 and 2147483647"),
        ('name = "v"', 'name = "../../escape"', 2, "must be a folder name"),
        ('name = "v"', 'name = "v"\nnetwork = 5', 3, "network must be a shipped network"),
        ('kind = "component-av"', "kind = 5", 6, "kind must be a string"),
        ('kind = "component-av"', 'kind = "component-av"\nsystem = 5', 7, "system must be"),
        ('kind = "component-av"', 'kind = "component-av"\nparams = "high"', 7, "must be a table"),
        (
            'kind = "component-av"',
            'kind = "component-av"\nparams = { accel = "fast" }',
            7,
            "accel must be a number",
        ),  # fmt: skip
        (
            'kind = "component-av"',
            'kind = "component-av"\nparams = { accl = 3 }',
            7,
            "no parameter 'accl'",
        ),  # fmt: skip
        (
            'kind = "component-av"',
            'kind = "component-av"\nparams = { visibility = "purple" }',
            7,
            "visibility must be low or high",
        ),  # fmt: skip
        ('test = "t2"', 'test = "t2"\nseeds = "abc"', 13, "non-empty list"),
        ('test = "t2"', 'test = "t2"\nfaults = "tracker_overshoot"', 13, "list of fault names"),
        ('test = "t2"', 'test = "t2"\nsut = 5', 13, "sut must be a string"),
    ],
)
def test_bad_values_are_one_line_before_anything_runs(tmp_path, capsys, old, new, line, needle):
    path = tmp_path / "c.toml"
    path.write_text(BASE.replace(old, new))
    code = main(["run", str(path), "--out", str(tmp_path / "out")])
    _, err = capsys.readouterr()
    assert code == 2 and err.count("\n") == 1, err
    assert err.startswith(f"error: {path}:{line}: ") and needle in err, err
    assert not (tmp_path / "out").exists() and not (tmp_path / "results").exists()
