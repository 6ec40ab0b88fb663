"""Scripted variant runs of an SSP archive: grids, files or Python lists of variants, run in
parallel worker processes here or on a Dask cluster, each written as an SSP parameter set.

A **variant** is a mapping ``"component.parameter" -> value`` (any FMU parameter; a plant
parameter without index, e.g. ``plant.c_n``, means every link), plus optionally ``step_size``
and ``stop_time``. A bare parameter name (``alpha``) is accepted when exactly one component has
it. Every variant is applied on top of a base parameter set of the archive (default: its
default set). A value the run would not use (``v_ref`` where the guidance gives the set-points)
is refused, and so is a sweep of more than ``max_variants`` (counted before anything is built).

Output folder::

    summary.csv                 one row per variant in the folder (this sweep's first, then
                                earlier ones): id, base set, values, status, reason, metrics,
                                wall time
    variants/<id>.ssv           the variant as an SSP parameter set: the base set merged with
                                the variant, names "component.variable" (bind it at system
                                level to re-run the variant in any SSP tool)
    variants/<id>.csv           all signals (ssp.master CSV, with <id>.meta.json: parameters,
                                package versions, wall time, status, failure reason)

A variant's id covers the archive's content, the base set and the values: a sweep resumed after
the archive was rebuilt runs its variants anew. Runs are isolated: a diverging or failing
variant is recorded with its reason and the sweep goes on; an interrupted sweep resumes,
skipping variants whose record is already written (``retry_failed`` runs timeout, error and
failed ones again); every file is written atomically, and the temporary files of a killed sweep
are removed on resume. One sweep at a time holds a folder (``.sweep.lock``). Workers get the SSP
as bytes, so a Dask cluster needs no shared file system (their copies are removed when the sweep
ends); its results come back to the caller, which writes the files. The sweep's own local
worker processes write their variants' CSVs themselves (in parallel); the caller writes the
rest.
"""
from __future__ import annotations

import atexit
import contextlib
import csv
import hashlib
import io
import itertools
import json
import math
import os
import shutil
import signal
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from controller_fmu.snake_controller.heading import wrap_angle
from cosim.master import SimulationError, check_time_limit, simulate
from cosim.results import write_csv
from cosim.system import RUN_KEYS, archive_digest, as_system, cached_system
from fmu_framework import __version__
from fmu_framework.atomic import write_bytes, write_text
from plant_fmu.snake_plant.model import SnakeParameters
from ssp.package import NS, SSV, value_text

from . import metrics
from .parameters import check_effective, effective, received_references
from .plots import link_count

PLANT = SnakeParameters.DEFAULTS
SUMMARY_METRICS = ("mean_v", "final_heading_error", "cot", "max_abs_u")
#: most variants a sweep builds unless told otherwise (``max_variants``, ``--max-variants``)
MAX_VARIANTS = 100_000


# ----------------------------------------------------------------------------- variants
def parse_grid(spec: str, max_points: int = MAX_VARIANTS):
    """``name=start:stop:num`` (inclusive, num points) or ``name=v1,v2,...`` -> (name, values);
    an axis of more than ``max_points`` points is refused before it is built."""
    name, sep, rhs = spec.partition("=")
    if not sep or not name.strip() or not rhs.strip():
        raise ValueError(f"grid {spec!r}: expected name=start:stop:num or name=v1,v2,...")
    try:
        if ":" in rhs:
            start, stop, num = rhs.split(":")
            num = int(num)
            if num < 1:
                raise ValueError
            if num > max_points:
                raise OverflowError
            # linspace's points rounded to 12 digits: 0.6, not 0.6000000000000001, in files
            values = [float(f"{v:.12g}") for v in np.linspace(float(start), float(stop), num)]
        else:
            values = [_value(v) for v in rhs.split(",")]
    except OverflowError:
        raise ValueError(f"grid {spec!r}: {num} points, at most {max_points} variants (raise the "
                         "limit with --max-variants)") from None
    except ValueError:
        raise ValueError(f"grid {spec!r}: values must be numbers (start:stop:num with num >= 1, "
                         "or a comma-separated list)") from None
    if not all(isinstance(v, bool) or math.isfinite(v) for v in values):
        raise ValueError(f"grid {spec!r}: values must be finite numbers")
    return name.strip(), values


