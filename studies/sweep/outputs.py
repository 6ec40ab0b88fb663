"""A sweep's folder: the lock that keeps one sweep in it, a variant's files (and the thread
that writes them while the next variant steps), the progress line, resuming from the records
there, and ``summary.csv`` over every variant in it."""
from __future__ import annotations

import collections
import contextlib
import csv
import json
import math
import os
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from cosim.results import write_result
from cosim.system import archive_digest
from fmu_framework.atomic import write_bytes, write_text

from .resolve import variant_ssv
from .variant import SUMMARY_METRICS


@dataclass(frozen=True)
class VariantFiles:
    """How a sweep writes a finished variant into its ``folder``: ``<id>.ssv`` (``base``, the
    base set's values, merged with the variant's; ``types``: {component: {variable: SSV
    type}}), ``<id>.csv`` or ``.npz`` by ``suffix`` (its signals) and ``<id>.meta.json`` (its
    record, with ``id``, ``files`` (the other two files' names and sizes) and, for a variant
    run again by ``retry_failed``, ``retried_after``: the status ``retried`` gives it). Each
    file atomically (renamed into place whole); the record last, since it is what marks the
    variant finished. Not fsync'd one by one (a sweep would wait for its disk at every
    variant: 1.5 MB of a 20 s run): after a power cut, resume (:func:`finished_record`) runs
    again a variant whose files are not the sizes its record lists. Small and picklable: the
    sweep's own workers get it and write their variants themselves."""
    folder: str
    suffix: str
    base: dict
    types: dict
    retried: dict = field(default_factory=dict)
    #: the key of the sweep's archive and base set in the folder's runs.json (record_run)
    run: str = ""

    def write(self, vid: str, record: dict, result) -> None:
        """The files of variant ``vid``; ``record`` gets its ``id``, ``files`` (and
        ``retried_after``)."""
        folder = Path(self.folder)
        record["id"] = vid
        if vid in self.retried:
            record["retried_after"] = self.retried[vid]
        if self.run:
            record["run"] = self.run
        files = {f"{vid}.ssv": write_bytes(folder / f"{vid}.ssv", variant_ssv(
            f"variant_{vid}", self.base, record["values"], self.types), durable=False)}
        if result is not None and len(result):
            files[f"{vid}{self.suffix}"] = write_result(result, folder / f"{vid}{self.suffix}", durable=False)
        record["files"] = {name: path.stat().st_size for name, path in files.items()}
        write_text(folder / f"{vid}.meta.json", lambda f: json.dump(record, f, indent=1, default=float),
                   durable=False)


#: the folder's file of what its sweeps ran: per archive and base set, every parameter resolved
RUNS_FILE = "runs.json"


def record_run(out: Path, system, base_set: str) -> str:
    """Write, once per sweep, what its variants run on into ``out``/runs.json: under the key
    ``<archive SHA-256, 12 digits>:<base set>``, the archive's path and SHA-256, the base set,
    its units and every parameter of every FMU resolved on the base set, with its source
    (cosim.system.SystemInfo.resolved); a variant's record keeps only its own values and this
    key (``run``). Earlier sweeps' entries are kept. Returns the key."""
    digest = archive_digest(system.path)
    key = f"{digest[:12]}:{base_set}"
    path = out / RUNS_FILE
    runs = read_runs(out)
    runs[key] = {"ssp": str(system.path), "archive_sha256": digest, "base_set": base_set,
                 "units": {"time": "s", **system.units()}, "parameters": system.resolved(base_set, {})}
    write_text(path, lambda f: json.dump(runs, f, indent=1), durable=False)
    return key


def read_runs(out: Path) -> dict:
    """The folder's runs.json ({} where there is none); ValueError naming it where it is not JSON."""
    path = Path(out) / RUNS_FILE
    if not path.exists():
        return {}
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (ValueError, UnicodeDecodeError) as exc:
        raise ValueError(f"{str(path)!r} is not JSON: {exc}") from None


def with_values(parameters: dict, values: dict) -> dict:
    """``parameters`` ({component: {name: [value, source]}}, resolved on a base set) with a
    variant's ``values`` as overrides: "component.name", a per-link name without index (every
    link) or a bare name one component has; step_size and stop_time are no parameters."""
    changed = {component: dict(names) for component, names in parameters.items()}
    for key, value in values.items():
        if key in ("step_size", "stop_time"):
            continue
        component, _, name = key.rpartition(".")
        for comp in [component] if component else [c for c in changed if key in changed[c]]:
            names = changed.get(comp, {})
            for found in [name] if name in names else [n for n in names if n.startswith(name + "[")]:
                names[found] = [value, "override"]
    return changed


