"""The project master: runs an SSP 1.0 package of FMI 2.0 co-simulation FMUs with fmpy.

Step order (fixed step h, communication points t_k = t_0 + k h), Gauss-Seidel on the signal flow:

1. The order of the exchanges comes from the graph of the ports (:mod:`cosim.graph`): the
   connections and each FMU's direct feed-through (ModelStructure/Outputs dependencies). An
   input is set after the output that feeds it is read, an output read after the inputs it
   depends on are set: plant -> (phi, phi_dot, xi, v) -> controller -> u -> plant (and through
   the guidance where there is one). So u_k = C(y_k): a sampled-data controller with
   zero-order hold and no extra delay. How the SSD lists components and connections does not
   matter; an algebraic loop over ports is refused, naming its ports.
2. Every connector is recorded at t_k (one row of the result), after all transfers.
3. Every component steps from t_k to t_k + h (fmi2DoStep).

With ``algorithm="jacobi"`` all outputs are read first and then all inputs set, as libcosim's and
ecos's fixed-step masters do: the feedback then sees the plant one step late. In both orders the
exchange at t_0 goes along the signal flow (as libcosim and ecos initialise).

Parameters: the chosen parameter set (the ssv ParameterSet name; default: the first binding of
each component, as libcosim does) is applied before initialisation, then ``start_values``
("component.variable" -> value) on top.

The pieces, each small: :func:`resolve_run` (arguments -> a checked run), :func:`load_instances`
and :func:`initialise` (FMUs), :func:`plan_exchange` (order and buffers, built once),
:func:`exchange` (one communication point), :func:`step_loop` (the loop), :class:`LoadedSystem`
(the FMUs of an archive, loaded once and reset between runs) and :func:`simulate`.
"""
from __future__ import annotations

import atexit
import contextlib
import math
import os
import shutil
import signal
import tempfile
import threading
import time
import zipfile
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fmu_framework.runtime import block_indices

from .graph import exchange_stages, port_graph
from .instance import FmuInstance, SimulationError, claim_logger_proxy
from .results import SimulationResult, described, structured
from .stepper import CHUNK as STEP_CHUNK
from .stepper import native_loop
from .system import SystemInfo, archive_key, as_system

__all__ = ["ALGORITHMS", "LoadedSystem", "SimulationError", "release_loaded", "simulate"]

ALGORITHMS = ("gauss-seidel", "jacobi")
#: largest result the master keeps in memory (rows x columns x 8 bytes)
MAX_RESULT_BYTES = 4 * 2 ** 30
MAX_STEPS = 10 ** 8


@dataclass
class Run:
    """A checked request: the system, the parameter set, overrides and the time grid."""
    system: SystemInfo
    parameter_set: str | None
    overrides: dict          # component -> {variable: value}
    start: float
    stop: float
    step: float
    times: np.ndarray
    algorithm: str


@dataclass
class Plan:
    """What one communication point does, built once: the components (in the order of their
    first exchange; they step in it), the recorded columns, and the stages in exchange order,
    ("get", (instance, value references, ctypes buffer, its numpy view, result columns)) or
    ("set", (... the same, source columns))."""
    order: list
    columns: list
    stages: list = field(default_factory=list)


def check_experiment(start: float, stop: float, step: float) -> None:
    """ValueError naming the argument unless start < stop, 0 < step <= stop - start."""
    for name, value in (("start_time", start), ("stop_time", stop), ("step_size", step)):
        if not (isinstance(value, (int, float)) and math.isfinite(value)):
            raise ValueError(f"{name}={value!r} is invalid: it must be a finite number")
    if stop <= start:
        raise ValueError(f"stop_time={stop!r} is invalid: it must be > start_time={start!r}")
    if step <= 0:
        raise ValueError(f"step_size={step!r} is invalid: it must be > 0")
    if step > stop - start:
        raise ValueError(f"step_size={step!r} is invalid: it must be <= stop_time - start_time "
                         f"= {stop - start!r}")


