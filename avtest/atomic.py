"""Writing files so that nothing half-written is ever left behind: a temporary name beside the
target (with normal permissions, 0666 minus the umask, unlike mkstemp's 0600), then a rename.

Shared by every layer, like :mod:`avtest.errors`; it imports nothing from avtest.
"""

from __future__ import annotations

import os
import secrets
from pathlib import Path

__all__ = ["temporary_path"]


def temporary_path(path: str | Path) -> Path:
    """A new, empty file next to *path*, to be renamed onto it once complete."""
    path = Path(path)
    while True:
        tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.part")
        try:
            os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
            return tmp
        except FileExistsError:
            continue
