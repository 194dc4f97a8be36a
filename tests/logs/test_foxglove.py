"""The watchable part of a run log: Foxglove's scene, frame and plottable truth topics.

Every /avtest/scene and /avtest/tf message of a run of every SUMO case is checked against
Foxglove's own published JSON schemas (tests/logs/foxglove_schemas, the npm package
@foxglove/schemas), and against the schema its channel carries; the road is in the scene once,
every actor of every step is a box where the step record says it is.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import jsonschema
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader

from avtest.logs import foxglove
from avtest.logs.mcap_log import RunLogWriter, TaggedWriter, encode
from avtest.sim.groundings import grounded_cases, run_case
from avtest.sim.systems import make_sut

SCHEMAS = Path(__file__).parent / "foxglove_schemas"
PUBLISHED = {  # validators built once: jsonschema.validate checks the schema at every call
    name: jsonschema.Draft202012Validator(json.loads((SCHEMAS / f"{file}.json").read_text()))
    for name, file in (
        ("foxglove.SceneUpdate", "SceneUpdate"),
        ("foxglove.FrameTransform", "FrameTransform"),
    )
}
STEPS = {"lane_change": 8, "route": 30}  # enough steps to see every actor move


def _messages(path: Path) -> list[tuple[str, str, dict, dict, int]]:
    """(topic, schema name, channel schema, message, log time) of every message."""
    out = []
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(log_time_order=False):
            out.append(
                (
                    channel.topic,
                    schema.name,
                    json.loads(schema.data),
                    json.loads(message.data),
                    message.log_time,
                )
            )
    return out


@pytest.fixture(scope="module", params=grounded_cases("sumo"))
def run(request, tmp_path_factory):
    case = request.param
    path = tmp_path_factory.mktemp(case) / "run.mcap"
    writer = RunLogWriter(path)
    options = {"max_steps": STEPS.get(case, 40)}
    run_case(
        case,
        make_sut("component-av", {}, []),
        1,
        TaggedWriter(writer, campaign="c", test="t"),
        **options,
    )
    writer.verdict({"verdict": "pass"})
    writer.close()
    return case, _messages(path)


def test_scene_and_frame_messages_are_valid_for_foxglove(run):
    case, messages = run
    checked, carried = 0, {}
    for topic, name, channel_schema, data, _ in messages:
        if topic not in (foxglove.SCENE_TOPIC, foxglove.TF_TOPIC):
            continue
        PUBLISHED[name].validate(data)  # Foxglove's own schema
        if name not in carried:
            carried[name] = jsonschema.Draft202012Validator(channel_schema)
        carried[name].validate(data)  # and the schema the log carries
        checked += 1
    assert checked > 10, case


def test_the_channel_schemas_are_json_schemas_named_as_foxglove_names_them(run):
    _, messages = run
    names = {topic: name for topic, name, *_ in messages}
    assert names[foxglove.SCENE_TOPIC] == "foxglove.SceneUpdate"
    assert names[foxglove.TF_TOPIC] == "foxglove.FrameTransform"
    for channel_schema in {name: schema for _, name, schema, *_ in messages}.values():
        jsonschema.Draft202012Validator.check_schema(channel_schema)


def test_the_road_is_drawn_once_at_the_start(run):
    case, messages = run
    roads = [
        data
        for topic, _, _, data, _ in messages
        if topic == foxglove.SCENE_TOPIC and any(e["id"] == "road" for e in data["entities"])
    ]
    assert len(roads) == 1, case
    (road,) = roads[0]["entities"]
    assert len(road["lines"]) >= 2 and all(len(line["points"]) >= 2 for line in road["lines"])
    # the road is drawn where the run's actors are: every step's system lies near some lane
    lanes = [line for line in road["lines"] if line["color"]["g"] < 0.5]  # car lanes (grey)
    steps = [data for topic, _, _, data, _ in messages if topic == "/avtest/step"]
    for step in steps:
        x, y = step["sut"]["x"], step["sut"]["y"]
        near = (
            min(math.dist((x, y), (p["x"], p["y"])) for line in lanes for p in line["points"])
            if lanes
            else 0.0
        )
        assert near < 200.0, (case, step["k"])  # lane vertices can be far apart on long edges


def test_every_actor_of_every_step_is_a_box_where_the_step_says(run):
    case, messages = run
    steps = {data["k"]: data for topic, _, _, data, _ in messages if topic == "/avtest/step"}
    scenes = [
        (t, data)
        for topic, _, _, data, t in messages
        if topic == foxglove.SCENE_TOPIC and not any(e["id"] == "road" for e in data["entities"])
    ]
    assert len(scenes) == len(steps), case
    step_times = sorted((round(s["time"] * 1e9), s) for s in steps.values())
    for (t, scene), (step_ns, step) in zip(sorted(scenes, key=lambda x: x[0]), step_times):
        assert t == step_ns
        boxes = {e["id"]: e["cubes"][0] for e in scene["entities"]}
        actors = {"sut": step["sut"], **step.get("testers", {})}
        for name, state in actors.items():
            if not isinstance(state, dict) or "x" not in state:
                continue
            box = boxes[name]
            size = box["size"]
            centre = box["pose"]["position"]
            # the box's front (cars) or centre (pedestrians) is the logged position
            q = box["pose"]["orientation"]
            heading = 2 * math.atan2(q["z"], q["w"])
            reach = size["x"] / 2 if size["x"] > 1.0 else 0.0
            front = (
                centre["x"] + reach * math.cos(heading),
                centre["y"] + reach * math.sin(heading),
            )
            assert math.dist(front, (state["x"], state["y"])) < 1e-6, (case, name, step["k"])


def test_the_system_frame_follows_the_system(run):
    case, messages = run
    sut = {
        round(data["time"] * 1e9): (data["sut"]["x"], data["sut"]["y"])
        for topic, _, _, data, _ in messages
        if topic == "/avtest/step"
    }
    frames = [(t, data) for topic, _, _, data, t in messages if topic == foxglove.TF_TOPIC]
    assert len(frames) == len(sut), case
    for t, frame in frames:
        assert frame["parent_frame_id"] == "map" and frame["child_frame_id"] == "sut"
        x, y = sut[t]
        assert (frame["translation"]["x"], frame["translation"]["y"]) == (x, y)


def test_truth_is_numbers_named_after_the_propositions(run):
    case, messages = run
    steps = {data["k"]: data for topic, _, _, data, _ in messages if topic == "/avtest/step"}
    truths = [data for topic, _, _, data, _ in messages if topic == foxglove.TRUTH_TOPIC]
    assert len(truths) == len(steps)
    for t in truths:
        labels = steps[t["k"]]["labels"]
        for name, value in labels.items():
            if isinstance(value, bool):
                assert t[name] == int(value)
            elif isinstance(value, (int, float)):
                assert t[name] == value
            else:  # a named value: exactly its own flag is 1
                flags = {k: v for k, v in t.items() if k.startswith(f"{name}=")}
                assert flags[f"{name}={value}"] == 1 and sum(flags.values()) == 1, (case, name)
        assert all(isinstance(v, (int, float)) for v in t.values())


def test_stamp_splits_seconds_exactly():
    assert foxglove.stamp(0.0) == {"sec": 0, "nsec": 0}
    assert foxglove.stamp(2.55) == {"sec": 2, "nsec": 550_000_000}
    assert foxglove.stamp(12.000000001) == {"sec": 12, "nsec": 1}


_coordinate = st.one_of(
    st.floats(allow_nan=False, allow_infinity=False, width=64),
    st.sampled_from([0.0, -0.0, 1e-7, 1e-4, 0.00012, 1e16, 1e20]),
    st.integers(-(10**6), 10**6),
)
_actor = st.builds(
    foxglove.Actor,
    st.one_of(
        st.text(min_size=1, max_size=8), st.sampled_from(["\x00x", "\x00qz", "%(x)r", "{x}"])
    ),
    st.sampled_from(sorted(foxglove.SIZES)),
    _coordinate,
    _coordinate,
    st.floats(-10, 10, allow_nan=False),
)


@settings(max_examples=300, deadline=None)
@given(
    st.floats(0, 1e6, allow_nan=False),
    st.lists(_actor, min_size=1, max_size=4, unique_by=lambda a: a.name),
)
def test_the_scene_bytes_from_templates_are_the_dicts_canonical_json(seconds, actors):
    """The per-step bytes written from templates (actors_update_bytes, frame_transform_bytes)
    are exactly the canonical encoding of the message dicts, for any numbers and names."""
    assert foxglove.actors_update_bytes(seconds, actors) == encode(
        foxglove.actors_update(seconds, actors)
    )
    assert foxglove.frame_transform_bytes(seconds, actors[0]) == encode(
        foxglove.frame_transform(seconds, actors[0])
    )
    scene, frame = foxglove.scene_bytes(seconds, actors)  # both in one pass: the same bytes
    assert scene == encode(foxglove.actors_update(seconds, actors))
    if actors[0].kind == "sut":
        assert frame == encode(foxglove.frame_transform(seconds, actors[0]))
    else:
        assert frame is None
    assert foxglove.scene_bytes(seconds, actors, frame=False) == (scene, None)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_scene_number_that_is_not_json_is_refused_as_json_refuses_it(bad):
    actor = foxglove.Actor("car1", "car", bad, 0.0, 0.0)
    with pytest.raises(ValueError):
        encode(foxglove.actors_update(1.0, [actor]))
    with pytest.raises(ValueError):
        foxglove.actors_update_bytes(1.0, [actor])
    with pytest.raises(ValueError):
        foxglove.frame_transform_bytes(1.0, actor)
    with pytest.raises(ValueError):
        foxglove.scene_bytes(1.0, [foxglove.Actor("sut", "sut", 0.0, 0.0, 0.0), actor])


def test_a_road_of_tuples_is_encoded_once_and_a_changed_road_again():
    from avtest.logs import mcap_log

    lanes = ((((0.0, 0.0), (10.0, 0.0)), 3.2, "lane"),)
    areas = (((0.0, 0.0), (1.0, 0.0), (1.0, 1.0)),)
    first = mcap_log._road_payload(lanes, areas)
    assert first == encode(foxglove.road_update(lanes, areas))
    assert mcap_log._road_payload(lanes, areas) is first  # the same objects: kept
    wider = ((((0.0, 0.0), (10.0, 0.0)), 3.5, "lane"),)  # equal shape, another road
    assert mcap_log._road_payload(wider, areas) == encode(foxglove.road_update(wider, areas))
    assert mcap_log._road_payload(wider, areas) != first
    as_lists = [[[[0.0, 0.0], [10.0, 0.0]], 3.2, "lane"]]  # mutable: encoded every time
    assert mcap_log._road_payload(as_lists, []) == encode(foxglove.road_update(as_lists, []))
    as_lists[0][1] = 4.0
    assert mcap_log._road_payload(as_lists, []) == encode(foxglove.road_update(as_lists, []))
