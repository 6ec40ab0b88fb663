"""Scripted variant runs of ``system.ssp``: grids, files or Python lists of variants, run in
parallel worker processes here or on a Dask cluster, each written as an SSP parameter set.

A **variant** is a mapping ``"component.parameter" -> value`` (any FMU parameter; a plant
parameter without index, e.g. ``plant.c_n``, means every link), plus optionally ``step_size``
and ``stop_time``. A bare parameter name (``alpha``) is accepted when exactly one component has
it. Every variant is applied on top of a base parameter set of the SSP (default ``closed_loop``).

Output folder::

    summary.csv                 one row per variant: id, values, status, reason, metrics, wall time
    variants/<id>.ssv           the variant as an SSP parameter set: the base set merged with
                                the variant, names "component.variable" (bind it at system
                                level to re-run the variant in any SSP tool)
    variants/<id>.csv           all signals (ssp.master CSV, with <id>.meta.json: parameters,
                                package versions, wall time, status, failure reason)

Runs are isolated: a diverging or failing variant is recorded with its reason and the sweep goes
on; an interrupted sweep resumes, skipping variants whose record is already written; every file
is written atomically. Workers get the SSP as bytes, so a Dask cluster needs no shared file
system; its results come back to the caller, which writes the files. The sweep's own local
worker processes write their variants' CSVs themselves (in parallel); the caller writes the
rest.
"""
from __future__ import annotations

import contextlib
import csv
import functools
import hashlib
import itertools
import json
import math
import os
import signal
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from controller_fmu.snake_controller.controller import ControllerSettings
from controller_fmu.snake_controller.heading import wrap_angle
from cosim.master import SimulationError, check_time_limit, simulate
from cosim.results import write_csv
from cosim.system import read_system
from fmu_framework import __version__
from fmu_framework.atomic import write_bytes, write_text
from plant_fmu.snake_plant.model import SnakeParameters
from ssp.package import NS, SSV, value_text

from . import metrics
from .plots import link_count

RUN_KEYS = ("step_size", "stop_time")
PAPER = ControllerSettings()
PLANT = SnakeParameters.DEFAULTS
SUMMARY_METRICS = ("mean_v", "final_heading_error", "cot", "max_abs_u")


# ----------------------------------------------------------------------------- variants
def parse_grid(spec: str):
    """``name=start:stop:num`` (inclusive, num points) or ``name=v1,v2,...`` -> (name, values)."""
    name, sep, rhs = spec.partition("=")
    if not sep or not name.strip() or not rhs.strip():
        raise ValueError(f"grid {spec!r}: expected name=start:stop:num or name=v1,v2,...")
    try:
        if ":" in rhs:
            start, stop, num = rhs.split(":")
            num = int(num)
            if num < 1:
                raise ValueError
            # linspace's points rounded to 12 digits: 0.6, not 0.6000000000000001, in files
            values = [float(f"{v:.12g}") for v in np.linspace(float(start), float(stop), num)]
        else:
            values = [_value(v) for v in rhs.split(",")]
    except ValueError:
        raise ValueError(f"grid {spec!r}: values must be numbers (start:stop:num with num >= 1, "
                         "or a comma-separated list)") from None
    return name.strip(), values


def _value(text):
    text = str(text).strip()
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    return float(text)


def grid(axes) -> list[dict]:
    """Cartesian product of {name: values} (or a list of (name, values)), first name slowest."""
    axes = list(axes.items()) if isinstance(axes, dict) else list(axes)
    names = [n for n, _ in axes]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(f"grid axis {twice[0]!r} is given twice")
    return [dict(zip(names, combo)) for combo in itertools.product(*[v for _, v in axes])]