def resolve_run(ssp_path: SystemInfo | str | os.PathLike, parameter_set: str | None,
                start_values: dict | None, step_size: float | None, start_time: float | None,
                stop_time: float | None, algorithm: str) -> Run:
    """Read the system and check every argument against it (ValueError naming the bad one)."""
    if algorithm not in ALGORITHMS:
        raise ValueError(f"algorithm={algorithm!r} is unknown; use one of {', '.join(ALGORITHMS)}")
    system = as_system(ssp_path)
    exp = system.experiment
    start = exp.start_time if start_time is None else start_time
    stop = exp.stop_time if stop_time is None else stop_time
    h = exp.step_size if step_size is None else step_size
    check_experiment(start, stop, h)
    if parameter_set is None:
        parameter_set = system.parameter_set_names[0] if system.parameter_set_names else None
    elif parameter_set not in system.parameter_set_names:
        raise ValueError(f"parameter set {parameter_set!r} is not in {str(system.path)!r}; "
                         f"known: {', '.join(system.parameter_set_names) or 'none'}")
    overrides: dict[str, dict] = {}
    fed = {(ee, ec): (se, sc) for (se, sc, ee, ec) in system.connections}
    for key, value in (start_values or {}).items():
        comp, _, var = key.partition(".")
        if comp not in system.components or not var:
            raise ValueError(f"start value {key!r}: expected 'component.variable' with component "
                             f"one of {', '.join(system.components)}")
        if (comp, var) in fed:
            raise ValueError(f"start value {key}={value!r}: {key} is an input connected to "
                             f"{'.'.join(fed[comp, var])}, which sets it at every step")
        overrides.setdefault(comp, {})[var] = value
    steps = (stop - start) / h
    if not steps <= MAX_STEPS:
        raise ValueError(f"step_size={h!r} is invalid: {stop - start!r} s would take {steps:.3g} "
                         f"steps, at most {MAX_STEPS:.0e}")
    n_steps = max(1, math.ceil(steps - 1e-9))
    # from the arithmetic, before anything is allocated: every connector is at most one column
    _check_result_size(n_steps + 1, 1 + sum(len(c.connectors) for c in system.components.values()), h)
    times = start + h * np.arange(n_steps + 1)
    times[-1] = stop
    return Run(system, parameter_set, overrides, start, stop, h, times, algorithm)


def ascii_temp_dir() -> str:
    """Where FMUs are unpacked: the temporary folder if its path is ASCII, else /tmp.

    pythonfmu 0.7.0's C++ wrapper crashes the host (segfault in fmi2Instantiate) when the FMU's
    resources path holds a non-ASCII character (e.g. TMPDIR=/tmp/tmpü); other hosts must
    unpack pythonfmu FMUs under an ASCII path too (docs/limits.md)."""
    for folder in (tempfile.gettempdir(), "/tmp"):
        if folder.isascii() and os.path.isdir(folder) and os.access(folder, os.W_OK):
            return folder
    raise ValueError(f"no ASCII temporary folder: TMPDIR={tempfile.gettempdir()!r} has non-ASCII "
                     "characters, which pythonfmu FMUs cannot be unpacked under; set TMPDIR to an "
                     "ASCII folder")


def load_instances(system: SystemInfo, workdir: str, instances: dict) -> dict:
    """Extract and instantiate every component into ``instances`` (so that the caller can
    close what was loaded if a later one fails); check the connectors against the FMUs."""
    with zipfile.ZipFile(system.path) as z:
        for comp, info in system.components.items():
            fmu_file = os.path.join(workdir, f"{comp}.fmu")
            with open(fmu_file, "wb") as f:
                f.write(z.read(info.source))
            try:
                instances[comp] = FmuInstance(comp, fmu_file, workdir)
            except Exception as exc:
                raise ValueError(f"component {comp!r}: cannot load its FMU {info.source!r}: "
                                 f"{exc}") from None
    connected_inputs = {(ee, ec) for (_, _, ee, ec) in system.connections}
    for comp, info in system.components.items():
        for name, kind in info.connectors:
            var = instances[comp].variables.get(name)
            if var is None or var.causality != kind:
                raise ValueError(f"connector {comp}.{name} ({kind}) has no matching "
                                 f"{kind} in {instances[comp].md.modelName}")
            if kind == "input" and (comp, name) not in connected_inputs:
                raise ValueError(f"input connector {comp}.{name} is not connected")
    return instances


