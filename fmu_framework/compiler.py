"""The one compile path of the project: every C artefact (the native FMUs' binaries for every
platform, the pythonfmu flavour's kernels, the master's C stepping loop, the C host, the
benchmark's limit program) is made by :func:`compile_c`, with one flag set per purpose
(:data:`PURPOSES`), and kept in a cache by content.

The cache key is the SHA-256 of everything that decides the artefact's bytes: the compiler
(its resolved path and ``--version`` text; for a cross-compile, ziglang's version and the
target), the purpose's flags and any extra flags, the libraries, the order of the compiled
files, every file the compile is given (sources, FMI headers, generated headers: name and
bytes) and every header under the extra include folders. Change one source byte, a flag or
the compiler and the key changes, so a stale artefact is never reused; with nothing changed a
rebuild compiles nothing.

An artefact is compiled in a temporary folder inside the cache and renamed into place whole,
so an interrupted build leaves only a ``.tmp-*`` folder, which no later build takes as an
entry (and which :func:`compile_c` clears after a day). The cache lives in
``$SNAKE_COSIM_CACHE``, else ``$XDG_CACHE_HOME/snake-cosim``, else ``~/.cache/snake-cosim``,
else (a read-only home) a per-user folder in the temporary one.
"""
from __future__ import annotations

import functools
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

#: the C standard and the IEEE arithmetic every artefact keeps: no fast-math, no FMA
#: contraction, no -march=native (the numpy model's results to round-off, on any CPU)
BASE_FLAGS = ("-std=c99", "-ffp-contract=off")


@dataclass(frozen=True)
class Purpose:
    """What an artefact is for: its flags (after :data:`BASE_FLAGS`) and whether it is a
    shared library (position-independent on the host)."""
    flags: tuple[str, ...]
    shared: bool


PURPOSES = {
    # a native FMU's binary: only the FMI functions exported
    "fmu": Purpose(("-O2", "-fvisibility=hidden", "-Wall", "-Wno-unused-function"), shared=True),
    # a C kernel loaded by ctypes into the pythonfmu flavour
    "kernel": Purpose(("-O3",), shared=True),
    # a library the master loads (the stepping loop)
    "library": Purpose(("-O2", "-Wall"), shared=True),
    # a program (the C host, the limit)
    "program": Purpose(("-O2", "-Wall"), shared=False),
    # an object file for a program
    "object": Purpose(("-O2", "-c"), shared=False),
}


class NativeBuildError(RuntimeError):
    """No compiler, or a compile failed; the message names the artefact and says why."""


#: compiles run and artefacts taken from the cache in this process (the tests read them)
COUNTS = {"compiled": 0, "cached": 0}


def cache_root() -> Path:
    """The cache folder (see the module's docstring), created if need be."""
    explicit = os.environ.get("SNAKE_COSIM_CACHE")
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    for folder in ([Path(explicit)] if explicit else
                   [Path(base) / "snake-cosim", Path(tempfile.gettempdir()) / f"snake-cosim-{os.getuid()}"]):
        try:
            folder.mkdir(parents=True, exist_ok=True)
            if os.access(folder, os.W_OK):
                return folder
        except OSError:
            continue
    raise NativeBuildError(f"no writable cache folder ({explicit or base})")


def host_compiler(cc: str | None = None) -> str:
    """The system C compiler's path: ``cc``, else $CC, else ``cc`` (NativeBuildError where none)."""
    name = cc or os.environ.get("CC") or "cc"
    found = shutil.which(name)
    if found is None:
        raise NativeBuildError(f"no C compiler found (tried {name!r})")
    return found


@functools.lru_cache(maxsize=16)
def _compiler_identity(command: tuple[str, ...]) -> str:
    """What identifies a compiler for the cache: its command and the text of ``--version``
    (for ziglang: the package's version; its ``cc --version`` starts a slow process)."""
    if command[:3] == (sys.executable, "-m", "ziglang"):
        from importlib.metadata import version
        return f"ziglang {version('ziglang')}"
    try:
        proc = subprocess.run([*command, "--version"], capture_output=True, text=True, timeout=60)
        text = proc.stdout
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise NativeBuildError(f"{command[0]} --version failed: {exc}") from None
    return f"{os.path.realpath(command[0])}\n{text}"


