"""avtest's MCAP writer writes the bytes of the mcap library's Writer (ZSTD chunks; at level 3,
the library's, and at avtest's default level when the library compresses at that one)."""

from __future__ import annotations

import io
import random

import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from avtest.logs.mcap_writer import LEVEL, McapWriter


def _script(seed: int) -> list[tuple]:
    """Calls to a writer: schemas and channels registered as messages come, times that jump."""
    rng = random.Random(seed)
    calls: list[tuple] = [("start", "", f"lib {seed}")]
    channels: list[int] = []
    schemas = 0
    t = 0
    for _ in range(rng.randint(0, 400)):
        r = rng.random()
        if r < 0.03 or not channels:
            if schemas == 0 or rng.random() < 0.5:
                schemas += 1
                calls.append(("schema", f"s{schemas}", "jsonschema", b"{}" * rng.randint(0, 9)))
            calls.append(("channel", f"/t/{len(channels)}", "json", rng.randint(1, schemas)))
            channels.append(len(channels) + 1)
        else:
            t += rng.choice([0, 1, 50_000_000, 10**9]) - (rng.random() < 0.05)
            data = bytes(rng.getrandbits(8) for _ in range(rng.randint(0, 300)))
            calls.append(("message", rng.choice(channels), max(t, 0), data, rng.randint(0, 99)))
    return calls


def _play(writer, calls: list[tuple]) -> None:
    for call in calls:
        if call[0] == "start":
            writer.start(profile=call[1], library=call[2])
        elif call[0] == "schema":
            writer.register_schema(name=call[1], encoding=call[2], data=call[3])
        elif call[0] == "channel":
            writer.register_channel(topic=call[1], message_encoding=call[2], schema_id=call[3])
        else:
            _, channel, t, data, seq = call
            writer.add_message(
                channel_id=channel, log_time=t, data=data, publish_time=t, sequence=seq
            )
    writer.finish()


def _play_batched(writer: McapWriter, calls: list[tuple]) -> None:
    """The calls to avtest's writer with each run of messages at one time in one
    ``add_messages`` (the sequences: each channel's count of messages so far)."""
    channels: dict[int, list[int]] = {}  # channel -> [id, next sequence], as the run log keeps
    run: list[tuple] = []

    def flush() -> None:
        if run:
            ids = [channels.setdefault(c[1], [c[1], 0]) for c in run]
            writer.add_messages(ids, run[0][2], [c[3] for c in run])
            run.clear()

    for call in calls:
        if call[0] == "message":
            if run and run[0][2] != call[2]:
                flush()
            run.append(call)
            continue
        flush()
        if call[0] == "start":
            writer.start(profile=call[1], library=call[2])
        elif call[0] == "schema":
            writer.register_schema(name=call[1], encoding=call[2], data=call[3])
        else:
            writer.register_channel(topic=call[1], message_encoding=call[2], schema_id=call[3])
    flush()
    writer.finish()


def _counted(calls: list[tuple]) -> list[tuple]:
    """The calls with each message's sequence its channel's count of messages before it."""
    counts: dict[int, int] = {}
    out = []
    for call in calls:
        if call[0] == "message":
            out.append((*call[:4], counts.get(call[1], 0)))
            counts[call[1]] = out[-1][4] + 1
        else:
            out.append(call)
    return out


@pytest.mark.parametrize("chunk_size", [1024 * 1024, 700, 1])
@pytest.mark.parametrize("seed", range(12))
def test_same_bytes_as_the_mcap_library(seed, chunk_size):
    calls = _script(seed)
    ours, theirs = io.BytesIO(), io.BytesIO()
    _play(McapWriter(ours, chunk_size=chunk_size, level=3), calls)
    _play(Writer(theirs, chunk_size=chunk_size, compression=CompressionType.ZSTD), calls)
    assert ours.getvalue() == theirs.getvalue()
    ours.seek(0)
    messages = [m.data for _, _, m in make_reader(ours).iter_messages(log_time_order=False)]
    assert messages == [c[3] for c in calls if c[0] == "message"]


@pytest.mark.parametrize("chunk_size", [1024 * 1024, 700, 1])
@pytest.mark.parametrize("seed", range(6))
def test_batched_messages_are_the_same_bytes(seed, chunk_size):
    """add_messages writes the bytes the mcap library's Writer writes for the same messages
    one by one."""
    calls = _counted(_script(seed))
    pairs = zip(calls, calls[1:])
    assert any(a[0] == b[0] == "message" and a[2] == b[2] for a, b in pairs)  # real batches
    ours, theirs = io.BytesIO(), io.BytesIO()
    _play_batched(McapWriter(ours, chunk_size=chunk_size, level=3), calls)
    _play(Writer(theirs, chunk_size=chunk_size, compression=CompressionType.ZSTD), calls)
    assert ours.getvalue() == theirs.getvalue()


def test_a_file_without_messages_is_the_same_too():
    calls = [
        ("start", "", "lib"),
        ("schema", "s", "jsonschema", b"{}"),
        ("channel", "/t", "json", 1),
    ]
    ours, theirs = io.BytesIO(), io.BytesIO()
    _play(McapWriter(ours, level=3), calls)
    _play(Writer(theirs, compression=CompressionType.ZSTD), calls)
    assert ours.getvalue() == theirs.getvalue()


@pytest.mark.parametrize("seed", range(4))
def test_the_default_level_is_the_library_writer_at_that_level(seed, monkeypatch):
    """The default (LEVEL) writes what the mcap library's Writer writes when its ZSTD
    compresses at that level, and the file reads back with every message."""
    import mcap.writer
    import zstandard

    assert LEVEL != 3  # else the tests above cover it
    compressor = zstandard.ZstdCompressor(level=LEVEL)
    monkeypatch.setattr(mcap.writer.zstandard, "compress", compressor.compress)
    calls = _script(seed)
    ours, theirs = io.BytesIO(), io.BytesIO()
    _play(McapWriter(ours, chunk_size=700), calls)
    _play(Writer(theirs, chunk_size=700, compression=CompressionType.ZSTD), calls)
    assert ours.getvalue() == theirs.getvalue()
    three = io.BytesIO()
    _play(McapWriter(three, chunk_size=700, level=3), calls)
    if any(c[0] == "message" and len(c[3]) > 100 for c in calls):
        assert three.getvalue() != ours.getvalue()  # the level is used
    ours.seek(0)
    messages = [m.data for _, _, m in make_reader(ours).iter_messages(log_time_order=False)]
    assert messages == [c[3] for c in calls if c[0] == "message"]
