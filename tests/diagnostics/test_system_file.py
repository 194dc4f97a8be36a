"""System files: the thesis systems load; user errors are one line 'error: FILE:LINE: …', exit 2."""

import pytest

from avtest.cli import main
from avtest.diagnostics.system_file import load_system
from avtest.errors import CampaignError
from tests.diagnostics.conftest import SYSTEMS

GOOD = """\
[system]
name = "small"
order = ["A", "B", "C"]

[components.A]
inputs = ["x"]
outputs = ["y"]
assumptions = ["0 <= x <= 1"]
guarantees = ["y <= x + 1"]

[components.B]
inputs = ["y"]
outputs = ["z"]
assumptions = ["y <= 3"]
guarantees = ["z <= y"]

[components.C]
inputs = ["z"]
outputs = ["w"]
assumptions = []
guarantees = ["w <= z"]
"""


def write(tmp_path, text):
    p = tmp_path / "system.toml"
    p.write_text(text)
    return p


def test_thesis_systems_load():
    for f in sorted(SYSTEMS.glob("*.toml")):
        spec = load_system(f)
        assert spec.components and len(spec.statements) > 0
    assert len(load_system(SYSTEMS / "example_5_4.toml").statements) == 21
    assert len(load_system(SYSTEMS / "example_5_5.toml").statements) == 10


def test_good_file(tmp_path):
    spec = load_system(write(tmp_path, GOOD))
    assert [c.name for c in spec.components] == ["A", "B", "C"]
    assert [str(s) for s in spec.component("A").assumptions] == ["x >= 0", "x <= 1"]


BAD = [
    # unknown variable in a guarantee (line 16)
    (GOOD.replace('"z <= y"', '"z <= y + q"'), 15, "unknown variable q"),
    # an assumption over an output (line 8)
    (GOOD.replace('"0 <= x <= 1"', '"0 <= y <= 1"'), 8, "unknown variable y"),
    # malformed inequality (line 21)
    (GOOD.replace('"w <= z"', '"w <= z +"'), 21, "'w <= z +'"),
    (GOOD.replace('"w <= z"', '"w < z"'), 21, "strict"),
    # the order hides y (A then B) before C, which needs it
    (GOOD.replace('inputs = ["z"]', 'inputs = ["z", "y"]'), 18, "makes 'y' internal"),
    (GOOD.replace('"A", "B", "C"', '"A", "B", "D"'), 3, "'D', which is not a component"),
    (
        GOOD.replace('outputs = ["z"]', 'outputs = ["y"]').replace(
            'inputs = ["z"]', 'inputs = ["y"]'
        ),
        13,
        "inputs and outputs",
    ),
]


@pytest.mark.parametrize("text,line,words", BAD)
def test_errors_name_file_and_line(tmp_path, capsys, text, line, words):
    p = write(tmp_path, text)
    with pytest.raises(CampaignError) as e:
        load_system(p)
    assert e.value.line == line and words in str(e.value)
    values = tmp_path / "v.json"
    values.write_text("{}")
    code = main(["diagnose", "--values", str(values), "--system", str(p)])
    out, err = capsys.readouterr()
    assert code == 2 and out == ""
    assert err.startswith(f"error: {p}:{line}: ") and err.count("\n") == 1


def test_keep_lets_a_later_component_read_a_hidden_variable(tmp_path):
    text = GOOD.replace('inputs = ["z"]', 'inputs = ["z", "y"]')
    text = text.replace('order = ["A", "B", "C"]', 'order = ["A", "B", "C"]\nkeep = ["y"]')
    spec = load_system(write(tmp_path, text))
    from avtest.diagnostics.graph import build_graph

    dg = build_graph(spec)
    assert dg.system.outputs == ["w"]  # y is kept only while C still needs it


def test_bad_toml_and_missing_file(tmp_path):
    with pytest.raises(CampaignError) as e:
        load_system(write(tmp_path, "[system\n"))
    assert e.value.line == 1
    with pytest.raises(CampaignError, match="no such file"):
        load_system(tmp_path / "nope.toml")


def test_bad_values_file(tmp_path, capsys):
    values = tmp_path / "v.json"
    values.write_text('{"n_T": "one"}')
    code = main(
        ["diagnose", "--values", str(values), "--system", str(SYSTEMS / "alice_four_way.toml")]
    )
    _, err = capsys.readouterr()
    assert code == 2 and "is not a number" in err and err.count("\n") == 1
    values.write_text('{"n_T": 1}')
    code = main(
        ["diagnose", "--values", str(values), "--system", str(SYSTEMS / "alice_four_way.toml")]
    )
    _, err = capsys.readouterr()
    assert code == 2 and err.startswith("error: no value for") and err.count("\n") == 1