def _value(text):
    text = str(text).strip()
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    return float(text)


def grid(axes, max_variants: int = MAX_VARIANTS) -> list[dict]:
    """Cartesian product of {name: values} (or a list of (name, values)), first name slowest.
    Its size is checked before anything is built: at most ``max_variants``."""
    axes = list(axes.items()) if isinstance(axes, dict) else list(axes)
    names = [n for n, _ in axes]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(f"grid axis {twice[0]!r} is given twice")
    check_count(math.prod(len(v) for _, v in axes), max_variants,
                " x ".join(f"{len(v)} {n}" for n, v in axes))
    return [dict(zip(names, combo)) for combo in itertools.product(*[v for _, v in axes])]


def check_count(count: int, max_variants: int, what: str = ""):
    """ValueError giving the count when a sweep would have more than ``max_variants``."""
    if count > max_variants:
        raise ValueError(f"the sweep would have {count} variants{f' ({what})' if what else ''}: "
                         f"at most {max_variants}; raise the limit with --max-variants")


def read_text_file(path) -> str:
    """A sweep file's text: UTF-8, with or without a byte-order mark (as spreadsheets save it);
    ValueError naming the file for UTF-16/32 or other bytes."""
    data = Path(path).read_bytes()
    for bom, name in ((b"\xff\xfe\x00\x00", "UTF-32"), (b"\x00\x00\xfe\xff", "UTF-32"),
                      (b"\xff\xfe", "UTF-16"), (b"\xfe\xff", "UTF-16")):
        if data.startswith(bom):
            raise ValueError(f"{path}: the file is {name} text; save it as UTF-8")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: the file is not UTF-8 text (byte {data[exc.start]:#04x} at "
                         f"offset {exc.start}); save it as UTF-8") from None


def read_variants_file(path) -> list[dict]:
    """Variants from a CSV (header = names, one row per variant with a cell for every column;
    an empty cell keeps the base set's value) or a TOML file (``[[variant]]`` tables of name =
    number or true/false)."""
    path = Path(path)
    text = read_text_file(path)
    if path.suffix.lower() == ".toml":
        return _toml_variants(path, text)
    rows = [row for row in csv.reader(io.StringIO(text, newline="")) if row]
    if not rows:
        raise ValueError(f"{path}: empty file (expected a header of parameter names)")
    header = [h.strip() for h in rows[0]]
    if any(not h for h in header):
        raise ValueError(f"{path}, line 1: column {header.index('') + 1} has no name")
    return [_csv_variant(path, line, header, row) for line, row in enumerate(rows[1:], start=2)]


def _csv_variant(path, line, header, row) -> dict:
    if len(row) != len(header):
        raise ValueError(f"{path}, line {line}: {len(row)} values for {len(header)} columns "
                         f"({', '.join(header)}): give every column a cell (an empty cell keeps "
                         "the base set's value)")
    variant = {}
    for column, (name, text) in enumerate(zip(header, row), start=1):
        where = f"{path}, line {line}, column {column} ({name})"
        if text.strip() == "":
            continue                      # an empty cell, written as such: the base set's value
        try:
            variant[name] = _value(text)
        except ValueError:
            raise ValueError(f"{where}: {text.strip()!r} is not a number or true/false") from None
        if not isinstance(variant[name], bool) and not math.isfinite(variant[name]):
            raise ValueError(f"{where}: {text.strip()!r} is not a finite number")
    return variant


def _toml_variants(path, text) -> list[dict]:
    import tomllib
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: not valid TOML: {exc}") from None
    rows = data.get("variant")
    if not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows):
        raise ValueError(f"{path}: expected [[variant]] tables")
    for k, row in enumerate(rows, start=1):
        for name, value in row.items():
            if isinstance(value, bool):
                continue
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"{path}, variant {k}: {name} = {value!r} is not a finite number "
                                 "or true/false")
    return [dict(r) for r in rows]


def variant_id(base_set: str, values: dict, archive: str = "") -> str:
    """Stable id of a variant: the same archive content (``archive``: its digest), base set and
    values give the same id (resume); a rebuilt archive gives new ids."""
    blob = json.dumps({"archive": archive, "base": base_set, "values": values}, sort_keys=True,
                      default=float)
    return hashlib.sha1(blob.encode()).hexdigest()[:12]