def read_variants_file(path) -> list[dict]:
    """Variants from a CSV (header = names, one row per variant) or a TOML file
    (``[[variant]]`` tables of name = value)."""
    path = Path(path)
    if path.suffix.lower() == ".toml":
        import tomllib
        data = tomllib.loads(path.read_text())
        rows = data.get("variant")
        if not isinstance(rows, list):
            raise ValueError(f"{path}: expected [[variant]] tables")
        return [dict(r) for r in rows]
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        raise ValueError(f"{path}: empty file (expected a header of parameter names)")
    header = [h.strip() for h in rows[0]]
    variants = []
    for line, row in enumerate(rows[1:], start=2):
        if len(row) > len(header):
            raise ValueError(f"{path}, line {line}: {len(row)} values for {len(header)} columns "
                             f"({', '.join(header)})")
        variant = {}
        for column, (name, text) in enumerate(zip(header, row), start=1):
            if text.strip() == "":
                continue
            try:
                variant[name] = _value(text)
            except ValueError:
                raise ValueError(f"{path}, line {line}, column {column} ({name}): {text.strip()!r} "
                                 "is not a number or true/false") from None
        if variant:
            variants.append(variant)
    return variants


def qualify(values: dict, system) -> dict:
    """Resolve names to ``component.variable`` (expanding index-less plant parameters) and check
    that every name is a parameter of the SSP's FMUs. Raises ValueError naming the bad key."""
    params = _parameters(system)
    out = {}
    for key, value in values.items():
        if key in RUN_KEYS:
            out[key] = float(value)
            continue
        if "." in key:
            comp, var = key.split(".", 1)
            candidates = [(comp, var)] if comp in params else []
        else:
            candidates = [(c, key) for c in params]
        resolved = []
        for comp, var in candidates:
            if var in params[comp]:
                resolved.append([(comp, var)])
            else:
                indexed = [v for v in params[comp] if v.startswith(var + "[")]
                if indexed:
                    resolved.append([(comp, v) for v in indexed])
        if len(resolved) != 1:
            where = "several components have it" if len(resolved) > 1 else "no such parameter"
            raise ValueError(f"variant parameter {key!r}: {where} (components: {', '.join(params)})")
        for comp, var in resolved[0]:
            name = f"{comp}.{var}"
            if name in out:
                raise ValueError(f"variant parameter {key!r} sets {name} again (another name "
                                 "of the same parameter)")
            out[name] = value
    return out


_PARAMS_CACHE: dict = {}


def _parameters(system):
    key = str(system.path)
    if key not in _PARAMS_CACHE:
        import zipfile

        from fmpy import read_model_description
        params = {}
        with zipfile.ZipFile(system.path) as z, tempfile.TemporaryDirectory() as tmp:
            for comp, info in system.components.items():
                p = os.path.join(tmp, f"{comp}.fmu")
                with open(p, "wb") as f:
                    f.write(z.read(info.source))
                md = read_model_description(p)
                params[comp] = {v.name: v.type for v in md.modelVariables if v.causality == "parameter"}
        _PARAMS_CACHE[key] = params
    return _PARAMS_CACHE[key]


def variant_id(base_set: str, values: dict) -> str:
    """Stable id of a variant: the same base set and values give the same id (resume)."""
    blob = json.dumps({"base": base_set, "values": values}, sort_keys=True, default=float)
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
    """A path for the SSP given as a path or as bytes (written once per worker process)."""
    if isinstance(ssp, (bytes, bytearray)):
        digest = hashlib.sha1(ssp).hexdigest()
        path = _SSP_CACHE.get(digest)
        if path is None or not os.path.exists(path):
            fd, path = tempfile.mkstemp(prefix="snake_sweep_", suffix=".ssp")
            with os.fdopen(fd, "wb") as f:
                f.write(ssp)
            _SSP_CACHE[digest] = path
        return path
    return str(ssp)


def summary_metrics(r, xi_ref, mass) -> dict:
    """Mean speed over the last quarter of the run, final heading error (wrapped; empty for an
    open-loop run, ``xi_ref`` None, which has no heading set-point), cost of transport over the
    last half (``mass``: the snake's total mass), largest |u|."""
    t = r["time"]
    quarter = t >= t[0] + 0.75 * (t[-1] - t[0])
    half_from = t[0] + 0.5 * (t[-1] - t[0])
    err = "" if xi_ref is None else float(wrap_angle(r["plant.xi"][-1] - xi_ref))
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
        start = {k: v for k, v in values.items() if k not in RUN_KEYS}
        result = simulate(_local_ssp(ssp), base_set, start_values=start,
                          step_size=values.get("step_size"), stop_time=values.get("stop_time"),
                          time_limit=time_limit)
        value = _effective_values(ssp, base_set, start)
        mass = sum(value(f"plant.m[{i}]", PLANT["m"]) for i in range(1, link_count(result) + 1))
        closed = str(start.get("controller.outer_loop", _base_values(_local_ssp(ssp), base_set).get(
            "controller.outer_loop", "true"))).strip().lower() in ("true", "1", "1.0")
        xi_ref = value("controller.xi_ref", PAPER.xi_ref) if closed else None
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