def compiler_command(target: str | None, cc: str | None = None) -> list[str]:
    """The compiler: the system one for this machine (``target`` None), ``python -m ziglang cc
    -target TARGET`` for another platform (NativeBuildError where ziglang is not installed)."""
    if target is None:
        return [host_compiler(cc)]
    try:
        import ziglang  # noqa: F401
    except ImportError:
        raise NativeBuildError(f"ziglang is not installed: cannot compile for {target} "
                           "(pip install ziglang)") from None
    return [sys.executable, "-m", "ziglang", "cc", "-target", target]


def _flags(purpose: Purpose, target: str | None, flags: Sequence[str],
           libraries: Sequence[str]) -> tuple[list[str], list[str]]:
    """(the compiler flags, the libraries) of ``purpose`` for ``target``."""
    shared = ["-shared", *(["-fPIC"] if target is None or "linux" in target else [])] if purpose.shared else []
    libm = ["-lm"] if target is None or "linux" in target else []
    return [*BASE_FLAGS, *purpose.flags, *shared, *flags], [*libraries, *libm]


def _digest_files(digest, files: Mapping[str, bytes]) -> None:
    for name in sorted(files):
        digest.update(name.encode() + b"\0" + hashlib.sha256(files[name]).digest())


def headers_under(folders: Sequence[Path]) -> dict[str, bytes]:
    """{relative path: bytes} of every header below ``folders`` (what an include folder offers)."""
    return {f"{k}/{p.relative_to(folder)}": p.read_bytes() for k, folder in enumerate(folders)
            for p in sorted(Path(folder).rglob("*.h"))}


def cache_key(command: Sequence[str], flags: Sequence[str], libraries: Sequence[str], compiled: Sequence[str],
              files: Mapping[str, bytes], include_dirs: Sequence[Path], name: str) -> str:
    """The SHA-256 of everything that decides the artefact (see the module's docstring). The
    interpreter that runs ``python -m ziglang`` is not part of it (its path differs per clone
    and virtual environment; ziglang's version is the compiler's identity)."""
    stable = ["python", *command[1:]] if command and command[0] == sys.executable else list(command)
    digest = hashlib.sha256(json.dumps({"command": stable, "compiler": _compiler_identity(tuple(command)),
                                        "flags": list(flags),
                                        "libraries": list(libraries), "compiled": list(compiled),
                                        "name": name}).encode())
    _digest_files(digest, files)
    _digest_files(digest, headers_under(include_dirs))
    return digest.hexdigest()


def compile_c(files: Mapping[str, bytes], compiled: Sequence[str], name: str, purpose: str,
              target: str | None = None, flags: Sequence[str] = (), libraries: Sequence[str] = (),
              include_dirs: Sequence[Path] = (), cc: str | None = None, what: str | None = None) -> Path:
    """The artefact ``name`` compiled from ``files`` ({file name: bytes}, written into one
    folder that is on the include path; ``compiled``: those given to the compiler, in order)
    for ``purpose`` (a key of :data:`PURPOSES`) and ``target`` (None: this machine, with the
    system C compiler or ``cc``; else a ziglang target), with extra ``flags``, ``libraries``
    (after the sources) and ``include_dirs``. Returns its path in the cache: compiled on the
    first call, taken from the cache on every later one with the same inputs. NativeBuildError
    names ``what`` (default ``name``) and the target where there is no compiler or it fails."""
    job = _Job.of(files, compiled, name, purpose, target, flags, libraries, include_dirs, cc)
    if job.artefact.is_file():
        COUNTS["cached"] += 1
        return job.artefact
    root = job.artefact.parents[1]
    root.mkdir(parents=True, exist_ok=True)
    _clear_stale(root)
    work = Path(tempfile.mkdtemp(prefix=".tmp-", dir=root))
    try:
        job.run(work, what or name)
        try:
            os.rename(work / "out", job.artefact.parent)        # whole or not at all
        except OSError:
            if not job.artefact.is_file():          # unless another process made it first
                raise
    finally:
        shutil.rmtree(work, ignore_errors=True)
    COUNTS["compiled"] += 1
    return job.artefact