def variant_ssv(name: str, base: dict, values: dict, types: dict) -> bytes:
    """The base set merged with the variant as one ParameterSet, names "component.variable"."""
    from lxml import etree
    merged = {**base, **{k: v for k, v in values.items() if k not in RUN_KEYS}}
    root = etree.Element(f"{SSV}ParameterSet", nsmap={"ssv": NS["ssv"]}, version="1.0", name=name)
    params = etree.SubElement(root, f"{SSV}Parameters")
    for key in sorted(merged):
        comp, var = key.split(".", 1)
        p = etree.SubElement(params, f"{SSV}Parameter", name=key)
        vtype = types[comp][var]
        etree.SubElement(p, f"{SSV}{vtype}", value=value_text(vtype, merged[key]))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


# ----------------------------------------------------------------------------- one variant
_SSP_CACHE: dict = {}


def _local_ssp(ssp):
    """A path for the SSP given as a path or as bytes (written once per worker process, removed
    by :func:`forget_local_archives` or at the process's exit)."""
    if isinstance(ssp, (bytes, bytearray)):
        digest = hashlib.sha1(ssp).hexdigest()
        path = _SSP_CACHE.get(digest)
        if path is None or not os.path.exists(path):
            fd, path = tempfile.mkstemp(prefix="snake_sweep_", suffix=".ssp")
            with os.fdopen(fd, "wb") as f:
                f.write(ssp)
            if not _SSP_CACHE:
                atexit.register(forget_local_archives)
            _SSP_CACHE[digest] = path
        return path
    return str(ssp)


def forget_local_archives():
    """Remove the archives :func:`_local_ssp` wrote in this process (a Dask worker's copies:
    the sweep runs this on every worker when it ends) and free their loaded FMUs."""
    from cosim.master import release_loaded
    release_loaded()
    for path in _SSP_CACHE.values():
        with contextlib.suppress(OSError):
            os.unlink(path)
    _SSP_CACHE.clear()


def summary_metrics(r, xi_ref, mass) -> dict:
    """Mean speed over the last quarter of the run, final heading error against ``xi_ref`` (the
    heading set-point the controller received: a constant, or one value per row; None for an
    open-loop run, which has no heading set-point, and the error is empty), cost of transport
    over the last half (``mass``: the snake's total mass), largest |u|."""
    t = r["time"]
    quarter = t >= t[0] + 0.75 * (t[-1] - t[0])
    half_from = t[0] + 0.5 * (t[-1] - t[0])
    final_ref = None if xi_ref is None else float(np.asarray(xi_ref).reshape(-1)[-1])
    err = "" if final_ref is None else float(wrap_angle(r["plant.xi"][-1] - final_ref))
    try:
        cot = metrics.cost_of_transport(t, r["plant.power"], r["plant.w_x"], r["plant.w_y"],
                                        mass=mass, t_from=half_from)[0]
    except ZeroDivisionError:
        cot = float("nan")
    u = [r[c] for c in r.dtype.names if c.startswith("controller.u[")]
    return {"mean_v": float(np.mean(r["plant.v"][quarter])), "final_heading_error": err,
            "cot": float(cot), "max_abs_u": float(np.max(np.abs(u)))}


#: default wall-time limit of one variant [s]: generous (a 20 s run takes ~0.2 s here)
VARIANT_TIME_LIMIT = 600.0