def variant_meta(runs: dict, key: str, values: dict) -> dict:
    """What a run's metadata says of a variant run on ``runs[key]`` (the folder's runs.json)
    with ``values``: the archive, its base set, the variant's values and every parameter
    resolved ({} where the folder does not know the run)."""
    run = runs.get(key)
    if run is None:
        return {}
    return {"ssp": run["ssp"], "archive_sha256": run["archive_sha256"], "parameter_set": run["base_set"],
            "start_values": dict(values), "units": run["units"], "parameters": with_values(run["parameters"], values)}


def finished_record(meta: Path) -> dict | None:
    """The record of a variant finished before, None where there is none, it is unreadable, or
    a file it lists is missing or not of its size (a power cut before the kernel wrote them
    back): the variant runs again."""
    if not meta.exists():
        return None
    try:
        record = json.loads(meta.read_text())
        if record_problem(record) is not None:
            return None
        for name, size in record.get("files", {}).items():
            if (meta.parent / name).stat().st_size != size:
                return None
    except (OSError, ValueError, AttributeError, TypeError):
        return None
    return record


#: bytes of results a worker's writer thread may hold unwritten: slow spells of the disk (fsync
#: waits of a shared machine) are absorbed while the stepping goes on, and memory stays bounded
WRITER_BUDGET = 64 * 2**20


class BackgroundWriter:
    """Runs ``write(*job)`` for each :meth:`put` job in one thread, in order, while the caller
    computes the next (the master's C loop releases the GIL while it steps, and so do file
    writes and fsync). Jobs wait while the ``nbytes`` of those waiting would pass ``budget``
    (one job always may). Leaving the ``with`` block waits for every job and raises the first
    write error."""

    def __init__(self, write: Callable, budget: int = WRITER_BUDGET):
        self._write, self._error, self._budget = write, None, budget
        self._jobs: collections.deque = collections.deque()
        self._held = 0
        self._changed = threading.Condition()
        self._thread = threading.Thread(target=self._work, name="sweep-writer", daemon=True)
        self._thread.start()

    def _work(self) -> None:
        while True:
            with self._changed:
                self._changed.wait_for(lambda: self._jobs)
                job, nbytes = self._jobs[0]
            if job is None:
                return
            if self._error is None:
                try:
                    self._write(*job)
                except BaseException as exc:   # kept for the caller: a thread cannot raise to it
                    self._error = exc
            with self._changed:
                self._jobs.popleft()
                self._held -= nbytes
                self._changed.notify_all()

    def put(self, *job, nbytes: int = 0) -> None:
        """Queue a job holding ``nbytes`` (waits for room); raises an earlier job's write error."""
        if self._error is not None:
            raise self._error
        with self._changed:
            self._changed.wait_for(lambda: not self._jobs or self._held + nbytes <= self._budget)
            self._jobs.append((job, nbytes))
            self._held += nbytes
            self._changed.notify_all()

    def __enter__(self) -> BackgroundWriter:
        return self

    def __exit__(self, *exc_info) -> None:
        with self._changed:
            self._jobs.append((None, 0))
            self._changed.notify_all()
        self._thread.join()
        if self._error is not None and exc_info[0] is None:
            raise self._error


class Progress:
    """One-line progress bar with ETA on stderr (nothing when disabled), redrawn at most every
    ``every`` seconds and at the end."""

    def __init__(self, total, enabled=True, stream=None, label="", every=0.2):
        self.total, self.done, self.enabled, self.label = total, 0, enabled, label
        self.stream = stream or sys.stderr
        self.t0 = self.shown = time.perf_counter()
        self.every = every
        if enabled and label:
            self.stream.write(f"{label}: 0/{total}")
            self.stream.flush()

    def update(self, n=1):
        """Count ``n`` more finished items and redraw the line (at most every ``every`` seconds)."""
        self.done += n
        now = time.perf_counter()
        if not self.enabled or (now - self.shown < self.every and self.done < self.total):
            return
        self.shown = now
        elapsed = now - self.t0
        rate = self.done / elapsed if elapsed > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else float("inf")
        width = 30
        filled = int(width * self.done / max(self.total, 1))
        eta_text = "--:--" if not math.isfinite(eta) else f"{int(eta // 60):02d}:{int(eta % 60):02d}"
        label = f"{self.label}: " if self.label else ""
        self.stream.write(f"\r{label}[{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} "
                          f"{rate * 60:.1f}/min ETA {eta_text}")
        if self.done == self.total:
            self.stream.write("\n")
        self.stream.flush()