def _effective_values(ssp, base_set, start):
    """value(name, default): a variant's value of ``component.variable`` (its own, else the
    base set's, else ``default``) as a float."""
    base = _base_values(_local_ssp(ssp), base_set)

    def value(name, default):
        return float(start.get(name, base.get(name, default)))
    return value


@functools.lru_cache(maxsize=16)
def _base_values(path, base_set) -> dict:
    """{"component.variable": value text} of a base set (read once per worker, not per variant)."""
    system = read_system(path)
    return {f"{comp}.{name}": value for comp, info in system.components.items()
            for name, _typ, value in info.parameter_sets.get(base_set, [])}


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


def _worker_init():
    """In each local worker process: die with the sweep process (Linux: the kernel sends
    SIGKILL when the parent exits, however it exits, SIGKILL included)."""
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
    """One-line progress bar with ETA on stderr (nothing when disabled)."""

    def __init__(self, total, enabled=True, stream=None):
        self.total, self.done, self.enabled = total, 0, enabled
        self.stream = stream or sys.stderr
        self.t0 = time.perf_counter()

    def update(self, n=1):
        self.done += n
        if not self.enabled:
            return
        elapsed = time.perf_counter() - self.t0
        rate = self.done / elapsed if elapsed > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else float("inf")
        width = 30
        filled = int(width * self.done / max(self.total, 1))
        eta_text = "--:--" if not math.isfinite(eta) else f"{int(eta // 60):02d}:{int(eta % 60):02d}"
        self.stream.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} "
                          f"{rate * 60:.1f}/min ETA {eta_text}")
        if self.done == self.total:
            self.stream.write("\n")
        self.stream.flush()


def run_sweep(ssp, variants, out_dir, base_set="closed_loop", workers=None, executor=None,
              client=None, scheduler=None, progress=True,
              time_limit: float | None = VARIANT_TIME_LIMIT) -> list[dict]:
    """Run every variant and write the output folder (see the module docstring).

    Execution: ``client`` (a dask.distributed Client) or ``scheduler`` ("tcp://host:port") runs
    on Dask; ``executor`` (any concurrent.futures.Executor) is used as given; otherwise a
    process pool of ``workers`` processes (default: the machine's cores), which exit with the
    sweep process. ``time_limit``: wall seconds a variant's stepping may take (status timeout
    past it; None: no limit). SIGINT (Ctrl-C) or SIGTERM stops a local sweep: the workers are
    terminated, finished variants are kept and SweepStopped is raised. Returns the summary
    rows in the order of ``variants``.
    """
    check_time_limit(time_limit)
    ssp = Path(ssp)
    system = read_system(ssp)
    if base_set not in system.parameter_set_names:
        raise ValueError(f"base parameter set {base_set!r} is not in {str(ssp)!r}; known: "
                         f"{', '.join(system.parameter_set_names)}")
    qualified = [qualify(v, system) for v in variants]
    ids = [variant_id(base_set, v) for v in qualified]
    out = Path(out_dir)
    vdir = out / "variants"
    vdir.mkdir(parents=True, exist_ok=True)
    types = _parameters(system)
    base = {f"{comp}.{name}": (value if typ != "Boolean" else value.strip().lower() == "true")
            for comp, info in system.components.items()
            for name, typ, value in info.parameter_sets.get(base_set, [])}
    records, todo = {}, []
    for vid, values in zip(ids, qualified):
        meta = vdir / f"{vid}.meta.json"
        if meta.exists():                       # finished before: resume
            records[vid] = json.loads(meta.read_text())
            continue
        ssv = vdir / f"{vid}.ssv"
        if not ssv.exists():
            data = variant_ssv(f"variant_{vid}", base, values, types)
            write_bytes(ssv, data)
        if vid not in [t[0] for t in todo]:
            todo.append((vid, values))
    bar = Progress(len(todo), enabled=progress)
    payload = ssp.read_bytes() if (client is not None or scheduler is not None) else str(ssp)

    def finish(vid, record, result):
        if record["status"] == "interrupted":     # not finished: a resumed sweep runs it again
            return
        record["id"] = vid
        if result is not None and len(result):
            write_csv(result, vdir / f"{vid}.csv")
        write_text(vdir / f"{vid}.meta.json", lambda f: json.dump(record, f, indent=1, default=float))
        records[vid] = record
        bar.update()

    if todo and (client is not None or scheduler is not None):
        _run_dask(payload, base_set, todo, finish, client, scheduler, time_limit)
    elif todo:
        _run_local(payload, base_set, todo, finish, executor, workers, time_limit,
                   csv_for=lambda vid: str(vdir / f"{vid}.csv"))
    rows = [records[vid] for vid in ids]
    write_summary(rows, out / "summary.csv")
    return rows


