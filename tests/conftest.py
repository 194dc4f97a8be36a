"""The whole test session uses its own, initially empty, result cache (avtest.diskcache), so
no test reads answers a user's earlier runs left in ~/.cache/avtest."""

from __future__ import annotations

import os
import shutil
import tempfile

_CACHE: list[str] = []


def pytest_configure(config) -> None:
    _CACHE.append(tempfile.mkdtemp(prefix="avtest-test-cache-"))
    os.environ["AVTEST_CACHE_DIR"] = _CACHE[0]  # inherited by the campaign's run processes


def pytest_unconfigure(config) -> None:
    for path in _CACHE:
        shutil.rmtree(path, ignore_errors=True)
