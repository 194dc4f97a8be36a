"""The cached JSON encoder writes exactly what json.dumps writes, and recovers from errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from avtest.logs.mcap_log import _default, encode


def _dumps(data: object) -> bytes:
    return json.dumps(
        data,
        sort_keys=True,
        separators=(",", ":"),
        ensure_ascii=False,
        allow_nan=False,
        default=_default,
    ).encode("utf-8")


VALUES = [
    {},
    {"b": 1, "a": [1.5, -4.800000000000001, 1e-07, 1e16, 0.1 + 0.2], "c": None},
    {"k": 3, "time": 0.3, "text": 't2 ‖ t3 — «Zebra» \n\t"quoted" \\ \u2028'},
    {"nested": {"z": {"y": [True, False, {"x": []}]}}, "int": 2**70},
    {"set": {3, 1, 2}, "path": Path("/tmp/a.mcap"), "np": np.float64(2.5), "arr": np.arange(3)},
    {"tuple": (1, "a"), "big": -0.0, "emoji": "🚶"},
]


@pytest.mark.parametrize("data", VALUES)
def test_same_bytes_as_json_dumps(data):
    assert encode(data) == _dumps(data)


def test_errors_are_those_of_json_dumps_and_leave_no_state():
    circular: dict = {"a": []}
    circular["a"].append(circular)
    with pytest.raises(ValueError, match="Circular"):
        encode(circular)
    with pytest.raises(ValueError):
        encode({"x": [float("nan")]})
    message = {"a": [{"s": 1}, {"b": object()}]}
    with pytest.raises(TypeError):
        encode(message)
    # the failed call left nothing in the cycle check: the same containers encode once fixed
    message["a"][1] = {"b": 2}
    assert encode(message) == _dumps(message)


_json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(min_value=-(2**70), max_value=2**70)
    | st.floats(allow_nan=False, allow_infinity=False)
    | st.floats(min_value=-1e-3, max_value=1e-3)
    | st.text(),
    lambda children: (
        st.lists(children, max_size=4)
        | st.tuples(children, children)
        | st.dictionaries(st.text(max_size=6), children, max_size=4)
    ),
    max_leaves=20,
)


@settings(max_examples=400, deadline=None)
@given(_json_values)
def test_same_bytes_as_json_dumps_on_random_values(data):
    """The fast path (orjson) and its fall-back write json.dumps's bytes on any JSON value:
    floats of every magnitude, every string, big ints, None (orjson's NaN)."""
    assert encode({"v": data}) == _dumps({"v": data})


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_non_finite_floats_are_refused_even_beside_null(bad):
    with pytest.raises(ValueError):
        encode({"x": None, "y": [1.0, bad]})


def test_a_step_message_takes_the_fast_path(monkeypatch):
    """A typical step message is written by orjson alone (json's encoder is not called)."""
    import avtest.logs.mcap_log as mcap_log

    def refuse(data):
        raise AssertionError("json's encoder was called")

    message = {"k": 3, "time": 0.15, "sut": {"speed": 4.25, "lane": "east_1_1"}, "v": [1, 2.5]}
    expected = _dumps(message)
    monkeypatch.setattr(mcap_log, "_encode_chunks", refuse)
    assert encode(message) == expected
