"""C helpers the master compiles on first use (the C host, the stepping loop), kept in the
user's cache folder per content of their source."""
from __future__ import annotations

import hashlib
import os
from collections.abc import Callable
from pathlib import Path


def cached_build(source: Path, name: str, build: Callable[[Path], Path]) -> Path:
    """``build(dest)`` of ``source`` once per content into the user's cache folder
    ($XDG_CACHE_HOME or ~/.cache, snake-cosim/): runs in temporary folders of their own, and
    other processes, keep finding it. Written whole or not at all."""
    digest = hashlib.sha256(source.read_bytes()).hexdigest()[:16]
    folder = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "snake-cosim"
    target = folder / f"{name}-{digest}"
    if not target.exists():
        folder.mkdir(parents=True, exist_ok=True)
        partial = build(folder / f".{target.name}.{os.getpid()}")
        os.replace(partial, target)
    return target
