"""MCAP run logs: one file per run, JSON messages with a JSON schema per topic (DESIGN.md).

Topics, in the order they are written: ``/avtest/meta`` (first), ``/avtest/step`` and
``/avtest/component/<name>`` (each discrete step), ``/avtest/verdict`` (last). Message times
come from the simulation (``time`` seconds → nanoseconds; the meta message at 0, the verdict 1 ns
after the last message), never from the wall clock, and messages are canonical JSON (sorted
keys), so the same run gives the same bytes. A log is written to a temporary name next to its
path and renamed only when complete; :class:`RunLogWriter` as a context manager deletes the
temporary file when the run raises.
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Callable, Mapping
from json.encoder import c_make_encoder, encode_basestring
from pathlib import Path
from typing import Any

import orjson

from avtest.atomic import open_temporary
from avtest.errors import LogError
from avtest.logs import foxglove
from avtest.logs.foxglove import SCENE_TOPIC, TF_TOPIC, TRUTH_TOPIC
from avtest.logs.mcap_writer import MAGIC as _MAGIC
from avtest.logs.mcap_writer import McapWriter
from avtest.logs.schemas import (
    COMPONENT_PREFIX,
    META_TOPIC,
    STEP_TOPIC,
    VERDICT_TOPIC,
    schema_bytes,
    schema_for,
)

#: Version of the run-log layout, written into the MCAP header's library string.
LOG_FORMAT = "avtest-runlog/1"
VERDICTS = ("pass", "fail", "inconclusive", "error")

_COMPONENT_NAME = re.compile(r"[A-Za-z0-9_.-]+")


def _default(obj: Any) -> Any:
    """JSON for values that are not JSON types but have an obvious JSON form."""
    if isinstance(obj, (set, frozenset)):
        return sorted(obj, key=repr)
    if isinstance(obj, Path):
        return str(obj)
    if hasattr(obj, "tolist"):  # numpy arrays and scalars
        return obj.tolist()
    if hasattr(obj, "item"):
        return obj.item()
    raise TypeError(f"a {type(obj).__name__} is not JSON")


def _make_encoder() -> Callable[[Any], Any]:
    """The C encoder of ``json.dumps(sort_keys=True, separators=(",", ":"), ensure_ascii=False,
    allow_nan=False, default=_default)``, built once instead of at every call."""
    if c_make_encoder is None:  # pragma: no cover - CPython always has it
        encoder = json.JSONEncoder(
            sort_keys=True,
            separators=(",", ":"),
            ensure_ascii=False,
            allow_nan=False,
            default=_default,
        )
        return lambda data: (encoder.encode(data),)
    markers: dict = {}
    c_encoder = c_make_encoder(
        markers, _default, encode_basestring, None, ":", ",", True, False, False
    )

    def run(data: Any) -> Any:
        try:
            return c_encoder(data, 0)
        except BaseException:
            markers.clear()  # a failed call leaves its containers in the cycle check
            raise

    return run


_encode_chunks = _make_encoder()

# orjson writes what json.dumps writes (sorted keys, no spaces, UTF-8, the same string escapes,
# the shortest float that reads back) except for floats in exponent form or below 1e-4, NaN and
# infinity (orjson: null) and values json.dumps handles by type (subclasses, dataclasses, big
# ints, non-string keys: passed through to _default or refused). A payload that could hold one
# of those is encoded again by json's own encoder, so the bytes are always json.dumps's.
_ORJSON_OPTIONS = (
    orjson.OPT_SORT_KEYS
    | orjson.OPT_PASSTHROUGH_SUBCLASS
    | orjson.OPT_PASSTHROUGH_DATACLASS
    | orjson.OPT_PASSTHROUGH_DATETIME
)
_PLUS = ord("+")


def _maybe_not_json_dumps(payload: bytes) -> bool:
    """Whether orjson's bytes could differ from json.dumps's: an exponent (orjson writes its
    sign: 1e+16, 1e-7), a float below 1e-4 (orjson: 0.00001, json: 1e-05), or null (None, or
    orjson's NaN); false alarms (such text in a string or a longer number) only cost the slower
    encoder. ``bytes.find`` and a byte's ``in`` (memchr) are the fastest tests in CPython: a
    regular expression or ``b"…" in`` costs twice as much on a run log's messages."""
    return (
        _PLUS in payload
        or payload.find(b"e-") >= 0
        or payload.find(b"0.0000") >= 0
        or payload.find(b"null") >= 0
    )


def encode_all(messages: list[dict]) -> list[bytes]:
    """:func:`encode` of each message, with one fallback check over all their bytes (a
    message's bytes start with ``{`` and end with ``}``, so no test matches across two)."""
    dumps, options = orjson.dumps, _ORJSON_OPTIONS
    try:
        payloads = [dumps(m, default=_default, option=options) for m in messages]
    except TypeError:
        return [encode(m) for m in messages]
    if _maybe_not_json_dumps(b"".join(payloads)):
        return [encode(m) for m in messages]
    return payloads


def encode(data: dict) -> bytes:
    """A message as canonical JSON bytes (sorted keys, no spaces, UTF-8): the bytes of
    ``json.dumps(data, sort_keys=True, separators=(",", ":"), ensure_ascii=False,
    allow_nan=False, default=_default).encode()``, and its errors. Written by orjson (about
    8× faster on the run logs' messages) where its bytes are known to be the same."""
    try:
        payload = orjson.dumps(data, default=_default, option=_ORJSON_OPTIONS)
    except TypeError:  # orjson.JSONEncodeError: json.dumps decides (it may accept, or say why)
        pass
    else:
        if not _maybe_not_json_dumps(payload):
            return payload
    return "".join(_encode_chunks(data)).encode("utf-8")


# the last roads written, as (lanes, areas, the message's bytes): a campaign's runs draw the
# same road (avtest.sim.sumo.common.road_of: tuples, made once per network)
_ROADS: list[tuple[Any, Any, bytes]] = []


def _road_payload(lanes: Any, areas: Any) -> bytes:
    """``encode(foxglove.road_update(lanes, areas))``, kept for a road given as tuples (taken
    as unchanging: the same objects again give the same bytes)."""
    for known_lanes, known_areas, payload in _ROADS:
        if known_lanes is lanes and known_areas is areas:
            return payload
    payload = encode(foxglove.road_update(lanes, areas))
    if type(lanes) is tuple and type(areas) is tuple:
        if len(_ROADS) >= 8:
            _ROADS.pop(0)
        _ROADS.append((lanes, areas, payload))
    return payload


_SCHEMA_DATA: dict[str, bytes] = {}


def _schema_data(name: str, schema: dict) -> bytes:
    """A topic schema's bytes, made once per process (the schemas are constants)."""
    data = _SCHEMA_DATA.get(name)
    if data is None:
        data = _SCHEMA_DATA[name] = schema_bytes(schema)
    return data


def _ns(seconds: float) -> int:
    return int(round(seconds * 1e9))


class TaggedWriter:
    """A run log writer that adds fixed keys to the meta message (campaign, test, …): what a
    simulator run function needs outside a campaign, in benchmarks and tests."""

    def __init__(self, writer: RunLogWriter, **keys: object):
        self.writer, self.keys = writer, keys

    def meta(self, data: dict) -> None:
        self.writer.meta({**self.keys, **data})

    def step(self, data: dict) -> None:
        self.writer.step(data)

    def component(self, name: str, data: dict) -> None:
        self.writer.component(name, data)

    def components(self, k: int, time: float, ios: Mapping[str, dict]) -> None:
        self.writer.components(k, time, ios)

    def road(self, lanes: Any, areas: Any = ()) -> None:
        self.writer.road(lanes, areas)

    def scene(
        self, k: int, time: float, actors: list, labels: dict, domains: dict | None = None
    ) -> None:
        self.writer.scene(k, time, actors, labels, domains)


class RunLogWriter:
    """Writes one run log: :meth:`meta`, then :meth:`step`/:meth:`component`, then :meth:`verdict`.

    The file is written to a temporary name next to *path*; :meth:`close` renames it to *path*,
    :meth:`abort` deletes it. As a context manager the writer closes on success and aborts on an
    exception. Misuse (a message out of order, a missing ``k`` or ``time``, time going backwards,
    a value that is not JSON) is a :class:`LogError`.
    """

    def __init__(self, path: str | Path):
        from mcap.writer import LIBRARY_IDENTIFIER

        self.path = Path(path)
        if not self.path.parent.is_dir():
            raise LogError(f"{self.path}: the folder {self.path.parent} does not exist")
        if self.path.is_dir():
            raise LogError(f"{self.path}: is a directory")
        try:
            tmp, fd = open_temporary(self.path)
        except OSError as e:
            raise LogError(f"{self.path}: cannot write ({e.strerror})") from None
        self._tmp = tmp
        try:
            self._file = os.fdopen(fd, "wb")
            self._writer = McapWriter(self._file)
            self._writer.start(profile="", library=f"{LOG_FORMAT}; {LIBRARY_IDENTIFIER}")
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, list[int]] = {}  # topic -> [channel id, next sequence]
        self._component_topics: dict[str, str] = {}  # checked component name -> topic
        # the channels of the components' messages, by their names in order (made on first use)
        self._component_channels: dict[tuple, list[list[int]]] = {}
        # the scene's channels, without and with the system's frame (made on first use)
        self._scene_channels: list[list[list[int]] | None] = [None, None]
        self._last_ns = 0
        self._state = "new"  # new -> running -> judged -> closed | aborted

    # -- messages -----------------------------------------------------------------------------

    def meta(self, data: dict) -> None:
        """The first message: campaign, test, seed (required), versions, strategy summary, ..."""
        self._expect(("new",), META_TOPIC, "must be the first message and written once")
        self._require(META_TOPIC, data, ("campaign", "test", "seed"))
        self._add(META_TOPIC, data, 0)
        self._state = "running"

    def step(self, data: dict) -> None:
        """One discrete step: ``k`` (int), ``time`` (sim seconds), sut, testers, labels, ..."""
        if self._state != "running":
            self._expect(
                ("running",), STEP_TOPIC, "comes after /avtest/meta and before the verdict"
            )
        self._add(STEP_TOPIC, data, self._time_ns(STEP_TOPIC, data))

    def component(self, name: str, data: dict) -> None:
        """Inputs and outputs of component *name* at one step (``k``, ``time``, inputs, outputs)."""
        topic = self._component_topic(name)
        if self._state != "running":
            self._expect(("running",), topic, "comes after /avtest/meta and before the verdict")
        self._add(topic, data, self._time_ns(topic, data))

    def components(self, k: int, time: float, ios: Mapping[str, dict]) -> None:
        """Every component's inputs and outputs at step k, in order: the messages of
        ``component(name, {"k": k, "time": time, **io})`` for each, with k and time checked
        once for the step."""
        if self._state != "running":
            self._expect(
                ("running",),
                COMPONENT_PREFIX + "*",
                "comes after /avtest/meta and before the verdict",
            )
        log_ns = self._step_ns(COMPONENT_PREFIX + "*", k, time)
        names = tuple(ios)
        channels = self._component_channels.get(names)
        messages = [{"k": k, "time": time, **io} for io in ios.values()]
        payloads = None
        if channels is not None:  # else a new topic's channel is registered before its message
            try:
                payloads = encode_all(messages)
            except (TypeError, ValueError):
                pass  # one by one below: the message that is not JSON says why
        if payloads is None:
            for name, message in zip(names, messages):
                self._add(self._component_topic(name), message, log_ns)
            topics = [self._component_topics[name] for name in names]
            self._component_channels[names] = [self._channels[t] for t in topics]
            return
        self._writer.add_messages(channels, log_ns, payloads)
        self._last_ns = log_ns

    def road(self, lanes: Any, areas: Any = ()) -> None:
        """The road of the run's scene, once, at time 0 (:func:`avtest.logs.foxglove.road_update`:
        lanes as (shape, width, kind), junction areas as polygons)."""
        if self._state != "running":
            self._expect(("running",), SCENE_TOPIC, "comes after /avtest/meta")
        try:
            payload = _road_payload(lanes, areas)
        except (TypeError, ValueError) as e:
            raise LogError(f"{SCENE_TOPIC}: the message is not JSON ({e})") from None
        self._add_payload(SCENE_TOPIC, payload, 0)

    def scene(
        self, k: int, time: float, actors: list, labels: dict, domains: dict | None = None
    ) -> None:
        """The scene of step k: every actor (:class:`avtest.logs.foxglove.Actor`, the system
        under test named ``sut`` first), the system's frame and the step's propositions as
        numbers (``domains``: the named values of each variable)."""
        if self._state != "running":
            self._expect(("running",), SCENE_TOPIC, "comes after /avtest/meta")
        log_ns = self._step_ns(SCENE_TOPIC, k, time)
        truth = foxglove.truth(k, time, labels, domains or {})
        try:  # the same bytes as encode() of the dicts, from templates (foxglove.py)
            scene, frame = foxglove.scene_bytes(time, actors)
            payloads = [scene, encode(truth)] if frame is None else [scene, encode(truth), frame]
        except (TypeError, ValueError) as e:
            raise LogError(f"{SCENE_TOPIC}: the message is not JSON ({e})") from None
        channels = self._scene_channels[frame is not None]
        if channels is None:  # registered on first use
            topics = [SCENE_TOPIC, TRUTH_TOPIC] + ([TF_TOPIC] if frame is not None else [])
            channels = self._scene_channels[frame is not None] = [self._channel(t) for t in topics]
        self._writer.add_messages(channels, log_ns, payloads)
        self._last_ns = log_ns

    def _component_topic(self, name: str) -> str:
        topic = self._component_topics.get(name) if isinstance(name, str) else None
        if topic is None:
            if not isinstance(name, str) or not _COMPONENT_NAME.fullmatch(name):
                raise LogError(
                    f"component name {name!r}: use letters, digits, '_', '.' and '-' only"
                )
            topic = self._component_topics[name] = COMPONENT_PREFIX + name
        return topic

    def verdict(self, data: dict) -> None:
        """The last message: verdict (pass, fail, inconclusive, error), monitors, reasons."""
        self._expect(("running",), VERDICT_TOPIC, "comes after /avtest/meta and is written once")
        self._require(VERDICT_TOPIC, data, ("verdict",))
        if data["verdict"] not in VERDICTS:
            raise LogError(
                f"{VERDICT_TOPIC}: verdict {data['verdict']!r} is not one of {', '.join(VERDICTS)}"
            )
        self._add(VERDICT_TOPIC, data, self._last_ns + 1)
        self._state = "judged"

    # -- finishing ----------------------------------------------------------------------------

    def close(self) -> Path:
        """Finish the file and rename it to its path; the path."""
        if self._state in ("closed", "aborted"):
            raise LogError(f"{self.path}: the log is already {self._state}")
        if self._state == "new":
            self.abort()
            raise LogError(f"{self.path}: nothing was logged (no /avtest/meta message)")
        try:
            self._writer.finish()
            self._file.close()
            os.replace(self._tmp, self.path)
        except OSError as e:
            self.abort()
            raise LogError(f"{self.path}: cannot write ({e.strerror})") from None
        self._state = "closed"
        return self.path

    def abort(self) -> None:
        """Delete the temporary file (the log is not written). Safe to call more than once."""
        if self._state in ("closed", "aborted"):
            return
        self._state = "aborted"
        try:
            self._file.close()
        finally:
            self._tmp.unlink(missing_ok=True)

    def __enter__(self) -> RunLogWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()

    def __del__(self) -> None:
        # a writer dropped without close() leaves no temporary file behind
        if getattr(self, "_state", "closed") not in ("closed", "aborted"):
            try:
                self.abort()
            except Exception:
                pass

    # -- internals ----------------------------------------------------------------------------

    def _expect(self, states: tuple[str, ...], topic: str, rule: str) -> None:
        if self._state not in states:
            where = {
                "new": "before /avtest/meta",
                "running": "after /avtest/meta",
                "judged": "after /avtest/verdict",
                "closed": "after close()",
                "aborted": "after abort()",
            }[self._state]
            raise LogError(f"{self.path}: {topic} written {where}; it {rule}")

    def _require(self, topic: str, data: Any, keys: tuple[str, ...]) -> None:
        if not isinstance(data, dict):
            raise LogError(f"{topic}: a message is a dict, not a {type(data).__name__}")
        missing = [k for k in keys if k not in data]
        if missing:
            raise LogError(f"{topic}: the message has no {', '.join(map(repr, missing))}")

    def _time_ns(self, topic: str, data: Any) -> int:
        if not isinstance(data, dict) or "k" not in data or "time" not in data:
            self._require(topic, data, ("k", "time"))
        return self._step_ns(topic, data["k"], data["time"])

    def _step_ns(self, topic: str, k: Any, t: Any) -> int:
        """The log time of a message at step k, time t (LogError for a bad k or t, or a time
        before the previous message's)."""
        if k.__class__ is not int or k < 0:  # bool is an int's subclass, not int
            if not isinstance(k, int) or isinstance(k, bool) or k < 0:
                raise LogError(f"{topic}: 'k' must be a non-negative int, not {k!r}")
        if t.__class__ is not float or not 0 <= t < math.inf:
            if (
                not isinstance(t, (int, float))
                or isinstance(t, bool)
                or not math.isfinite(t)
                or t < 0
            ):
                raise LogError(f"{topic}: 'time' must be non-negative seconds, not {t!r}")
        ns = _ns(t)
        if ns < self._last_ns:
            raise LogError(
                f"{topic}: time {t} s at step {k} is before the previous message "
                f"({self._last_ns / 1e9} s)"
            )
        return ns

    def _add(self, topic: str, data: dict, log_ns: int) -> None:
        try:
            payload = encode(data)
        except (TypeError, ValueError) as e:
            raise LogError(f"{topic}: the message is not JSON ({e})") from None
        self._add_payload(topic, payload, log_ns)

    def _add_payload(self, topic: str, payload: bytes, log_ns: int) -> None:
        channel = self._channel(topic)
        self._writer.add_message(channel[0], log_ns, payload, log_ns, channel[1])
        channel[1] += 1
        self._last_ns = log_ns

    def _channel(self, topic: str) -> list[int]:
        """A topic's channel id and next sequence number, registered (with its schema) on
        first use."""
        channel = self._channels.get(topic)
        if channel is None:
            name, schema = schema_for(topic)
            schema_id = self._schemas.get(name)
            if schema_id is None:
                schema_id = self._writer.register_schema(
                    name=name, encoding="jsonschema", data=_schema_data(name, schema)
                )
                self._schemas[name] = schema_id
            channel_id = self._writer.register_channel(
                topic=topic, message_encoding="json", schema_id=schema_id
            )
            channel = self._channels[topic] = [channel_id, 0]
        return channel


