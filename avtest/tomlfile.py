"""TOML files with line numbers: tomllib gives none, but every error must name its line.

Shared by every layer that reads a TOML file (campaign, problem and system files), like
:mod:`avtest.errors`; it imports nothing else from avtest.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path
from typing import Any

from avtest.errors import CampaignError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["TomlLines", "read_toml", "tomllib"]


class TomlLines:
    """Lines of the keys, tables and values of a TOML text (1-based)."""

    def __init__(self, text: str):
        self.lines = text.splitlines()
        self.where: dict[tuple, int] = {}
        table: tuple = ()
        counts: dict[str, int] = {}
        for n, raw in enumerate(self.lines, start=1):
            line = raw.strip()
            if not line or line.startswith("#"):
                continue
            m = re.match(r"\[\[\s*([A-Za-z0-9_.-]+)\s*\]\]", line)
            if m:
                name = m.group(1)
                idx = counts.get(name, 0)
                counts[name] = idx + 1
                table = (name, idx)
                self.where.setdefault(table, n)
                continue
            m = re.match(r"\[\s*([A-Za-z0-9_.\"\s-]+?)\s*\]", line)
            if m:
                table = tuple(p.strip().strip('"') for p in m.group(1).split("."))
                self.where.setdefault(table, n)
                continue
            m = re.match(r'("?[A-Za-z0-9_-]+"?)\s*=', line)
            if m:
                self.where.setdefault(table + (m.group(1).strip('"'),), n)

    def of(self, *path: Any) -> int | None:
        """The line of a key (table, …, key), else of the nearest enclosing table."""
        while path:
            if path in self.where:
                return self.where[path]
            path = path[:-1]
        return None

    def header(self, table: str) -> int | None:
        """The line of a table's header ``[a.b]``."""
        return self.where.get(tuple(table.split(".")))

    def find(self, needle: str, start: int | None) -> int | None:
        """The first line at or after *start* (within its table) containing *needle*."""
        begin = (start or 1) - 1
        for n in range(begin, len(self.lines)):
            line = self.lines[n]
            if n > begin and re.match(r"^\s*\[", line):
                break
            if needle in line:
                return n + 1
        return start


def read_toml(path: str | Path, what: str) -> tuple[dict, str, TomlLines]:
    """Parse a TOML file: (data, text, lines); CampaignError (file, line) for a bad file."""
    p = Path(path)
    try:
        text = p.read_text()
    except FileNotFoundError:
        raise CampaignError(f"no such {what}", p) from None
    except IsADirectoryError:
        raise CampaignError(f"is a directory, not a {what}", p) from None
    except UnicodeDecodeError:
        raise CampaignError(f"cannot read the {what}: not UTF-8 text", p) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        m = re.search(r"line (\d+)", str(e))
        raise CampaignError(f"not valid TOML: {e}", p, int(m.group(1)) if m else None) from None
    return data, text, TomlLines(text)
