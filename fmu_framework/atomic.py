"""Where every output goes, and how it is written: the output policy of every command.

What sits at the path decides (:func:`output_target`):

* a regular file, or nothing: written to a temporary file beside it, then renamed over it, so a
  reader (or a crash) never sees a half-written CSV, FMU, SSP, PNG or JSON: the path keeps its
  previous content or gets the complete new one;
* a symbolic link: followed (through every link) to its target, which is replaced so; the
  link stays a link;
* a character or block device, a FIFO, or ``-`` (standard output): written as a stream, once
  the content is complete (it is first written to a temporary file elsewhere);
* anything else (a folder, a socket, a link loop): refused, naming the path as given.

Every error names the path the user gave, never the temporary one.
"""
from __future__ import annotations

import contextlib
import os
import shutil
import stat
import sys
import tempfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .faults import fault_point

#: a file's path as callers give it
PathLike = str | os.PathLike
#: the path that means standard output
STDOUT = "-"


def _default_mode() -> int:
    """0666 less the process umask: what open() would have given the file (mkstemp gives 0600)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


_MODE = _default_mode()


@dataclass(frozen=True)
class OutputTarget:
    """Where an output given as ``given`` is written: ``path`` (a symlink's final target) and
    whether it is a ``stream`` (device, FIFO, standard output) or a file replaced atomically."""
    given: str
    path: Path
    stream: bool

    @property
    def stdout(self) -> bool:
        """Whether the output is standard output (``-``)."""
        return self.given == STDOUT


def output_target(dest: PathLike) -> OutputTarget:
    """The :class:`OutputTarget` of ``dest``, or ValueError naming ``dest`` where nothing can be
    written there (a folder, a socket, a symbolic link loop)."""
    given = os.fspath(dest)
    if given == STDOUT:
        return OutputTarget(given, Path(STDOUT), True)
    link = os.path.islink(given)
    if link and _names_a_descriptor(given):     # /dev/stdout, /dev/fd/3: whatever they lead to
        return OutputTarget(given, Path(given), True)
    try:
        mode = os.stat(given).st_mode           # through every link
    except (FileNotFoundError, NotADirectoryError):   # nothing there (or a dangling link's target)
        return OutputTarget(given, Path(os.path.realpath(given) if link else given), False)
    except OSError as exc:
        loop = " (a symbolic link that leads to itself)" if link else ""
        raise ValueError(f"{given!r} cannot be written: {exc.strerror or exc}{loop}") from None
    if stat.S_ISREG(mode):
        return OutputTarget(given, Path(os.path.realpath(given) if link else given), False)
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) or stat.S_ISFIFO(mode):
        return OutputTarget(given, Path(given), True)      # opened as given (/dev/stdout)
    kind = "a directory, not a file" if stat.S_ISDIR(mode) else \
        "a socket" if stat.S_ISSOCK(mode) else "not a regular file, device or FIFO"
    raise ValueError(f"{given!r} is {kind}")


def _names_a_descriptor(path: str) -> bool:
    """Whether the chain of links from ``path`` passes through an open file descriptor's name
    (/proc/.../fd/N, /dev/fd/N): the shell's redirection, a stream even where it is a file."""
    for _ in range(40):
        if path.startswith(("/proc/", "/dev/fd/")):
            return True
        if not os.path.islink(path):
            return False
        path = os.path.join(os.path.dirname(path), os.readlink(path))
    return False


@contextlib.contextmanager
def atomic_output(dest: PathLike, suffix: str | None = None) -> Iterator[str]:
    """Yield a temporary path; on success its content goes to ``dest`` by the output policy
    (module docstring). ``suffix`` (default ".part") matters to writers that pick a format from
    the name (matplotlib)."""
    target = output_target(dest)
    folder = None if target.stream else target.path.parent
    try:
        if folder is not None and not folder.is_dir():
            blocking = next((p for p in (folder, *folder.parents) if p.exists() and not p.is_dir()), None)
            if blocking is not None:
                raise ValueError(f"{target.given!r} cannot be written: {str(blocking)!r} is not a folder")
            folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{target.path.stem}.", suffix=suffix or ".part")
    except OSError as exc:
        raise OSError(exc.errno, f"{target.given!r} cannot be written: {exc.strerror}") from None
    os.close(fd)
    try:
        try:
            fault_point("made", target.given)
            yield tmp
            fault_point("written", target.given)
            if target.stream:
                _copy_to_stream(tmp, target)
            else:
                os.chmod(tmp, _MODE)
                os.replace(tmp, target.path)
        except OSError as exc:
            raise OSError(exc.errno, f"{target.given!r} cannot be written: {exc.strerror or exc}") from None
        fault_point("renamed", target.given)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _copy_to_stream(tmp: str, target: OutputTarget) -> None:
    with open(tmp, "rb") as src:
        if target.stdout:
            sys.stdout.flush()
            shutil.copyfileobj(src, sys.stdout.buffer)
            sys.stdout.buffer.flush()
        else:
            with open(target.path, "wb") as out:
                shutil.copyfileobj(src, out)


def write_text(dest: PathLike, write: Callable[[Any], Any], binary: bool = False, durable: bool = True) -> Path:
    """Write ``dest`` with ``write(f)`` on an open file, by the output policy: fsync'd before
    the rename, unless not ``durable`` (a sweep's files of one variant: the rename is atomic
    all the same; the kernel writes the data back when it does, and the sweep's record of the
    variant checks what a power cut left, docs/sweeps.md)."""
    with atomic_output(dest) as tmp:
        with open(tmp, "wb") if binary else open(tmp, "w", newline="") as f:
            write(f)
            f.flush()
            if durable:
                os.fsync(f.fileno())
    return Path(dest)


def write_bytes(dest: PathLike, data: bytes, durable: bool = True) -> Path:
    """Write ``data`` to ``dest`` by the output policy (``durable``: as write_text)."""
    return write_text(dest, lambda f: f.write(data), binary=True, durable=durable)