class RunLog:
    """A run log read back: :attr:`meta`, :attr:`steps`, :attr:`components`, :attr:`verdict`."""

    def __init__(
        self,
        path: Path,
        library: str,
        records: list[tuple[str, int, dict]],
        channels: list[str],
    ):
        self.path = path
        self.library = library
        self._records = records
        self._channels = channels
        self.meta: dict = {}
        self.steps: list[dict] = []
        self.components: dict[str, list[dict]] = {}
        self.verdict: dict | None = None
        for topic, _, data in records:
            if topic == META_TOPIC:
                self.meta = data
            elif topic == STEP_TOPIC:
                self.steps.append(data)
            elif topic.startswith(COMPONENT_PREFIX):
                self.components.setdefault(topic[len(COMPONENT_PREFIX) :], []).append(data)
            elif topic == VERDICT_TOPIC:
                self.verdict = data

    @classmethod
    def open(cls, path: str | Path) -> RunLog:
        """Read a run log; a :class:`LogError` for a missing, unreadable or non-avtest file."""
        from mcap.reader import make_reader

        path = Path(path)
        if not path.exists():
            raise LogError(f"{path}: no such file")
        if path.is_dir():
            raise LogError(f"{path}: is a directory, not a run log")
        records: list[tuple[str, int, dict]] = []
        try:
            with open(path, "rb") as f:
                if f.read(len(_MAGIC)) != _MAGIC:
                    raise LogError(
                        f"{path}: not an MCAP file (it does not start with MCAP's magic)"
                    )
                f.seek(0)
                reader = make_reader(f)
                library = reader.get_header().library
                summary = reader.get_summary()
                channels = (
                    [c.topic for c in summary.channels.values()] if summary is not None else []
                )
                for _, channel, message in reader.iter_messages(log_time_order=False):
                    records.append(
                        (channel.topic, message.log_time, cls._decode(path, channel, message))
                    )
        except LogError:
            raise
        except OSError as e:
            raise LogError(f"{path}: cannot read ({e.strerror})") from None
        except Exception as e:  # mcap raises many kinds of errors on foreign or damaged bytes
            detail = f"{type(e).__name__}: {e}" if str(e) else type(e).__name__
            raise LogError(
                f"{path}: not a readable MCAP file (damaged or truncated; {detail})"
            ) from None
        metas = [r for r in records if r[0] == META_TOPIC]
        if len(metas) != 1:
            what = "no /avtest/meta message" if not metas else "more than one /avtest/meta"
            raise LogError(f"{path}: not an avtest run log ({what})")
        for topic, _, data in records:
            if topic == STEP_TOPIC or topic.startswith(COMPONENT_PREFIX):
                if "k" not in data or "time" not in data:
                    raise LogError(f"{path}: a {topic} message has no 'k' or 'time'")
        return cls(path, library, records, channels)

    @staticmethod
    def _decode(path: Path, channel: Any, message: Any) -> dict:
        if channel.message_encoding != "json":
            raise LogError(
                f"{path}: topic {channel.topic} is encoded as {channel.message_encoding!r}, "
                "not JSON: not an avtest run log"
            )
        try:
            data = json.loads(message.data)
        except (UnicodeDecodeError, json.JSONDecodeError) as e:
            raise LogError(
                f"{path}: a message of {channel.topic} is not valid JSON ({e})"
            ) from None
        if not isinstance(data, dict):
            raise LogError(f"{path}: a message of {channel.topic} is not a JSON object")
        return data

    def topics(self) -> dict[str, int]:
        """Topic -> number of messages, in the order the topics first appear."""
        counts: dict[str, int] = {}
        for topic, _, _ in self._records:
            counts[topic] = counts.get(topic, 0) + 1
        for topic in self._channels:  # channels without messages
            counts.setdefault(topic, 0)
        return counts

    def resolve_topic(self, topic: str) -> str:
        """A topic's full name: ``step`` and ``component/planner`` get the ``/avtest/`` prefix."""
        full = topic if topic.startswith("/") else "/avtest/" + topic
        if full not in self.topics():
            raise LogError(f"{self.path}: no topic {topic!r} (topics: {', '.join(self.topics())})")
        return full

    def messages(self, topic: str) -> list[dict]:
        """The messages of a topic, in the order written; a :class:`LogError` if it is absent."""
        full = self.resolve_topic(topic)
        return [data for t, _, data in self._records if t == full]

    def log_times(self, topic: str) -> list[int]:
        """The MCAP log times (ns) of a topic's messages."""
        full = self.resolve_topic(topic)
        return [ns for t, ns, _ in self._records if t == full]

    def _reasons(self) -> list[str]:
        if self.verdict is None:
            return []
        reasons = self.verdict.get("reasons")
        if reasons is None and self.verdict.get("reason"):
            reasons = [self.verdict["reason"]]
        return [str(r) for r in reasons or []]

    def summary(self) -> dict:
        """What ``avtest log show`` prints: campaign, test, seed, steps, duration, topics, verdict."""
        times = [s["time"] for s in self.steps]
        return {
            "path": str(self.path),
            "campaign": self.meta.get("campaign"),
            "test": self.meta.get("test"),
            "seed": self.meta.get("seed"),
            "steps": len(self.steps),
            "first_k": self.steps[0]["k"] if self.steps else None,
            "last_k": self.steps[-1]["k"] if self.steps else None,
            "duration": round(times[-1] - times[0], 9) if times else 0.0,
            "components": sorted(self.components),
            "topics": self.topics(),
            "verdict": None if self.verdict is None else self.verdict.get("verdict"),
            "reasons": self._reasons(),
        }


