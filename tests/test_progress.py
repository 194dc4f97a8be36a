"""Progress output on stderr: plain lines without a terminal, and silence for quick work."""

from __future__ import annotations

import time

from avtest import progress


def test_late_lines_hold_quick_work_and_flush_once_it_runs_long(capsys):
    say = progress.late_lines(after=0.2)
    say("round 1")
    say("round 2")
    assert capsys.readouterr().err == ""  # quick so far: nothing printed
    time.sleep(0.25)
    say("round 3")
    assert capsys.readouterr().err == "round 1\nround 2\nround 3\n"  # held lines first, in order
    say("round 4")
    assert capsys.readouterr().err == "round 4\n"


def test_plain_progress_lines_without_a_terminal(capsys, monkeypatch):
    monkeypatch.setattr(progress, "LINE_EVERY", 0.0)
    with progress.progress_bar("work", 2, lines=True) as advance:
        advance()
        advance()
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("work: 1/2 done") and err[-1].startswith("work: 2/2 done")
