"""Results kept on disk across runs and campaigns: one small JSON file per key.

A key is the SHA-256 of the question (for example an expanded formula and the arena it is asked
over) and of the code that answers it (:func:`source_version`), so a changed question or a
changed decision procedure never meets an old answer. Files are written atomically (a temporary
name, then a rename), so processes may share the cache; an unreadable entry counts as missing,
and a cache that cannot be written is simply not kept.

Where: ``$AVTEST_CACHE_DIR``, else ``$XDG_CACHE_HOME/avtest``, else ``~/.cache/avtest``;
``AVTEST_CACHE_DIR=off`` turns the cache off. Shared by every layer, like :mod:`avtest.errors`.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from avtest.atomic import temporary_path

__all__ = ["DiskCache", "cache_dir", "remember", "source_version"]

OFF = ("off", "0", "none", "")


def remember(memo: dict, key: Any, value: Any, most: int) -> Any:
    """Keep *value* under *key* in an in-process *memo* of at most *most* entries (the oldest
    dropped first); the value. The memory beside the disk: a process's repeated questions."""
    if len(memo) >= most and key not in memo:
        memo.pop(next(iter(memo)))
    memo[key] = value
    return value


def cache_dir() -> Path | None:
    """The cache's folder (None: the cache is off)."""
    chosen = os.environ.get("AVTEST_CACHE_DIR")
    if chosen is not None:
        return None if chosen.strip().lower() in OFF else Path(chosen)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "avtest"


@functools.cache
def source_version(files: tuple[str, ...]) -> str:
    """A digest of the source files that compute a cached answer (their bytes)."""
    digest = hashlib.sha256()
    for name in sorted(files):
        digest.update(name.encode())
        digest.update(Path(name).read_bytes())
    return digest.hexdigest()


def module_files(*modules: Any) -> tuple[str, ...]:
    """The .py files of modules and of every module in the packages among them."""
    out: list[str] = []
    for m in modules:
        path = Path(m.__file__)
        out += (
            [str(p) for p in sorted(path.parent.glob("*.py"))]
            if path.name == "__init__.py"
            else [str(path)]
        )
    return tuple(out)


class DiskCache:
    """One namespace of the cache (a subfolder), for answers of one code ``version``."""

    def __init__(self, namespace: str, version: str):
        self.namespace, self.version = namespace, version

    def key(self, parts: Iterable[str]) -> str:
        """The key of a question given as strings."""
        digest = hashlib.sha256(self.version.encode())
        for part in parts:
            digest.update(b"\0")
            digest.update(part.encode())
        return digest.hexdigest()

    def _path(self, key: str) -> Path | None:
        root = cache_dir()
        return None if root is None else root / self.namespace / key[:2] / f"{key}.json"

    def get(self, key: str) -> Any | None:
        """The stored answer, or None (missing, unreadable, or the cache is off)."""
        path = self._path(key)
        if path is None:
            return None
        try:
            return json.loads(path.read_text())
        except (OSError, ValueError):
            return None

    def put(self, key: str, value: Any) -> None:
        """Store an answer (JSON); nothing happens when the cache cannot be written."""
        path = self._path(key)
        if path is None:
            return
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = temporary_path(path)
            try:
                tmp.write_text(json.dumps(value, separators=(",", ":")))
                os.replace(tmp, path)
            finally:
                tmp.unlink(missing_ok=True)
        except OSError:
            return
