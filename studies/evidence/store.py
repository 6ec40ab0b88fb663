"""The evidence file, ``docs/evidence.json``: what a record holds, where it was measured, and
which inputs it was measured from.

A record is one figure the docs state::

    {"value": 34.6, "unit": "s", "median": 34.6, "min": 33.9, "max": 35.2, "n": 3,
     "status": "ok", "probe": "fresh_clone_run", "command": "snake-cosim evidence --only fresh_clone_run",
     "text": "make run on a fresh clone", "inputs_sha256": "...",
     "measured": {"date": "...", "commit": "...", "dirty": false, "machine": {...}}}

A failed measurement is a record too (``status`` "failed", ``error``, no value): it is never
dropped, and never replaced by an older value. A record is *stale* when the sources and data its
probe reads (its inputs) no longer hash to ``inputs_sha256``: the docs show it marked so.
"""
from __future__ import annotations

import datetime
import glob
import hashlib
import json
import os
import platform
import subprocess
from pathlib import Path
from typing import Any

from fmu_framework.atomic import write_text

ROOT = Path(__file__).resolve().parents[2]
#: the committed evidence file, and where a run writes without --write
EVIDENCE = ROOT / "docs" / "evidence.json"
SCRATCH = ROOT / "build" / "evidence.json"
#: the lock files the set-up installs from (their hashes go into the evidence file)
LOCKS = ("requirements.lock", "requirements-dist.lock", "requirements-test.lock")
FORMAT = 1


def machine() -> dict:
    """CPU model, cores, Python, numpy and fmpy versions of this machine."""
    import fmpy
    import numpy
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next((ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")), cpu)
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "numpy": numpy.__version__, "fmpy": fmpy.__version__, "platform": platform.platform()}


def _git(*args: str, root: Path = ROOT) -> str | None:
    try:
        out = subprocess.run(["git", *args], cwd=root, capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def provenance(root: Path = ROOT) -> dict:
    """When, at which commit (and whether the work tree differed from it: a changed tracked file
    or a new file that is not ignored) and on which machine."""
    status = _git("status", "--porcelain", root=root)
    return {"date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
            "commit": _git("rev-parse", "--short=12", "HEAD", root=root),
            "dirty": None if status is None else bool(status.strip()),
            "machine": machine()}


def input_files(patterns: tuple[str, ...], root: Path = ROOT) -> list[Path]:
    """The files of the repository that ``patterns`` (globs relative to it, ``**`` allowed)
    name, sorted: those git tracks or would (not ignored), so that a fresh clone hashes the
    same files and nothing a build writes counts."""
    files: set[Path] = set()
    for pattern in patterns:
        for name in glob.glob(str(root / pattern), recursive=True):
            path = Path(name)
            if path.is_file() and "__pycache__" not in path.parts:
                files.add(path)
    listed = _git("ls-files", "--cached", "--others", "--exclude-standard", root=root)
    if listed is not None:
        known = {root / line for line in listed.splitlines()}
        files &= known
    return sorted(files)


def inputs_hash(patterns: tuple[str, ...], root: Path = ROOT) -> str:
    """SHA-256 over the relative paths and contents of the input files."""
    digest = hashlib.sha256()
    for path in input_files(patterns, root):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0")
        digest.update(hashlib.sha256(path.read_bytes()).digest())
    return digest.hexdigest()


def file_hash(path: Path) -> str | None:
    """SHA-256 of a file's bytes, None where there is no file."""
    return hashlib.sha256(path.read_bytes()).hexdigest() if path.is_file() else None


def load(path: Path = EVIDENCE) -> dict:
    """The evidence file at ``path`` (an empty one where there is none); a file that is not an
    evidence file is refused, naming it."""
    if not path.exists():
        return {"format": FORMAT, "records": {}}
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: not an evidence file ({exc})") from None
    if not isinstance(data, dict) or not isinstance(data.get("records"), dict):
        raise ValueError(f"{path}: not an evidence file (no 'records' object)")
    return data


def save(data: dict, path: Path) -> Path:
    """Write ``data`` to ``path`` atomically: an interrupted run leaves the file as it was."""
    data = {**data, "format": FORMAT, "lock_sha256": {name: file_hash(ROOT / name) for name in LOCKS},
            "records": dict(sorted(data["records"].items()))}
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_text(path, lambda f: f.write(json.dumps(data, indent=1, sort_keys=False) + "\n"))


def is_stale(record: dict, current_hash: str) -> bool:
    """Whether ``record`` was measured from inputs other than those hashing to ``current_hash`` now."""
    return record.get("inputs_sha256") != current_hash


def spread(samples: list[float]) -> dict[str, Any]:
    """median, min, max and count of ``samples`` (a timing's spread)."""
    import statistics
    return {"value": statistics.median(samples), "median": statistics.median(samples),
            "min": min(samples), "max": max(samples), "n": len(samples)}