def _depends_on(instances: dict):
    """depends_on(component, output): the inputs an output depends on (None: all of them, as FMI
    2.0 reads an output without a ``dependencies`` attribute)."""
    def depends_on(comp, name):
        unknown = next((u for u in instances[comp].md.outputs if u.variable.name == name), None)
        if unknown is None or unknown.dependencies is None:
            return None
        return [v.name for v in unknown.dependencies]
    return depends_on


def exchange_order(system: SystemInfo, instances: dict, algorithm: str = "gauss-seidel") -> list:
    """[("get" | "set", component, [connectors])] for one communication point: Gauss-Seidel in
    topological order of the port graph (:func:`cosim.graph.exchange_stages`; AlgebraicLoop, a
    ValueError, names a loop), Jacobi all gets, then all sets, then the outputs that depend on
    those inputs and feed nothing (read again, e.g. the plant's power)."""
    real = lambda comp, kind: [n for n, k in system.components[comp].connectors
                               if k == kind and instances[comp].variables[n].type == "Real"]
    comps = sorted(system.components)
    connected = {(ee, ec) for (_, _, ee, ec) in system.connections}
    outputs = {c: real(c, "output") for c in comps}
    inputs = {c: [n for n in real(c, "input") if (c, n) in connected] for c in comps}
    graph = port_graph(system.connections, outputs, inputs, _depends_on(instances))
    if algorithm == "gauss-seidel":
        feeding = {(se, sc) for (se, sc, _, _) in system.connections}
        return exchange_stages(graph, lambda p: p[1] in inputs[p[0]], lambda p: p in feeding,
                               key=lambda p: instances[p[0]].variables[p[1]].valueReference)
    by_vr = lambda c, names: sorted(names, key=lambda n: instances[c].variables[n].valueReference)
    outputs = {c: by_vr(c, names) for c, names in outputs.items()}
    inputs = {c: by_vr(c, names) for c, names in inputs.items()}
    stages = [("get", c, outputs[c]) for c in comps if outputs[c]]
    stages += [("set", c, inputs[c]) for c in comps if inputs[c]]
    fed = {port for port in graph if port[1] in inputs[port[0]]}
    for c in comps:
        again = [n for n in outputs[c] if not graph[c, n]
                 and any((c, n) in graph[i] for i in fed if i[0] == c)]
        if again:
            stages.append(("get", c, again))
    return stages


def initialise(run: Run, instances: dict, order: list) -> None:
    """Set up, apply the parameter set and the overrides, leave initialisation mode."""
    for comp in order:
        inst = instances[comp]
        inst.call("fmi2SetupExperiment", inst.fmu.setupExperiment, None, run.start, run.stop)
        inst.call("fmi2EnterInitializationMode", inst.fmu.enterInitializationMode)
        for name, _type, value in run.system.components[comp].parameter_sets.get(run.parameter_set, []):
            inst.set_value(name, value, check_bounds=True)
        for name, value in run.overrides.get(comp, {}).items():
            inst.set_value(name, value, check_bounds=True)
        inst.call("fmi2ExitInitializationMode", inst.fmu.exitInitializationMode)


def _columns(cols):
    """Row positions of a block: a slice where they run consecutively (a copy into a view, not a
    scatter), else an index array."""
    return block_indices(cols, 0, max(cols) + 1)


def _block(inst, names, cols):
    vrs, buf = inst.reals(names)
    return inst, vrs, buf, np.ctypeslib.as_array(buf), _columns(cols)


