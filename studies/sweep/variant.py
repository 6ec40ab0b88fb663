"""One variant: run it through the project master and measure it; never raises (the record
says what happened). Also the entry point :func:`_task` of Dask workers and given executors."""
from __future__ import annotations

import atexit
import contextlib
import hashlib
import json
import os
import sys
import tempfile
import time

import numpy as np

from controller_fmu.snake_controller.heading import wrap_angle
from cosim import metrics
from cosim.batch import run_batch
from cosim.master import SimulationError
from cosim.system import RUN_KEYS, cached_system
from fmu_framework import __version__
from fmu_framework.faults import fault_point

from ..parameters import received_references
from .spec import VARIANT_TIME_LIMIT

_SSP_CACHE: dict = {}




SUMMARY_METRICS = ("mean_v", "final_heading_error", "cot", "max_abs_u")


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
    half_from = t[0] + 0.5 * (t[-1] - t[0])
    final_ref = None if xi_ref is None else float(np.asarray(xi_ref).reshape(-1)[-1])
    err = "" if final_ref is None else float(wrap_angle(r["plant.xi"][-1] - final_ref))
    try:
        cot = metrics.cost_of_transport(t, r["plant.power"], r["plant.w_x"], r["plant.w_y"],
                                        mass=mass, t_from=half_from)[0]
    except ZeroDivisionError:
        cot = float("nan")
    u = [r[c] for c in r.dtype.names if c.startswith("controller.u[")]
    return {"mean_v": metrics.mean_over(t, r["plant.v"], since=t[0] + 0.75 * (t[-1] - t[0])),
            "final_heading_error": err,
            "cot": float(cot), "max_abs_u": float(np.max(np.abs(u)))}




def versions() -> dict:
    """The versions a variant's record names: the project, fmpy, pythonfmu, numpy, Python."""
    import fmpy
    import pythonfmu
    return {"snake-cosim": __version__, "fmpy": fmpy.__version__, "pythonfmu": pythonfmu.__version__,
            "numpy": np.__version__, "python": sys.version.split()[0]}


def died_record(values: dict, base_set: str) -> dict:
    """The record of a variant whose worker process died twice while it ran, alone the second
    time (studies.sweep.backends: the sweep goes on): status failed, with the cause."""
    return {"values": values, "base_set": base_set, "status": "failed",
            "reason": "its worker process died twice while it ran, the second time alone (killed by the "
                      "system, e.g. out of memory, or crashed by an FMU)",
            "versions": versions(), "warnings": [], "wall_s": 0.0}


def run_variant(ssp, base_set: str, values: dict,
                time_limit: float | None = VARIANT_TIME_LIMIT) -> tuple[dict, np.ndarray | None]:
    """Run one (qualified) variant; never raises: returns (record, result or None); the
    record's ``warnings`` lists what the run warned of (cosim.notices), each once. Status:
    ok, failed (the run stopped: reason), timeout (past ``time_limit`` wall seconds of stepping;
    the rows computed so far are kept), interrupted (by a signal: not recorded as finished, so
    a resumed sweep runs it again) or error."""
    fault_point("variant", json.dumps(values, sort_keys=True, default=str))
    t0 = time.perf_counter()
    record = {"values": values, "base_set": base_set, "status": "ok", "reason": "", "versions": versions()}
    result = None
    try:
        path = _local_ssp(ssp)
        start = {k: v for k, v in values.items() if k not in RUN_KEYS}
        run = run_batch(path, [start], base_set, None, values.get("stop_time"), values.get("step_size"),
                        time_limit)[0]
        record["warnings"], result = run.warnings, run.result
        if run.exception is not None:
            raise run.exception
        xi_ref = received_references(result, cached_system(path), base_set, start)["xi_ref"]
        record.update(summary_metrics(result, xi_ref, result.meta["mass"]))
    except SimulationError as exc:
        status = "timeout" if exc.timed_out else "interrupted" if exc.interrupted else "failed"
        reason = f"{exc} (limit {time_limit:g} s)" if exc.timed_out else str(exc)
        record.update(status=status, reason=reason)
        result = exc.partial
    except Exception as exc:  # a bad variant must not stop the sweep
        record.update(status="error", reason=f"{type(exc).__name__}: {exc}")
    record.setdefault("warnings", [])
    record["wall_s"] = time.perf_counter() - t0
    return record, result


def _task(ssp, base_set, values, time_limit=VARIANT_TIME_LIMIT):
    """Worker entry point of a Dask cluster or a given executor (module level, so it pickles):
    (record, result), the caller writes the files. The sweep's own pool runs chunks instead
    (:func:`.backends._chunk`), and its workers write their variants themselves."""
    return run_variant(ssp, base_set, values, time_limit)
