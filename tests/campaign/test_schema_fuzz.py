"""Every key of a campaign file given a value of a random TOML type (issue #17): validation and
planning answer with a one-line CampaignError/SpecError or accept the file, never a traceback."""

from __future__ import annotations

import datetime
import json
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from avtest.campaign.files import load_campaign
from avtest.campaign.plan import plan_campaign
from avtest.errors import AvtestError

SYSTEMS = Path(__file__).resolve().parents[2] / "campaigns" / "systems"

# (table path, key, a valid value): every key a campaign file has
KEYS = [
    ("campaign", "name", '"fuzz"'),
    ("campaign", "network", '"crosswalk"'),
    ("campaign", "seeds", "[1, 2]"),
    ("campaign", "quick", "false"),
    ("campaign", "description", '"fuzzed"'),
    ("sut", "kind", '"component-av"'),
    ("sut", "params", '{ visibility = "high" }'),
    ("sut", "faults", "[]"),
    ("sut", "system", '"../systems/component_av_pedestrian.toml"'),
    ("scenario", "car_start", "20.0"),
    ("tests.t2", "case", '"pedestrian"'),
    ("tests.t2", "unit", '"t2"'),
    ("tests.t3", "case", '"pedestrian"'),
    ("tests.t3", "unit", '"t3"'),
    ("tests.both", "compose", '["t2", "t3"]'),
    ("tests.both", "temporal_constraints", "true"),
    ("tests.part", "split", '["both", "t3"]'),
    ("tests.part", "kind", '"objective"'),
    ("tests.part", "refine", "true"),
    ("tests.mine", "arena", '"pedestrian"'),
    ("tests.mine", "objective", '{ guarantee = "G(vis = high) & F ped_cw" }'),
    (
        "tests.mine",
        "system",
        '{ assume = "G dyn_ped", guarantee = "G(detectable_high -> F stop_cw)" }',
    ),
    ("run", "compose", '["t2", "t3"]'),
    ("run", "seeds", "[3]"),
    ("run", "sut", '"component-av"'),
    ("run", "faults", '["planner_ignores_pedestrians"]'),
    ("run", "strategy", '"agent"'),
    ("run", "name", '"a_run"'),
    ("run", "scenario", "{ car_start = 20.0 }"),
]

scalars = st.one_of(
    st.integers(-(2**63), 2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(),
    st.text(max_size=12),
    st.dates(datetime.date(1, 1, 1), datetime.date(9999, 12, 31)),
)
values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=3),
        st.dictionaries(st.text("abcdefgh_", min_size=1, max_size=6), inner, max_size=3),
    ),
    max_leaves=6,
)


def _toml(v) -> str:
    """A TOML value (inline) for a Python value."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return {"nan": "nan", "inf": "inf", "-inf": "-inf"}.get(repr(v), repr(v))
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, datetime.date):
        return v.isoformat()
    if isinstance(v, list):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    return "{ " + ", ".join(f"{k} = {_toml(x)}" for k, x in v.items()) + " }"


def _systems(root: Path) -> None:
    if not (root / "systems").exists():
        (root / "systems").symlink_to(SYSTEMS)


def _file(replace: int, value: str) -> str:
    tables: dict[str, list[str]] = {}
    for n, (table, key, good) in enumerate(KEYS):
        tables.setdefault(table, []).append(f"{key} = {value if n == replace else good}")
    out = []
    for table, lines in tables.items():
        out.append(f"[[{table}]]" if table == "run" else f"[{table}]")
        out.extend(lines)
        out.append("")
    return "\n".join(out)


@settings(
    max_examples=400, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(st.integers(0, len(KEYS) - 1), values)
def test_a_wrong_value_anywhere_is_an_error_line_never_a_traceback(tmp_path: Path, n: int, value):
    path = tmp_path / "campaigns" / "fuzz.toml"
    path.parent.mkdir(exist_ok=True)
    path.write_text(_file(n, _toml(value)))
    _systems(tmp_path)
    try:
        cf = load_campaign(path)
        plan_campaign(cf, None, "sumo", "rule", [])
    except AvtestError as e:
        line = e.one_line()
        assert line and "\n" not in line and "Traceback" not in line


def test_the_fuzzed_file_is_valid_with_good_values(tmp_path: Path):
    path = tmp_path / "campaigns" / "fuzz.toml"
    path.parent.mkdir(exist_ok=True)
    path.write_text(_file(-1, ""))
    _systems(tmp_path)
    planned = plan_campaign(load_campaign(path), None, "sumo", "rule", [])
    assert [pr.invalid for pr in planned] == [None]
