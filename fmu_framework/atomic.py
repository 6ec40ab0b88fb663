"""Atomic file output: write to a temporary file beside the destination, then rename.

A reader (or a crash) never sees a half-written CSV, FMU, SSP, PNG or JSON: the destination
either keeps its previous content or gets the complete new one.
"""
from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

#: a file's path as callers give it
PathLike = str | os.PathLike


def _default_mode() -> int:
    """0666 less the process umask: what open() would have given the file (mkstemp gives 0600)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


_MODE = _default_mode()


@contextlib.contextmanager
def atomic_output(dest: PathLike, suffix: str | None = None) -> Iterator[str]:
    """Yield a temporary path in dest's folder; on success it replaces ``dest``. ``suffix``
    (default ".part") matters to writers that pick a format from the name (matplotlib)."""
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=dest.parent, prefix=f".{dest.stem}.", suffix=suffix or ".part")
    os.close(fd)
    try:
        yield tmp
        os.chmod(tmp, _MODE)
        os.replace(tmp, dest)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def write_text(dest: PathLike, write: Callable[[Any], Any], binary: bool = False) -> Path:
    """Atomically write ``dest`` with ``write(f)`` on an open file (fsync'd before the rename)."""
    with atomic_output(dest) as tmp:
        with open(tmp, "wb") if binary else open(tmp, "w", newline="") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
    return Path(dest)


def write_bytes(dest: PathLike, data: bytes) -> Path:
    """Atomically write ``data`` to ``dest``."""
    return write_text(dest, lambda f: f.write(data), binary=True)