@contextlib.contextmanager
def locked_folder(out: Path):
    """Hold ``out/.sweep.lock`` for the sweep: a second sweep into the same folder, at the same
    time, is refused with the first one's process id (one after the other is fine: the summary
    covers every variant in the folder)."""
    import fcntl
    out.mkdir(parents=True, exist_ok=True)
    with open(out / ".sweep.lock", "a+") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.seek(0)
            pid = f.read().strip() or "?"
            raise ValueError(f"output folder {str(out)!r} is in use by another sweep (process "
                             f"{pid}): wait for it to end, or give another --out") from None
        f.seek(0)
        f.truncate()
        f.write(str(os.getpid()))
        f.flush()
        try:
            yield
        finally:
            f.truncate(0)


def remove_partial_files(folder: Path, stem: str = "*") -> int:
    """Remove the temporary files of atomic writes a killed sweep left in ``folder``
    (``.<stem>.*.part``: a variant's files, or the summary's)."""
    count = 0
    for part in folder.glob(f".{stem}.*.part"):
        with contextlib.suppress(OSError):
            part.unlink()
            count += 1
    return count




def _folder_records(vdir: Path, records: dict, ids: list) -> list[dict]:
    """This sweep's records (in its order, those that finished), then every other variant
    recorded in the folder (earlier sweeps, :func:`other_records`), by id."""
    ordered = list(dict.fromkeys(vid for vid in ids if vid in records))
    return [records[vid] for vid in ordered] + other_records(vdir, set(records))


def other_records(vdir: Path, skip: set) -> list[dict]:
    """The variant records of the folder whose ids are not in ``skip``. A file there that is no
    variant record (not JSON, or without its values and status) is refused, naming it and what
    is wrong, and left in place: the summary never drops or invents a row (the sweep checks this
    before its first variant, and again when it writes the summary)."""
    others = []
    for meta in sorted(vdir.glob("*.meta.json")):
        vid = meta.name[:-len(".meta.json")]
        if vid in skip:
            continue
        try:
            record = json.loads(meta.read_text(encoding="utf-8"))
            problem = record_problem(record)
        except (OSError, ValueError) as exc:
            problem = str(exc)
        if problem is not None:
            raise ValueError(f"{meta}: is not a variant record ({problem}): the sweep's folder holds "
                             "a file it did not write; move it out, then run again")
        record.setdefault("id", vid)
        others.append(record)
    return others


def record_problem(record) -> str | None:
    """What keeps ``record`` from being a variant record (None: nothing): a JSON object with
    ``values`` (an object of numbers or true/false) and ``status`` (a text)."""
    if not isinstance(record, dict):
        return f"a JSON {type(record).__name__}, not an object"
    if not isinstance(record.get("values"), dict):
        return "no 'values' object"
    if not isinstance(record.get("status"), str):
        return "no 'status' text"
    bad = next((k for k, v in record["values"].items() if not isinstance(v, (int, float))), None)
    return None if bad is None else f"its value {bad!r} is no number"


def write_summary(rows, path) -> Path:
    """One row per variant: id, base set, values, status (``retried_after``: the status of the
    earlier run a ``retry_failed`` resume replaced), reason, warnings (``; ``-separated), metrics,
    wall time."""
    names = sorted({k for r in rows for k in r["values"]})
    header = ["id", "base_set", *names, "status", "retried_after", "reason", "warnings", *SUMMARY_METRICS,
              "wall_s"]

    def write(f):
        w = csv.writer(f)
        w.writerow(header)
        for r in rows:
            w.writerow([r["id"], r.get("base_set", ""), *[r["values"].get(n, "") for n in names],
                        r["status"], r.get("retried_after", ""),
                        r.get("reason", "").replace("\n", " "), "; ".join(r.get("warnings", [])),
                        *[r.get(m, "") for m in SUMMARY_METRICS], f"{r.get('wall_s', 0):.3f}"])
    return write_text(path, write)
