"""JSON schemas of the topics of an avtest run log (DESIGN.md, "MCAP run log").

Every message is a JSON object; each topic's channel carries its JSON schema (schema encoding
``jsonschema``), so Foxglove and other MCAP viewers can show the fields. The schemas name the
fields avtest writes and reads; they allow additional properties, so a simulator or system under
test can log more than they list.
"""

from __future__ import annotations

import json
from typing import Any

META_TOPIC = "/avtest/meta"
STEP_TOPIC = "/avtest/step"
COMPONENT_PREFIX = "/avtest/component/"
VERDICT_TOPIC = "/avtest/verdict"

_ANY: dict[str, Any] = {}
_OBJECT = {"type": "object", "additionalProperties": True}
_K = {"type": "integer", "minimum": 0, "description": "discrete step"}
_TIME = {"type": "number", "minimum": 0, "description": "simulation time in seconds"}

META: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "avtest.Meta",
    "description": "What was run: the first message of a run log.",
    "type": "object",
    "properties": {
        "campaign": {"type": "string"},
        "test": {"type": "string", "description": "test id (a unit test or a composition)"},
        "seed": {"type": ["integer", "null"]},
        "versions": {
            "type": "object",
            "description": "package name -> version (avtest, sumo, ...)",
            "additionalProperties": {"type": "string"},
        },
        "strategy": {
            **_OBJECT,
            "description": "summary of the tester strategy (source, sizes, certificate)",
        },
        "network": {"type": "string"},
        "sut": _OBJECT,
        "step_length": {"type": "number", "description": "simulation seconds per step"},
    },
    "required": ["campaign", "test", "seed"],
    "additionalProperties": True,
}

STEP: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "avtest.Step",
    "description": "The state of the run at one discrete step.",
    "type": "object",
    "properties": {
        "k": _K,
        "time": _TIME,
        "sut": {**_OBJECT, "description": "state of the system under test"},
        "testers": {
            "type": "object",
            "description": "tester id -> state",
            "additionalProperties": _OBJECT,
        },
        "labels": {
            "type": ["array", "object"],
            "description": (
                "the discrete state at this step, as a trace step of avtest.logic.monitor: "
                "the propositions that hold, or variable -> value"
            ),
        },
        "history": {"description": "history variable of the test (Sec. 4.4)"},
        "obstacles": {
            "type": "array",
            "description": "active static or reactive obstacles",
            "items": _ANY,
        },
    },
    "required": ["k", "time"],
    "additionalProperties": True,
}

COMPONENT: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "avtest.Component",
    "description": "Inputs and outputs of one component of the system under test at one step.",
    "type": "object",
    "properties": {
        "k": _K,
        "time": _TIME,
        "inputs": _OBJECT,
        "outputs": _OBJECT,
    },
    "required": ["k", "time"],
    "additionalProperties": True,
}

VERDICT: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "avtest.Verdict",
    "description": "The judgement of the run: the last message of a run log.",
    "type": "object",
    "properties": {
        "verdict": {"type": "string", "enum": ["pass", "fail", "inconclusive", "error"]},
        "monitors": {
            "type": ["object", "array"],
            "description": "the monitors' values: name -> value, or a list of monitor results",
        },
        "reasons": {"type": "array", "items": {"type": "string"}},
        "reason": {"type": "string", "description": "one reason (instead of reasons)"},
    },
    "required": ["verdict"],
    "additionalProperties": True,
}


def schema_for(topic: str) -> tuple[str, dict[str, Any]]:
    """The (name, schema) of a topic of a run log."""
    if topic == META_TOPIC:
        return "avtest.Meta", META
    if topic == STEP_TOPIC:
        return "avtest.Step", STEP
    if topic.startswith(COMPONENT_PREFIX):
        return "avtest.Component", COMPONENT
    if topic == VERDICT_TOPIC:
        return "avtest.Verdict", VERDICT
    from avtest.logs import foxglove

    if topic == foxglove.SCENE_TOPIC:
        return "foxglove.SceneUpdate", foxglove.scene_update_schema()
    if topic == foxglove.TF_TOPIC:
        return "foxglove.FrameTransform", foxglove.frame_transform_schema()
    if topic == foxglove.TRUTH_TOPIC:
        return "avtest.Truth", foxglove.truth_schema()
    raise KeyError(topic)


def schema_bytes(schema: dict[str, Any]) -> bytes:
    """A schema as the bytes stored in the MCAP file (canonical JSON)."""
    return json.dumps(schema, sort_keys=True, separators=(",", ":")).encode()