def cached(files: Mapping[str, bytes], compiled: Sequence[str], name: str, purpose: str,
           target: str | None = None, flags: Sequence[str] = (), libraries: Sequence[str] = (),
           include_dirs: Sequence[Path] = (), cc: str | None = None) -> Path | None:
    """What :func:`compile_c` would return with these arguments where the cache holds it
    already, else None (nothing is compiled)."""
    try:
        job = _Job.of(files, compiled, name, purpose, target, flags, libraries, include_dirs, cc)
    except NativeBuildError:
        return None
    return job.artefact if job.artefact.is_file() else None


@dataclass(frozen=True)
class _Job:
    """One compile: the command, its flags and libraries, its inputs, and where its artefact
    goes in the cache (``<cache>/c/<key>/<name>``)."""
    command: tuple[str, ...]
    flags: tuple[str, ...]
    libraries: tuple[str, ...]
    compiled: tuple[str, ...]
    files: Mapping[str, bytes]
    include_dirs: tuple[Path, ...]
    target: str | None
    artefact: Path

    @classmethod
    def of(cls, files, compiled, name, purpose, target, flags, libraries, include_dirs, cc) -> _Job:
        if purpose not in PURPOSES:
            raise ValueError(f"purpose={purpose!r} is invalid: choose one of {', '.join(PURPOSES)}")
        command = compiler_command(target, cc)
        all_flags, all_libraries = _flags(PURPOSES[purpose], target, flags, libraries)
        key = cache_key(command, all_flags, all_libraries, compiled, files, include_dirs, name)
        return cls(tuple(command), tuple(all_flags), tuple(all_libraries), tuple(compiled), files,
                   tuple(Path(d) for d in include_dirs), target, cache_root() / "c" / key[:32] / name)

    def run(self, work: Path, what: str) -> None:
        """Compile in ``work``: the files into ``work``/src (the compiler's folder, so that its
        messages name the files alone), the artefact into ``work``/out."""
        src, out = work / "src", work / "out"
        src.mkdir()
        out.mkdir()
        for file_name, data in self.files.items():
            (src / file_name).write_bytes(data)
        includes = [arg for folder in (src, *self.include_dirs) for arg in ("-I", str(folder))]
        dest = out / self.artefact.name
        cmd = [*self.command, *self.flags, *includes, "-o", str(dest), *self.compiled,
               *self.libraries]
        where = self.target or "system cc"
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=src)
        except (OSError, subprocess.TimeoutExpired) as exc:
            raise NativeBuildError(f"compiling {what} ({where}) failed: {exc}") from None
        if proc.returncode != 0 or not dest.is_file():
            raise NativeBuildError(f"compiling {what} ({where}) failed ({proc.returncode}): "
                                   f"{proc.stderr.strip()[-600:]}")


def _clear_stale(root: Path, age: float = 86400.0) -> None:
    """Remove temporary folders of compiles that were interrupted more than ``age`` seconds ago."""
    now = time.time()
    for folder in root.glob(".tmp-*"):
        try:
            if now - folder.stat().st_mtime > age:
                shutil.rmtree(folder, ignore_errors=True)
        except OSError:
            continue


def source_files(*paths: Path, **generated: str) -> dict[str, bytes]:
    """{file name: bytes} of ``paths`` (each with the ``.h`` of its stem where there is one)
    and of the ``generated`` headers ({file name: text})."""
    files: dict[str, bytes] = {}
    for path in paths:
        files[path.name] = path.read_bytes()
        header = path.with_suffix(".h")
        if path.suffix == ".c" and header.exists():
            files[header.name] = header.read_bytes()
    files.update({file_name: text.encode() for file_name, text in generated.items()})
    return files
