"""The README's quick start and .ci/run agree."""

from __future__ import annotations

import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _quick_start_commands() -> list[str]:
    text = (REPO / "README.md").read_text()
    section = text.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    return [block.strip() for block in re.findall(r"```sh\n(.*?)```", section, re.S)]


def test_quick_start_has_two_commands():
    commands = _quick_start_commands()
    assert len(commands) == 2
    assert all("\n" not in c for c in commands)
    assert commands[0].startswith("pip install . && avtest ")
    assert "pytest" in commands[1]


def test_ci_runs_the_readme_test_command_exactly():
    ci = (REPO / ".ci" / "run").read_text().splitlines()
    body = [line for line in ci if line.strip() and not line.startswith(("#", "set ", "cd "))]
    assert body == [_quick_start_commands()[1]]


def test_every_toml_snippet_of_the_readme_parses_and_its_tests_load(tmp_path):
    """Every ```toml block is valid TOML 1.0; a block with [tests] loads as a campaign file."""
    import tomllib

    from avtest.campaign.files import load_campaign

    text = (REPO / "README.md").read_text()
    blocks = re.findall(r"```toml\n(.*?)```", text, re.S)
    assert len(blocks) >= 4
    for i, block in enumerate(blocks):
        data = tomllib.loads(block)
        if "tests" in data:
            path = tmp_path / f"snippet{i}.toml"
            path.write_text(block)
            loaded = load_campaign(path)
            assert loaded.tests, i
