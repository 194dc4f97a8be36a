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
