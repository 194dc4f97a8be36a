"""Writers for simulator runs in the tests: a real log with campaign keys, or steps kept in memory."""

from __future__ import annotations

from avtest.logs.mcap_log import RunLogWriter, TaggedWriter


def campaign_log(writer: RunLogWriter) -> TaggedWriter:
    """A real run log with the keys a campaign adds to the meta message."""
    return TaggedWriter(writer, campaign="c", test="t")


class Recorder:
    """Keeps the meta message and the logged steps in memory; drops the component messages."""

    def __init__(self) -> None:
        self.data: dict = {}
        self.steps: list[dict] = []

    def meta(self, data: dict) -> None:
        self.data = data

    def step(self, data: dict) -> None:
        self.steps.append(data)

    def component(self, name: str, data: dict) -> None:
        pass

    def components(self, k: int, time: float, ios: dict) -> None:
        pass


def round_starts(steps: list[dict], round_steps: int) -> list[int]:
    """The steps a left-turn game round starts at, from the logged labels: step 0, a change of
    the system's state, ``round_steps`` after the last one."""
    starts, last, sys = [0], 0, steps[0]["labels"]["sys"]
    for s in steps[1:]:
        if s["labels"]["sys"] != sys or s["k"] - last >= round_steps:
            starts.append(s["k"])
            last = s["k"]
        sys = s["labels"]["sys"]
    return starts