def plan_exchange(system: SystemInfo, instances: dict, algorithm: str) -> Plan:
    """Columns (every Real connector) and the blocks of each stage of :func:`exchange_order`."""
    stages = exchange_order(system, instances, algorithm)
    plan = Plan(list(dict.fromkeys(comp for _, comp, _ in stages)), [])
    plan.order += [c for c in system.components if c not in plan.order]
    col = {}
    for comp, info in system.components.items():
        for name, _kind in info.connectors:
            if instances[comp].variables[name].type == "Real":
                col[comp, name] = 1 + len(plan.columns)
                plan.columns.append(f"{comp}.{name}")
    source = {(ee, ec): (se, sc) for (se, sc, ee, ec) in system.connections}
    for kind, comp, names in stages:
        block = _block(instances[comp], names, [col[comp, n] for n in names])
        if kind == "set":
            block = (*block, _columns([col[source[comp, n]] for n in names]))
        plan.stages.append((kind, block))
    return plan


def _read(entry, row):
    inst, vrs, buf, view, cols = entry
    inst.check_status(inst.get_real_raw(inst.fmu.component, vrs, len(vrs), buf),
                      "fmi2GetReal", row[0])
    row[cols] = view


def _deliver(entry, row, t):
    inst, vrs, buf, view, cols, source_cols = entry
    view[:] = row[source_cols]
    row[cols] = view
    inst.check_status(inst.set_real_raw(inst.fmu.component, vrs, len(vrs), buf),
                      "setting inputs", t)


def exchange(plan: Plan, row: np.ndarray, t: float) -> None:
    """One communication point into ``row``: the plan's stages in order (Gauss-Seidel along
    the port graph, or Jacobi: every output read, then every input set)."""
    row[0] = t
    for kind, entry in plan.stages:
        if kind == "set":
            _deliver(entry, row, t)
        else:
            _read(entry, row)


