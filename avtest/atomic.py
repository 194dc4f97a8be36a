"""Writing files so that nothing half-written is ever left behind: a temporary name beside the
target (with normal permissions, 0666 minus the umask, unlike mkstemp's 0600), then a rename.

Shared by every layer, like :mod:`avtest.errors`; it imports nothing from avtest.
"""

from __future__ import annotations

import os
import secrets
from pathlib import Path

__all__ = ["temporary_path", "open_temporary", "save_figure"]


def temporary_path(path: str | Path) -> Path:
    """A new, empty file next to *path*, to be renamed onto it once complete."""
    tmp, fd = open_temporary(path)
    os.close(fd)
    return tmp


def open_temporary(path: str | Path) -> tuple[Path, int]:
    """:func:`temporary_path` and a descriptor open on it for writing (one open, not two)."""
    path = Path(path)
    while True:
        tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.part")
        try:
            return tmp, os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:
            continue


def save_figure(fig, path: str | Path, error: type[Exception], **savefig) -> Path:
    """Save a matplotlib figure to *path* atomically and close it; ``error`` (an AvtestError
    class) for a missing directory or an image format matplotlib cannot write."""
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    try:
        if not directory.is_dir():
            raise error(f"--plot: directory {str(directory)!r} does not exist")
        fmt = path.suffix.lstrip(".").lower() or "png"
        try:
            tmp = temporary_path(path)
        except OSError as e:
            raise error(f"--plot: cannot write into {str(directory)!r} ({e.strerror})") from None
        try:
            fig.savefig(tmp, format=fmt, **{"dpi": 120, **savefig})
            os.replace(tmp, path)
        except ValueError as e:
            raise error(f"--plot: cannot write {fmt!r} images ({e})") from None
        except OSError as e:
            raise error(f"--plot: cannot write {str(path)!r} ({e.strerror})") from None
        finally:
            tmp.unlink(missing_ok=True)
    finally:
        import matplotlib.pyplot as plt

        plt.close(fig)
    return path
