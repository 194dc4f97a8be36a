"""Reading a JSON input file with one-line errors that name the file (and line).

Shared by every layer, like :mod:`avtest.errors`; it imports nothing else from avtest.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from avtest.errors import AvtestError

__all__ = ["read_json"]


def read_json(path: str | Path, what: str, error: type[AvtestError] = AvtestError) -> Any:
    """The parsed JSON of a file; ``error`` (an AvtestError) for a missing or malformed file."""
    p = Path(path)
    try:
        return json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise error(f"{path}: no such file") from None
    except IsADirectoryError:
        raise error(f"{path}: is a directory, not a {what}") from None
    except UnicodeDecodeError:
        raise error(f"{path}: not UTF-8 text") from None
    except json.JSONDecodeError as e:
        raise error(f"{path}:{e.lineno}: not valid JSON ({e.msg})") from None