def _run_local(payload, base_set, todo, finish, executor, workers, time_limit, csv_for):
    """``executor`` as given, or a spawned process pool of ``workers`` (default: cores), whose
    workers write each variant's CSV at ``csv_for(id)`` themselves."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed
    own = executor is None
    if own:
        executor = ProcessPoolExecutor(max_workers=workers or os.cpu_count() or 1,
                                       mp_context=multiprocessing.get_context("spawn"),
                                       initializer=_worker_init)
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
        if own:
            client.close()


def write_summary(rows, path) -> Path:
    names = sorted({k for r in rows for k in r["values"]})
    header = ["id", *names, "status", "reason", *SUMMARY_METRICS, "wall_s"]

    def write(f):
        w = csv.writer(f)
        w.writerow(header)
        for r in rows:
            w.writerow([r["id"], *[r["values"].get(n, "") for n in names], r["status"],
                        r.get("reason", "").replace("\n", " "),
                        *[r.get(m, "") for m in SUMMARY_METRICS], f"{r.get('wall_s', 0):.3f}"])
    return write_text(path, write)


def create_command_parser(parser):
    """``sweep``: many variants of an SSP, in local processes or on Dask."""
    parser.add_argument("ssp", help="path of system.ssp")
    parser.add_argument("--grid", action="append", default=[], metavar="NAME=START:STOP:NUM",
                        help="a grid axis (or NAME=v1,v2,...); axes combine as a Cartesian product")
    parser.add_argument("--file", default=None,
                        help="variants from a CSV (header = names) or TOML file")
    parser.add_argument("--set", dest="base_set", default="closed_loop",
                        help="base parameter set (default closed_loop)")
    parser.add_argument("--stop", type=float, default=None, help="stop time of every variant [s]")
    parser.add_argument("--step", type=float, default=None, help="communication step [s]")
    parser.add_argument("--out", default="build/sweep",
                        help="output folder; an existing one is resumed (default build/sweep)")
    parser.add_argument("--workers", type=int, default=None,
                        help="worker processes (default: the number of cores)")
    parser.add_argument("--scheduler", default=None, help="Dask scheduler address, tcp://HOST:PORT")
    parser.add_argument("--time-limit", type=float, default=VARIANT_TIME_LIMIT, metavar="SECONDS",
                        help="wall-time limit of one variant; past it the variant stops with "
                             f"status timeout (default {VARIANT_TIME_LIMIT:g})")
    parser.add_argument("--no-progress", action="store_true", help="no progress line on stderr")
    parser.set_defaults(execute=_execute)


def _execute(args):
    variants = grid([parse_grid(g) for g in args.grid]) if args.grid else []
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
                     time_limit=args.time_limit)
    bad = sum(r["status"] != "ok" for r in rows)
    print(f"{len(rows)} variants, {bad} failed; summary: {Path(args.out) / 'summary.csv'}")