@contextlib.contextmanager
def interruptible() -> Iterator[list]:
    """While a run steps (in the main thread): SIGINT (Ctrl-C) and SIGTERM only set a flag that
    the loop checks between steps, so no KeyboardInterrupt is raised inside an FMU's Python
    callback (pythonfmu would turn it into fmi2Fatal). Yields a list: [signal name or None]."""
    flag: list[str | None] = [None]
    if threading.current_thread() is not threading.main_thread():
        yield flag
        return

    def request(signum, _frame):
        flag[0] = signal.Signals(signum).name
    previous = {s: signal.signal(s, request) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield flag
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def step_loop(plan: Plan, fmus: list, times: np.ndarray, data: np.ndarray, spent: dict,
              initial: Plan | None = None, stop: list | None = None,
              deadline: float | None = None) -> int:
    """Exchange at t_0 (with ``initial``, default ``plan``), then step every FMU and exchange at
    each t_k; ``spent`` collects the wall seconds per FMU doStep and for the exchanges. Returns
    the last row written. A failure raises SimulationError with ``partial`` = the rows computed
    so far; so do a signal (``stop``) and passing ``deadline`` (a time.perf_counter value)."""
    clock = time.perf_counter
    deadline = math.inf if deadline is None else deadline
    k = 0
    try:
        exchange(initial or plan, data[0], times[0])
        native = native_loop(plan, fmus, times, data, _check_finite)
        if native is not None:             # the same loop in C (cosim.stepper)
            try:
                return _native_steps(native, times, spent, stop, deadline)
            except _Failed as failed:
                k = failed.step
                raise failed.error from None
        for k in range(len(times) - 1):
            t, dt = times[k], times[k + 1] - times[k]
            for inst in fmus:
                t0 = clock()
                inst.check_status(inst.do_step_raw(inst.fmu.component, t, dt, 1), "fmi2DoStep", t)
                spent[inst.name] += clock() - t0
            t0 = clock()
            exchange(plan, data[k + 1], times[k + 1])
            spent["exchange"] += clock() - t0
            _check_finite(plan, data[k + 1], times[k + 1])
            if stop and stop[0]:
                k += 1
                raise SimulationError(f"interrupted ({stop[0]}) at t={times[k]:.6g}", None,
                                      times[k], interrupted=stop[0])
            if t0 > deadline:
                k += 1
                raise SimulationError(f"wall-time limit reached at t={times[k]:.6g}", None,
                                      times[k], timed_out=True)
    except SimulationError as exc:
        exc.partial = structured(data[:k + 1], plan.columns)
        raise
    return k + 1


class _Failed(Exception):
    """A SimulationError at step ``step`` of the C loop (for the rows it keeps)."""

    def __init__(self, error: SimulationError, step: int):
        super().__init__(str(error))
        self.error, self.step = error, step


def _native_steps(native, times: np.ndarray, spent: dict, stop: list | None, deadline: float) -> int:
    """step_loop's steps by the C loop, CHUNK at a time, the signals and the deadline checked
    between chunks; a failure is raised as the Python loop raises it."""
    n = len(times) - 1
    try:
        for k0 in range(0, n, STEP_CHUNK):
            k1 = min(k0 + STEP_CHUNK, n)
            failed = native.steps(k0, k1)
            if failed is not None:
                try:
                    native.raise_failure(failed)
                except SimulationError as exc:
                    raise _Failed(exc, failed) from None
            try:
                native.check_logged(times[k1])
            except SimulationError as exc:
                raise _Failed(exc, k1) from None
            if stop and stop[0]:
                raise _Failed(SimulationError(f"interrupted ({stop[0]}) at t={times[k1]:.6g}", None,
                                              times[k1], interrupted=stop[0]), k1)
            if time.perf_counter() > deadline:
                raise _Failed(SimulationError(f"wall-time limit reached at t={times[k1]:.6g}", None,
                                              times[k1], timed_out=True), k1)
    finally:
        for key, seconds in native.spent().items():
            spent[key] += seconds
    return n


def _check_result_size(rows, columns, step):
    size = rows * columns * 8
    if size > MAX_RESULT_BYTES:
        raise ValueError(f"the result would take {size / 2 ** 30:.1f} GiB ({rows} rows of {columns} "
                         f"columns at step_size={step!r}); at most {MAX_RESULT_BYTES / 2 ** 30:.0f} "
                         "GiB: shorten the run or lengthen the step")


def check_time_limit(time_limit: float | None) -> None:
    """ValueError naming ``time_limit`` unless it is None or a finite number of seconds > 0."""
    if time_limit is not None and not (isinstance(time_limit, (int, float))
                                       and math.isfinite(time_limit) and time_limit > 0):
        raise ValueError(f"time_limit={time_limit!r} is invalid: it must be a finite number of "
                         "seconds > 0")


def check_output_path(output: str | os.PathLike, what: str = "output") -> None:
    """ValueError naming ``output`` (as ``what``) unless a file can be written there (checked
    before a run)."""
    path = Path(output)
    if path.is_dir():
        raise ValueError(f"{what} {str(path)!r} is a directory, not a file")
    folder = path.parent if str(path.parent) else Path(".")
    existing = next((p for p in (folder, *folder.parents) if p.exists()), Path("."))
    if not existing.is_dir() or not os.access(existing, os.W_OK):
        raise ValueError(f"{what} {str(path)!r} cannot be written: {str(existing)!r} is not a "
                         "writable folder")


def check_output_paths(outputs: dict, inputs: Iterable = ()) -> None:
    """ValueError unless every output ({what: path}, None for none) can be written, no two
    outputs are the same file, and none is one of ``inputs`` (an output written over the
    archive it was computed from loses the archive)."""
    seen: dict[str, tuple[str, object]] = {}
    for what, path in outputs.items():
        if path is None:
            continue
        check_output_path(path, what)
        real = os.path.realpath(path)
        for src in inputs:
            if real == os.path.realpath(src):
                raise ValueError(f"{what} {str(path)!r} would overwrite the input {str(src)!r}")
        if real in seen:
            raise ValueError(f"{what} {str(path)!r} is the same file as {seen[real][0]} "
                             f"{str(seen[real][1])!r}: give them different names")
        seen[real] = (what, path)


def csv_outputs(output: str | os.PathLike | None) -> dict:
    """What a CSV result at ``output`` writes: the CSV and its ``.meta.json`` side-car."""
    if output is None:
        return {}
    return {"output": output, "its metadata": Path(output).with_suffix(".meta.json")}


def _check_finite(plan, row, t):
    if not np.isfinite(row).all():
        bad = [plan.columns[j - 1] for j in np.flatnonzero(~np.isfinite(row)) if j > 0]
        raise SimulationError(f"non-finite output(s) at t={t:.6g}: {', '.join(bad[:5])}",
                              bad[0].split(".")[0], t)


class LoadedSystem:
    """The FMUs of one SSP archive, extracted and instantiated once, run again and again.

    The first run instantiates the components; each later run resets them (fmi2Reset, which
    rebuilds pythonfmu's Python slave from its class without reading the slave script again)
    and initialises them anew, so it computes exactly what fresh instances compute
    (tests/cosim/test_reuse.py compares the CSV bytes) without the extraction and
    instantiation, and without pythonfmu's memory growth per fmi2Instantiate. A run that fails
    frees the instances; the next run instantiates again."""

    def __init__(self, system: SystemInfo):
        self.system = system
        self.workdir: str | None = None
        self.instances: dict = {}
        self.order: list = []
        self.runs = 0

    def _ready(self):
        if self.instances:
            claim_logger_proxy()
            for inst in self.instances.values():
                inst.call("fmi2Reset", inst.fmu.reset)
                inst.messages.clear()
            return
        self.workdir = workdir = tempfile.mkdtemp(prefix="snake_master_", dir=ascii_temp_dir())
        try:
            load_instances(self.system, workdir, self.instances)
        except BaseException:
            self.close()
            raise
        self.order = plan_exchange(self.system, self.instances, "gauss-seidel").order

    def run(self, run: Run, timings: dict | None = None, time_limit: float | None = None) -> np.ndarray:
        """Run ``run`` (whose system is this one) and return the structured result; stop with
        SimulationError (``timed_out``) after ``time_limit`` wall seconds of stepping."""
        try:
            self._ready()
            order, instances = self.order, self.instances
            initialise(run, instances, order)
            plan = plan_exchange(run.system, instances, run.algorithm)
            # at t_0 values go along the signal flow in either order (libcosim and ecos also
            # initialise chains of direct feedthrough, e.g. guidance -> controller, so)
            initial = plan_exchange(run.system, instances, "gauss-seidel")
            _check_result_size(len(run.times), 1 + len(plan.columns), run.step)
            data = np.full((len(run.times), 1 + len(plan.columns)), np.nan)
            fmus = [instances[c] for c in order]
            spent = {inst.name: 0.0 for inst in fmus} | {"exchange": 0.0}
            deadline = None if time_limit is None else time.perf_counter() + time_limit
            t0 = time.perf_counter()
            with interruptible() as stop:
                step_loop(plan, fmus, run.times, data, spent, initial, stop, deadline)
            spent["loop"] = time.perf_counter() - t0
        except BaseException:
            self.close()
            raise
        self.runs += 1
        if timings is not None:
            timings.update(spent, steps=len(run.times) - 1)
        return structured(data, plan.columns)

    def close(self) -> None:
        """Free the instances and remove the extracted FMUs."""
        for inst in self.instances.values():
            inst.close()
        self.instances = {}
        if self.workdir is not None:
            shutil.rmtree(self.workdir, ignore_errors=True)
            self.workdir = None


#: loaded systems kept between calls of simulate(), per archive (most recently used last)
KEEP_LOADED = 4
_idle: dict = {}
_idle_lock = threading.Lock()


def _take_loaded(system: SystemInfo) -> LoadedSystem:
    with _idle_lock:
        loaded = _idle.pop(archive_key(system.path), None)
    return loaded if loaded is not None else LoadedSystem(system)


def _keep_loaded(loaded: LoadedSystem):
    if not loaded.instances:
        return
    with _idle_lock:
        key = archive_key(loaded.system.path)
        old = _idle.pop(key, None)
        _idle[key] = loaded
        evicted = [old] if old is not None else []
        while len(_idle) > KEEP_LOADED:
            evicted.append(_idle.pop(next(iter(_idle))))
    for other in evicted:
        other.close()


def release_loaded() -> None:
    """Free every loaded system simulate() keeps (also done at interpreter exit)."""
    with _idle_lock:
        loaded = list(_idle.values())
        _idle.clear()
    for item in loaded:
        item.close()


atexit.register(release_loaded)


def simulate(ssp_path: SystemInfo | str | os.PathLike, parameter_set: str | None = None,
             start_values: dict | None = None,
             step_size: float | None = None, start_time: float | None = None,
             stop_time: float | None = None, output: str | os.PathLike | None = None,
             algorithm: str = "gauss-seidel", timings: dict | None = None,
             reuse: bool = True, time_limit: float | None = None) -> SimulationResult:
    """Run the system (``ssp_path``: an archive's path or its :class:`SystemInfo`) and return a
    structured array: ``time`` and every connector as ``component.variable``, one row per
    communication point (t_0 ... t_end).

    ``parameter_set``: name of the ssv ParameterSet to apply (default: the first bound one);
    ``start_values``: {"component.variable": value} applied after it; ``step_size``,
    ``start_time``, ``stop_time`` override the SSD's. ``algorithm``: "gauss-seidel" (default,
    see the module docstring) or "jacobi". ``timings``: a dict filled with the wall seconds
    spent in each component's doStep, in the exchanges (``exchange``) and in the whole step
    loop (``loop``: those and the master's checks per step), and ``steps``.
    ``output``: also write CSV (atomically) with a ``.meta.json`` side-car holding units and
    the run settings. ``reuse``: keep the loaded FMUs for the next call on the same archive
    (:class:`LoadedSystem`: same results, less set-up; :func:`release_loaded` frees them);
    False frees them after the run. ``time_limit``: wall seconds the stepping may take; past
    it the run stops with SimulationError (``timed_out``, ``partial``). Raises ValueError (bad arguments or archive) or
    SimulationError (an FMU refused a value or a step; ``.partial`` holds the rows computed so
    far).
    """
    run = resolve_run(ssp_path, parameter_set, start_values, step_size, start_time, stop_time,
                      algorithm)
    check_output_paths(csv_outputs(output), inputs=[run.system.path])
    loaded = _take_loaded(run.system)
    check_time_limit(time_limit)
    rows = loaded.run(run, timings, time_limit)
    if reuse:
        _keep_loaded(loaded)
    else:
        loaded.close()
    result = described(rows, _meta(run, start_values, loaded.order))
    if output is not None:
        result.to_csv(output)
    return result


def _meta(run: Run, start_values, order) -> dict:
    """What a run was: archive, set, start values, times, step order, units, and the snake's
    link half lengths and mass (from the set and the start values)."""
    meta = {"ssp": str(run.system.path), "parameter_set": run.parameter_set,
            "start_values": dict(start_values or {}), "start_time": run.start,
            "stop_time": run.stop, "step_size": run.step, "order": order,
            "algorithm": run.algorithm,
            "units": {"time": "s", **run.system.units()}}
    if "plant" in run.system.components and run.system.n_links >= 2:
        from .metrics import snake_parameters
        with contextlib.suppress(ValueError):      # ModelInputError too: the FMU said why
            params = snake_parameters(run.system, run.parameter_set, run_values(run))
            meta.update(link_half_lengths=params.l.tolist(), mass=float(params.m.sum()))
    return meta


def run_values(run: Run) -> dict:
    """The run's start values as {"component.variable": value}."""
    return {f"{comp}.{name}": value for comp, values in run.overrides.items()
            for name, value in values.items()}