def run_variant(ssp, base_set: str, values: dict,
                time_limit: float | None = VARIANT_TIME_LIMIT) -> tuple[dict, np.ndarray | None]:
    """Run one (qualified) variant; never raises: returns (record, result or None). Status:
    ok, failed (the run stopped: reason), timeout (past ``time_limit`` wall seconds of stepping;
    the rows computed so far are kept), interrupted (by a signal: not recorded as finished, so
    a resumed sweep runs it again) or error."""
    import fmpy
    import pythonfmu
    t0 = time.perf_counter()
    record = {"values": values, "base_set": base_set, "status": "ok", "reason": "",
              "versions": {"snake-cosim": __version__, "fmpy": fmpy.__version__,
                           "pythonfmu": pythonfmu.__version__, "numpy": np.__version__,
                           "python": sys.version.split()[0]}}
    result = None
    try:
        path = _local_ssp(ssp)
        start = {k: v for k, v in values.items() if k not in RUN_KEYS}
        result = simulate(path, base_set, start_values=start,
                          step_size=values.get("step_size"), stop_time=values.get("stop_time"),
                          time_limit=time_limit)
        system = cached_system(path)
        value = effective(system, base_set, start)
        mass = sum(value(f"plant.m[{i}]", PLANT["m"]) for i in range(1, link_count(result) + 1))
        xi_ref = received_references(result, system, base_set, start)["xi_ref"]
        record.update(summary_metrics(result, xi_ref, mass))
    except SimulationError as exc:
        status = "timeout" if exc.timed_out else "interrupted" if exc.interrupted else "failed"
        reason = f"{exc} (limit {time_limit:g} s)" if exc.timed_out else str(exc)
        record.update(status=status, reason=reason)
        result = exc.partial
    except Exception as exc:  # a bad variant must not stop the sweep
        record.update(status="error", reason=f"{type(exc).__name__}: {exc}")
    record["wall_s"] = time.perf_counter() - t0
    return record, result


def _task(ssp, base_set, values, time_limit=VARIANT_TIME_LIMIT, csv_path=None):
    """Worker entry point (module level, so it pickles for processes and Dask): (record,
    result). With ``csv_path`` (the sweep's own process pool, on the same disk) the worker
    writes the result's CSV there itself, atomically, and returns None for it: the CSVs are
    written in parallel, not one after the other by the sweep process, and nothing large is
    sent back."""
    record, result = run_variant(ssp, base_set, values, time_limit)
    if csv_path is not None and record["status"] != "interrupted":
        if result is not None and len(result):
            write_csv(result, csv_path)
        result = None
    return record, result


def _worker_init(temp_folder=None):
    """In each local worker process: die with the sweep process (Linux: the kernel sends
    SIGKILL when the parent exits, however it exits, SIGKILL included); unpack FMUs into the
    sweep's ``temp_folder`` (the sweep removes it, also after killing its workers)."""
    if temp_folder is not None:
        os.environ["TMPDIR"] = tempfile.tempdir = temp_folder
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # Ctrl-C is the sweep process's to handle
    if sys.platform.startswith("linux"):
        import ctypes
        PR_SET_PDEATHSIG = 1
        ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() == 1:             # the parent died before the line above ran
        os._exit(1)


class SweepStopped(SimulationError):
    """A sweep stopped by SIGINT or SIGTERM; finished variants are kept (resume reruns the rest)."""


# ----------------------------------------------------------------------------- sweep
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


def remove_partial_files(vdir: Path) -> int:
    """Remove the temporary files of atomic writes a killed sweep left (``.<id>.*.part``)."""
    count = 0
    for part in vdir.glob(".*.part"):
        with contextlib.suppress(OSError):
            part.unlink()
            count += 1
    return count


#: statuses ``retry_failed`` runs again on resume
RETRIED = ("timeout", "error", "failed")


def _earlier(meta: Path) -> dict | None:
    """The record of a variant finished before, None where there is none (or it is unreadable:
    the variant runs again)."""
    if not meta.exists():
        return None
    try:
        return json.loads(meta.read_text())
    except (OSError, ValueError):
        return None


def plan_variants(system, variants, base_set, max_variants=MAX_VARIANTS, progress=None):
    """Qualified variants and their ids (in the given order), and the distinct ones to run:
    every name resolved and checked once, duplicates dropped in one pass."""
    check_count(len(variants), max_variants)
    digest = archive_digest(system.path)
    qualified, ids, distinct = [], [], {}
    for values in variants:
        q = system.resolve(values)
        check_effective(system, base_set, q)
        vid = variant_id(base_set, q, digest)
        qualified.append(q)
        ids.append(vid)
        distinct.setdefault(vid, q)
        if progress is not None:
            progress.update()
    return qualified, ids, distinct


