"""C helpers the master compiles on first use (the C host, the stepping loop), kept in the
user's cache folder per content of their source."""
from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
from collections.abc import Callable
from pathlib import Path


def compile_c(source: Path, dest: str | os.PathLike, flags: list[str], libraries: list[str],
              what: str) -> Path:
    """``source`` compiled into ``dest`` by the system C compiler ($CC, else ``cc``) as C99 -O2
    with the FMI headers of the installed fmpy (both versions) and ``flags``, linked with
    ``libraries`` (after the source); RuntimeError naming ``what`` where there is no compiler
    or it fails."""
    from fmu_framework.native_build import FMI3, fmi_headers
    compiler = shutil.which(os.environ.get("CC") or "cc")
    if compiler is None:
        raise RuntimeError(f"no C compiler found for {what} (cc or $CC)")
    cmd = [compiler, "-std=c99", "-O2", "-I", str(fmi_headers(FMI3)), *flags, "-o", str(dest), str(source),
           *libraries]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"compiling {what} failed: {proc.stderr.strip()[-400:]}")
    return Path(dest)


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