def format_summary(summary: dict) -> str:
    """A :meth:`RunLog.summary` as text."""
    steps = str(summary["steps"])
    if summary["steps"]:
        steps += f" (k {summary['first_k']}..{summary['last_k']})"
    lines = [
        f"run log   {summary['path']}",
        f"campaign  {summary['campaign']}",
        f"test      {summary['test']}",
        f"seed      {summary['seed']}",
        f"steps     {steps}",
        f"duration  {summary['duration']:g} s",
        f"verdict   {summary['verdict'] or '(none: the run was not judged)'}",
    ]
    lines += [f"  reason  {r}" for r in summary["reasons"]]
    lines.append("topics:")
    width = max((len(t) for t in summary["topics"]), default=0)
    lines += [f"  {t:<{width}}  {n}" for t, n in summary["topics"].items()]
    return "\n".join(lines)


def show(path: str | Path, topic: str | None = None, as_json: bool = False) -> str:
    """What ``avtest log show`` prints: the summary, or with *topic* that topic's messages.

    As text, messages are one JSON object per line; with *as_json*, one JSON document.
    """
    log = RunLog.open(path)
    if topic is None:
        summary = log.summary()
        return json.dumps(summary, indent=2) if as_json else format_summary(summary)
    messages = log.messages(topic)
    if as_json:
        return json.dumps(
            {"topic": log.resolve_topic(topic), "messages": messages}, indent=2, ensure_ascii=False
        )
    return "\n".join(json.dumps(m, sort_keys=True, ensure_ascii=False) for m in messages)