def run_sweep(ssp, variants, out_dir, base_set=None, workers=None, executor=None,
              client=None, scheduler=None, progress=True,
              time_limit: float | None = VARIANT_TIME_LIMIT, max_variants: int = MAX_VARIANTS,
              retry_failed: bool = False) -> list[dict]:
    """Run every variant and write the output folder (see the module docstring).

    ``base_set``: the parameter set the variants change (default: the archive's default set).
    Execution: ``client`` (a dask.distributed Client) or ``scheduler`` ("tcp://host:port") runs
    on Dask; ``executor`` (any concurrent.futures.Executor) is used as given; otherwise a
    process pool of ``workers`` processes (default: the machine's cores), which exit with the
    sweep process. ``time_limit``: wall seconds a variant's stepping may take (status timeout
    past it; None: no limit). ``max_variants``: more variants are refused before any is
    built. ``retry_failed``: a resumed sweep runs variants recorded as timeout, error or failed
    again (by default they are kept as recorded). SIGINT (Ctrl-C) or SIGTERM stops a local
    sweep: the workers are terminated, finished variants are kept (and listed in the summary)
    and SweepStopped is raised. Returns the summary rows in the order of ``variants``; the
    summary file lists every variant in the folder, from earlier sweeps too.
    """
    check_time_limit(time_limit)
    ssp = Path(ssp)
    system = as_system(ssp)
    ssp = system.path
    base_set = base_set or system.default_set
    if base_set not in system.parameter_set_names:
        raise ValueError(f"base parameter set {base_set!r} is not in {str(ssp)!r}; known: "
                         f"{', '.join(system.parameter_set_names)}")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f"output folder {str(out)!r} is a file")
    preparing = Progress(len(variants), enabled=progress and len(variants) > 1000,
                         label="preparing variants")
    qualified, ids, distinct = plan_variants(system, variants, base_set, max_variants, preparing)
    with locked_folder(out):
        return _sweep_in(ssp, system, base_set, ids, distinct, out, workers, executor, client,
                         scheduler, progress, time_limit, retry_failed)


def _sweep_in(ssp, system, base_set, ids, distinct, out, workers, executor, client, scheduler,
              progress, time_limit, retry_failed) -> list[dict]:
    """The sweep in its (locked) folder: resume, run what is left, write the summary."""
    vdir = out / "variants"
    vdir.mkdir(parents=True, exist_ok=True)
    remove_partial_files(vdir)
    types = system.parameter_types()
    base = {k: (v if types[k.split(".", 1)[0]].get(k.split(".", 1)[1]) != "Boolean"
                else v.strip().lower() == "true") for k, v in system.set_values(base_set).items()}
    records, todo, previous = {}, [], {}
    for vid, values in distinct.items():
        record = _earlier(vdir / f"{vid}.meta.json")
        if record is not None and retry_failed and record.get("status") in RETRIED:
            previous[vid] = record["status"]      # run again; the summary says it was retried
            record = None
        if record is not None:                   # finished before: resume
            records[vid] = record
        else:
            todo.append((vid, values))
    bar = Progress(len(todo), enabled=progress)
    dask = client is not None or scheduler is not None
    payload = ssp.read_bytes() if dask else str(ssp)

    def finish(vid, record, result):
        if record["status"] == "interrupted":     # not finished: a resumed sweep runs it again
            return
        record["id"] = vid
        if vid in previous:
            record["retried_after"] = previous[vid]
        write_bytes(vdir / f"{vid}.ssv", variant_ssv(f"variant_{vid}", base, record["values"], types))
        if result is not None and len(result):
            write_csv(result, vdir / f"{vid}.csv")
        write_text(vdir / f"{vid}.meta.json", lambda f: json.dump(record, f, indent=1, default=float))
        records[vid] = record
        bar.update()

    try:
        if todo and dask:
            _run_dask(payload, base_set, todo, finish, client, scheduler, time_limit)
        elif todo:
            _run_local(payload, base_set, todo, finish, executor, workers, time_limit,
                       csv_for=lambda vid: str(vdir / f"{vid}.csv"))
    finally:                                      # also for what finished before a stop
        write_summary(_folder_records(vdir, records, ids), out / "summary.csv")
    return [records[vid] for vid in ids]


def _folder_records(vdir: Path, records: dict, ids: list) -> list[dict]:
    """This sweep's records (in its order, those that finished), then every other variant
    recorded in the folder (earlier sweeps), by id."""
    ordered = list(dict.fromkeys(vid for vid in ids if vid in records))
    others = []
    for meta in sorted(vdir.glob("*.meta.json")):
        vid = meta.name[:-len(".meta.json")]
        if vid in records:
            continue
        with contextlib.suppress(OSError, ValueError):
            record = json.loads(meta.read_text())
            record.setdefault("id", vid)
            others.append(record)
    return [records[vid] for vid in ordered] + others


