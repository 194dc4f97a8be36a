"""The cached JSON encoder writes exactly what json.dumps writes, and recovers from errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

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