def _run_local(payload, base_set, todo, finish, executor, workers, time_limit, csv_for):
    """``executor`` as given, or a spawned process pool of ``workers`` (default: cores), whose
    workers write each variant's CSV at ``csv_for(id)`` themselves."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed
    own = executor is None
    if own:
        temp_folder = tempfile.mkdtemp(prefix="snake_sweep_workers_")
        executor = ProcessPoolExecutor(max_workers=workers or os.cpu_count() or 1,
                                       mp_context=multiprocessing.get_context("spawn"),
                                       initializer=_worker_init, initargs=(temp_folder,))
    done = 0
    try:
        with _signals_stop():
            futures = {executor.submit(_task, payload, base_set, values, time_limit,
                                       csv_for(vid) if own else None): vid
                       for vid, values in todo}
            for fut in as_completed(futures):
                finish(futures[fut], *fut.result())
                done += 1
    except _Stop as stop:
        if own:
            _terminate(executor)
        raise SweepStopped(f"sweep interrupted ({stop.args[0]}) after {done} of {len(todo)} "
                           "variants; finished ones are kept: run it again to resume",
                           interrupted=stop.args[0]) from None
    finally:
        if own:
            executor.shutdown(cancel_futures=True)
            shutil.rmtree(temp_folder, ignore_errors=True)   # what killed workers left


class _Stop(BaseException):
    """Raised in the main thread by SIGINT / SIGTERM while a local sweep waits."""


@contextlib.contextmanager
def _signals_stop():
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def stop(signum, _frame):
        raise _Stop(signal.Signals(signum).name)
    previous = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def _terminate(executor):
    """Kill a process pool's workers now (they may be deep in a variant, or half-way through
    sending a result), then close this process's end of the pool's result pipe: a result cut
    short by the kill would leave the pool's manager thread waiting for the rest of it forever,
    and this process hanging at exit (concurrent.futures joins that thread then); with every
    writer closed it reads end-of-file and gives up instead."""
    processes = list((getattr(executor, "_processes", None) or {}).values())
    results = getattr(executor, "_result_queue", None)
    executor.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        with contextlib.suppress(Exception):
            p.kill()
    for p in processes:
        with contextlib.suppress(Exception):
            p.join(timeout=5)
    with contextlib.suppress(Exception):
        results._writer.close()


SCHEDULER_TIMEOUT = 10.0   # s to reach a Dask scheduler


def probe_scheduler(address, timeout=SCHEDULER_TIMEOUT):
    """For tcp:// addresses: something must listen there and greet first, as a Dask scheduler
    does (it writes its handshake on every new connection). dask's Client waits for ever on a
    server that accepts and says nothing, whatever its timeout; this probe does not."""
    import socket
    from urllib.parse import urlsplit
    parts = urlsplit(address if "://" in address else f"tcp://{address}")
    if parts.scheme != "tcp" or parts.port is None:
        return
    try:
        with socket.create_connection((parts.hostname, parts.port), timeout=timeout) as sock:
            sock.settimeout(timeout)
            greeting = sock.recv(1)
    except OSError as exc:
        raise ValueError(f"scheduler {address!r}: no Dask scheduler answered within {timeout:g} s "
                         f"({exc.strerror or type(exc).__name__})") from None
    if not greeting:
        raise ValueError(f"scheduler {address!r}: no Dask scheduler answered within {timeout:g} s "
                         "(the connection was closed)")


def connect_scheduler(address, timeout=SCHEDULER_TIMEOUT):
    """A dask.distributed Client of ``address``, or ValueError naming it within ``timeout``."""
    from dask.distributed import Client
    probe_scheduler(address, timeout)
    try:
        return Client(address, timeout=timeout)
    except Exception as exc:            # OSError, TimeoutError, a protocol error ...
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise ValueError(f"scheduler {address!r}: no Dask scheduler answered within {timeout:g} s "
                         f"({reason[:200]})") from None


def _run_dask(payload, base_set, todo, finish, client, scheduler, time_limit):
    from dask.distributed import as_completed
    own = client is None
    if own:
        client = connect_scheduler(scheduler)
    try:
        data = client.scatter(payload, broadcast=True)
        futures = {client.submit(_task, data, base_set, values, time_limit, pure=False): vid
                   for vid, values in todo}
        for fut in as_completed(futures):
            finish(futures[fut], *fut.result())
    finally:
        with contextlib.suppress(Exception):   # the workers' copies of the archive
            client.run(forget_local_archives)
        if own:
            client.close()


def write_summary(rows, path) -> Path:
    """One row per variant: id, base set, values, status (``retried_after``: the status of the
    earlier run a ``retry_failed`` resume replaced), reason, metrics, wall time."""
    names = sorted({k for r in rows for k in r["values"]})
    header = ["id", "base_set", *names, "status", "retried_after", "reason", *SUMMARY_METRICS,
              "wall_s"]

    def write(f):
        w = csv.writer(f)
        w.writerow(header)
        for r in rows:
            w.writerow([r["id"], r.get("base_set", ""), *[r["values"].get(n, "") for n in names],
                        r["status"], r.get("retried_after", ""),
                        r.get("reason", "").replace("\n", " "),
                        *[r.get(m, "") for m in SUMMARY_METRICS], f"{r.get('wall_s', 0):.3f}"])
    return write_text(path, write)


def create_command_parser(parser):
    """``sweep``: many variants of an SSP, in local processes or on Dask."""
    parser.add_argument("ssp", help="SSP archive whose variants to run (build/system.ssp, "
                                    "build/path_following.ssp)")
    parser.add_argument("--grid", action="append", default=[], metavar="NAME=START:STOP:NUM",
                        help="a grid axis (or NAME=v1,v2,...); axes combine as a Cartesian product")
    parser.add_argument("--file", default=None,
                        help="variants from a CSV (UTF-8; header = names, a cell per column, empty: "
                             "the base set's value) or TOML file ([[variant]] tables)")
    parser.add_argument("--set", dest="base_set", default=None,
                        help="base parameter set of the archive (default: its default set, the "
                             "one SystemStructure.ssd binds)")
    parser.add_argument("--stop", type=float, default=None, help="stop time of every variant [s]")
    parser.add_argument("--step", type=float, default=None, help="communication step [s]")
    parser.add_argument("--out", default="build/sweep",
                        help="output folder; an existing one is resumed, and its summary lists "
                             "every variant in it (default build/sweep)")
    parser.add_argument("--workers", type=int, default=None,
                        help="worker processes (default: the number of cores)")
    parser.add_argument("--scheduler", default=None, help="Dask scheduler address, tcp://HOST:PORT")
    parser.add_argument("--time-limit", type=float, default=VARIANT_TIME_LIMIT, metavar="SECONDS",
                        help="wall-time limit of one variant; past it the variant stops with "
                             f"status timeout (default {VARIANT_TIME_LIMIT:g})")
    parser.add_argument("--max-variants", type=int, default=MAX_VARIANTS, metavar="N",
                        help=f"refuse a sweep of more variants (default {MAX_VARIANTS})")
    parser.add_argument("--retry-failed", action="store_true",
                        help="on resume, run variants recorded as timeout, error or failed again")
    parser.add_argument("--no-progress", action="store_true", help="no progress line on stderr")
    parser.set_defaults(execute=_execute)


def _execute(args):
    variants = grid([parse_grid(g, args.max_variants) for g in args.grid], args.max_variants) \
        if args.grid else []
    if args.file:
        variants += read_variants_file(args.file)
    if not variants:
        raise ValueError("no variants: give --grid NAME=START:STOP:NUM and/or --file")
    for v in variants:
        if args.stop is not None:
            v.setdefault("stop_time", args.stop)
        if args.step is not None:
            v.setdefault("step_size", args.step)
    rows = run_sweep(args.ssp, variants, args.out, base_set=args.base_set, workers=args.workers,
                     scheduler=args.scheduler, progress=not args.no_progress,
                     time_limit=args.time_limit, max_variants=args.max_variants,
                     retry_failed=args.retry_failed)
    bad = sum(r["status"] != "ok" for r in rows)
    kept = sum(r["status"] in RETRIED for r in rows) if not args.retry_failed else 0
    print(f"{len(rows)} variants, {bad} failed; summary: {Path(args.out) / 'summary.csv'}"
          + (f" ({kept} not ok: --retry-failed runs them again)" if kept else ""))
