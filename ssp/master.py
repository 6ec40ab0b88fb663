"""Co-simulation master: runs an SSP 1.0 package of FMI 2.0 co-simulation FMUs with fmpy.

Reading: ``fmpy.ssp.ssd.read_ssd`` (schema-validated) for components, connectors, connections and
parameter bindings; the SSD's DefaultExperiment and the OSP ``FixedStepAlgorithm`` step size are
read here (fmpy's reader skips them). Stepping: ``fmpy.fmi2.FMU2Slave``.

Step order (fixed step h, communication points t_k = t_0 + k h), Gauss-Seidel on the signal flow:

1. Components are ordered so that those whose connected outputs do not depend on their inputs
   (ModelStructure/Outputs dependencies: the plant) come before those with direct feedthrough
   (the controller).
2. At t_k, in that order, each component's outputs are read and passed along its connections:
   plant -> (phi, phi_dot, xi, v) -> controller -> u -> plant. So u_k = C(y_k): a sampled-data
   controller with zero-order hold and no extra delay.
3. Every connector is recorded at t_k (one row of the result), after all transfers.
4. Every component steps from t_k to t_k + h (fmi2DoStep), in the same order.

Parameters: the chosen parameter set (the ssv ParameterSet name; default: the first binding of
each component, as libcosim does) is applied before initialisation, then ``start_values``
("component.variable" -> value) on top.
"""
from __future__ import annotations

import contextlib
import ctypes
import itertools
import json
import math
import os
import shutil
import tempfile
import time
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Real, fmi2ValueReference)
from fmpy.fmi1 import FMICallException
from fmpy.ssp.ssd import read_ssd
from lxml import etree

from .atomic import write_text
from .package import NS

_libc = ctypes.CDLL(None)
_calloc = _libc.calloc
_calloc.restype = ctypes.c_void_p
_calloc.argtypes = [ctypes.c_size_t, ctypes.c_size_t]
_free = _libc.free
_free.argtypes = [ctypes.c_void_p]

ALGORITHMS = ("gauss-seidel", "jacobi")
STATUS_NAMES = {0: "ok", 1: "warning", 2: "discard", 3: "error", 4: "fatal", 5: "pending"}

_instance_keys = itertools.count(1)
_live_instances: dict = {}


def _dispatch_log(env, _instance_name, status, _category, message):
    inst = _live_instances.get(env)
    text = message.decode("utf-8", "replace") if message else ""
    if inst is not None:
        inst.receive_log(status, text)


_LOGGER = fmi2CallbackLoggerTYPE(_dispatch_log)
_ALLOCATE = fmi2CallbackAllocateMemoryTYPE(_calloc)
_FREE = fmi2CallbackFreeMemoryTYPE(_free)
try:
    from fmpy.logging import addLoggerProxy as _add_logger_proxy
except Exception:  # pragma: no cover - fmpy without its native logging proxy
    _add_logger_proxy = None


class SimulationError(RuntimeError):
    """A run failed. ``component``, ``time`` and ``partial`` (the rows computed so far) say
    where and keep what was computed."""

    def __init__(self, message, component=None, time=None, partial=None):
        super().__init__(message)
        self.component, self.time, self.partial = component, time, partial


@dataclass
class Experiment:
    start_time: float
    stop_time: float
    step_size: float


@dataclass
class ComponentInfo:
    name: str
    source: str
    connectors: list  # [(name, kind)]
    parameter_sets: dict  # set name -> [(variable, type, value-as-text)]


@dataclass
class SystemInfo:
    path: Path
    components: dict
    connections: list  # [(start element, start connector, end element, end connector)]
    experiment: Experiment
    parameter_set_names: list = field(default_factory=list)


def read_system(path) -> SystemInfo:
    """Read and validate an SSP archive: what :func:`simulate` needs to run it."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"SSP file {str(path)!r} does not exist")
    if not zipfile.is_zipfile(path):
        raise ValueError(f"{str(path)!r} is not an SSP archive (not a zip file)")
    try:
        ssd = read_ssd(str(path))
    except KeyError:
        raise ValueError(f"{str(path)!r} has no SystemStructure.ssd at its root") from None
    except Exception as exc:
        raise ValueError(f"{str(path)!r}: {_which_file_is_invalid(path, exc)}") from None
    with zipfile.ZipFile(path) as z:
        names = set(z.namelist())
        root = etree.fromstring(z.read("SystemStructure.ssd"))
    components, set_names = {}, []
    for element in ssd.system.elements:
        if element.source not in names:
            raise ValueError(f"component {element.name!r}: its FMU {element.source!r} is "
                             f"missing from {str(path)!r}")
        sets = {}
        for binding in element.parameterBindings:
            for ps in binding.parameterValues:
                sets[ps.name] = [(p.name, p.type, p.value) for p in ps.parameters]
                if ps.name not in set_names:
                    set_names.append(ps.name)
        components[element.name] = ComponentInfo(
            element.name, element.source, [(c.name, c.kind) for c in element.connectors], sets)
    connections = []
    for c in ssd.system.connections:
        for elem, conn, kind in ((c.startElement, c.startConnector, "output"),
                                 (c.endElement, c.endConnector, "input")):
            if elem not in components:
                raise ValueError(f"connection {c.startElement}.{c.startConnector} -> "
                                 f"{c.endElement}.{c.endConnector}: no component {elem!r}")
            if (conn, kind) not in components[elem].connectors:
                raise ValueError(f"connection {c.startElement}.{c.startConnector} -> "
                                 f"{c.endElement}.{c.endConnector}: {elem!r} declares no "
                                 f"{kind} connector {conn!r}")
        connections.append((c.startElement, c.startConnector, c.endElement, c.endConnector))
    exp = root.find("ssd:DefaultExperiment", NS)
    start = float(exp.get("startTime", 0.0)) if exp is not None else 0.0
    stop = float(exp.get("stopTime", start + 1.0)) if exp is not None else start + 1.0
    step_el = root.find(".//osp:FixedStepAlgorithm", NS)
    step = float(step_el.get("baseStepSize")) if step_el is not None else (stop - start) / 100
    return SystemInfo(path, components, connections, Experiment(start, stop, step), set_names)


def _which_file_is_invalid(path, exc) -> str:
    """fmpy reports every schema failure as one of SystemStructure.ssd; name the real file."""
    from fmpy.ssp.ssd import read_ssv, validate_tree
    detail = " ".join(line.strip() for line in str(exc).splitlines()[1:]) or str(exc)
    with zipfile.ZipFile(path) as z:
        try:
            validate_tree(etree.fromstring(z.read("SystemStructure.ssd")),
                          "SystemStructureDescription.xsd")
        except Exception as ssd_exc:
            lines = str(ssd_exc).splitlines()
            return "SystemStructure.ssd is not valid SSP 1.0: " + " ".join(l.strip() for l in lines[1:])
        for name in z.namelist():
            if name.endswith(".ssv"):
                try:
                    read_ssv(str(path), resource=name)
                except Exception:
                    return f"{name} is not a valid SSP parameter set: {detail}"
    return detail


class FmuInstance:
    """One FMU instance with its value references, pre-built ctypes buffers and a logger
    that keeps the error messages the FMU sends."""

    def __init__(self, name, fmu_path, workdir):
        self.name = name
        self.md = read_model_description(str(fmu_path))
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.unzipdir = extract(str(fmu_path), unzipdir=os.path.join(workdir, name))
        self.messages = []
        self._errors = []
        # fmpy's native logger proxy keeps ONE Python logger per process, so every instance
        # shares _dispatch_log and is told apart by its componentEnvironment value.
        self._key = next(_instance_keys)
        _live_instances[self._key] = self
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = _LOGGER
        self.callbacks.allocateMemory = _ALLOCATE
        self.callbacks.freeMemory = _FREE
        self.callbacks.componentEnvironment = self._key
        if _add_logger_proxy is not None:
            _add_logger_proxy(ctypes.byref(self.callbacks))
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=True)
        self.alive = True
        # the raw ctypes functions (argtypes set by fmpy) for the stepping loop: fmpy's checked
        # wrappers cost ~3 us a call; the loop checks the returned status itself
        functions = self.fmu._functions
        self.get_real_raw = functions["fmi2GetReal"]
        self.set_real_raw = functions["fmi2SetReal"]
        self.do_step_raw = functions["fmi2DoStep"]

    def check_status(self, status, what, time=None):
        """Raise SimulationError for a status above fmi2Warning, or for error messages the FMU
        logged during a call that returned ok (pythonfmu setters cannot return fmi2Error)."""
        if status <= 1 and not self._errors:
            return
        errors, self._errors = self._errors, []
        at = "" if time is None else f" at t={time:.6g}"
        if status > 1:
            detail = "; ".join(errors) or "no message"
            message = f"{self.name}{at}: {what} failed ({STATUS_NAMES.get(status, status)}): {detail}"
        else:
            message = f"{self.name}{at}: {what}: " + "; ".join(errors)
        raise SimulationError(message, self.name, time)

    def receive_log(self, status, text):
        self.messages.append((status, text))
        if status >= 3:
            self._errors.append(text)

    def call(self, what, fn, *args, time=None):
        """Call one of fmpy's checked wrappers; its FMICallException becomes SimulationError."""
        try:
            result = fn(*args)
        except FMICallException as exc:
            self.check_status(exc.status, what, time)
            raise   # pragma: no cover - check_status always raises for status > 1
        self.check_status(0, what, time)
        return result

    def reals(self, names):
        """(ctypes value-reference array, ctypes value buffer) for fast get/set of Reals."""
        vrs = (fmi2ValueReference * len(names))(*[self.variables[n].valueReference for n in names])
        return vrs, (fmi2Real * len(names))()

    def set_value(self, name, value, time=None):
        var = self.variables.get(name)
        if var is None:
            raise SimulationError(f"{self.name}.{name}: {self.md.modelName} has no variable "
                                  f"{name!r}", self.name, time)
        if var.causality not in ("parameter", "input"):
            raise SimulationError(f"{self.name}.{name} is an {var.causality} and cannot be set",
                                  self.name, time)
        try:
            if var.type == "Real":
                self.call(f"setting {name}={value!r}", self.fmu.setReal, [var.valueReference],
                          [_as_real(name, value)])
            elif var.type == "Boolean":
                self.call(f"setting {name}={value!r}", self.fmu.setBoolean, [var.valueReference],
                          [_as_bool(name, value)])
            elif var.type in ("Integer", "Enumeration"):
                self.call(f"setting {name}={value!r}", self.fmu.setInteger, [var.valueReference],
                          [int(value)])
            else:
                raise SimulationError(f"{self.name}.{name}: type {var.type} not supported")
        except ValueError as exc:
            raise SimulationError(f"{self.name}.{exc}", self.name, time) from None

    def close(self):
        if self.alive:
            self.alive = False
            with contextlib.suppress(Exception):
                self.fmu.terminate()
            with contextlib.suppress(Exception):
                self.fmu.freeInstance()
            _live_instances.pop(self._key, None)


def _as_real(name, value) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}={value!r} is not a real number") from None


def _as_bool(name, value) -> bool:
    if isinstance(value, str):
        text = value.strip().lower()
        if text in ("true", "1"):
            return True
        if text in ("false", "0"):
            return False
        raise ValueError(f"{name}={value!r} is not a Boolean (true/false)")
    if isinstance(value, (bool, int, np.integer)) or (isinstance(value, float) and value in (0.0, 1.0)):
        return bool(value)
    raise ValueError(f"{name}={value!r} is not a Boolean (true/false)")


def _check_experiment(start, stop, step):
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


def _feedthrough_order(system, instances):
    """Components whose connected outputs have no input dependencies come first."""
    def has_feedthrough(comp):
        md = instances[comp].md
        used = {sc for (se, sc, _, _) in system.connections if se == comp}
        for unknown in md.outputs:
            if unknown.variable.name in used and unknown.dependencies != []:
                return True
        return False
    return sorted(system.components, key=lambda c: (has_feedthrough(c), list(system.components).index(c)))


def simulate(ssp_path, parameter_set: str | None = None, start_values: dict | None = None,
             step_size: float | None = None, start_time: float | None = None,
             stop_time: float | None = None, output: str | os.PathLike | None = None,
             algorithm: str = "gauss-seidel", timings: dict | None = None) -> np.ndarray:
    """Run the system and return a structured array: ``time`` and every connector as
    ``component.variable``, one row per communication point (t_0 ... t_end).

    ``parameter_set``: name of the ssv ParameterSet to apply (default: the first bound one);
    ``start_values``: {"component.variable": value} applied after it; ``step_size``,
    ``start_time``, ``stop_time`` override the SSD's. ``algorithm``: "gauss-seidel" (default,
    see the module docstring) or "jacobi" (all outputs read, then all inputs set, as libcosim's
    and ecos's fixed-step masters do: the feedback then sees the plant one step late).
    ``timings``: a dict filled with the wall seconds spent in each component's doStep and in
    the exchanges (``exchange``), and ``steps``. ``output``: also write CSV (atomically)
    with a ``.meta.json`` side-car holding units, descriptions and the run settings.
    Raises ValueError (bad arguments or archive) or SimulationError (an FMU refused a value or
    a step; ``.partial`` holds the rows computed so far).
    """
    if algorithm not in ALGORITHMS:
        raise ValueError(f"algorithm={algorithm!r} is unknown; use one of {', '.join(ALGORITHMS)}")
    system = read_system(ssp_path)
    exp = system.experiment
    start = exp.start_time if start_time is None else start_time
    stop = exp.stop_time if stop_time is None else stop_time
    h = exp.step_size if step_size is None else step_size
    _check_experiment(start, stop, h)
    if parameter_set is None:
        parameter_set = system.parameter_set_names[0] if system.parameter_set_names else None
    elif parameter_set not in system.parameter_set_names:
        raise ValueError(f"parameter set {parameter_set!r} is not in {str(system.path)!r}; "
                         f"known: {', '.join(system.parameter_set_names) or 'none'}")
    overrides = {}
    for key, value in (start_values or {}).items():
        comp, _, var = key.partition(".")
        if comp not in system.components or not var:
            raise ValueError(f"start value {key!r}: expected 'component.variable' with component "
                             f"one of {', '.join(system.components)}")
        overrides.setdefault(comp, {})[var] = value

    n_steps = max(1, math.ceil((stop - start) / h - 1e-9))
    times = start + h * np.arange(n_steps + 1)
    times[-1] = stop

    workdir = tempfile.mkdtemp(prefix="snake_master_")
    instances = {}
    try:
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
        for comp, info in system.components.items():
            inst = instances[comp]
            for name, kind in info.connectors:
                var = inst.variables.get(name)
                if var is None or var.causality != kind:
                    raise ValueError(f"connector {comp}.{name} ({kind}) has no matching "
                                     f"{kind} in {inst.md.modelName}")
        connected_inputs = {(ee, ec) for (_, _, ee, ec) in system.connections}
        for comp, info in system.components.items():
            for name, kind in info.connectors:
                if kind == "input" and (comp, name) not in connected_inputs:
                    raise ValueError(f"input connector {comp}.{name} is not connected")
        order = _feedthrough_order(system, instances)

        # -------- initialisation
        for comp in order:
            inst = instances[comp]
            inst.call("fmi2SetupExperiment", inst.fmu.setupExperiment, None, start, stop)
            inst.call("fmi2EnterInitializationMode", inst.fmu.enterInitializationMode)
            for name, _type, value in system.components[comp].parameter_sets.get(parameter_set, []):
                inst.set_value(name, value)
            for name, value in overrides.get(comp, {}).items():
                inst.set_value(name, value)
            inst.call("fmi2ExitInitializationMode", inst.fmu.exitInitializationMode)

        # -------- buffers (built once: value references, ctypes arrays and their numpy views)
        columns, col = [], {}
        for comp, info in system.components.items():
            for name, _kind in info.connectors:
                if instances[comp].variables[name].type == "Real":
                    col[comp, name] = 1 + len(columns)
                    columns.append(f"{comp}.{name}")
        connected_outputs = {(se, sc) for (se, sc, _, _) in system.connections}
        rank = {comp: i for i, comp in enumerate(order)}

        def block(inst, names, cols):
            vrs, buf = inst.reals(names)
            return inst, vrs, buf, np.ctypeslib.as_array(buf), np.array(cols, dtype=np.intp)

        reads, rereads, early, late = {}, {}, {}, {}
        for comp in order:
            inst = instances[comp]
            outs = [n for n, k in system.components[comp].connectors
                    if k == "output" and (comp, n) in col]
            if outs:
                reads[comp] = block(inst, outs, [col[comp, n] for n in outs])
            dependent = {u.variable.name for u in inst.md.outputs if u.dependencies != []}
            again = [n for n in outs if n in dependent and (comp, n) not in connected_outputs]
            if again:   # e.g. the plant's power = u . phi_dot, read once u is set
                rereads[comp] = block(inst, again, [col[comp, n] for n in again])
            wires = [(se, sc, ec) for (se, sc, ee, ec) in system.connections if ee == comp]
            for group, keep in ((early, lambda se: algorithm == "gauss-seidel" and rank[se] < rank[comp]),
                                (late, lambda se: not (algorithm == "gauss-seidel" and rank[se] < rank[comp]))):
                chosen = [(se, sc, ec) for (se, sc, ec) in wires if keep(se)]
                if chosen:
                    b = block(inst, [ec for _, _, ec in chosen], [col[comp, ec] for _, _, ec in chosen])
                    group[comp] = (*b, np.array([col[se, sc] for se, sc, _ in chosen], dtype=np.intp))

        data = np.full((n_steps + 1, 1 + len(columns)), np.nan)
        fmus = [instances[c] for c in order]

        def read(entry, row):
            inst, vrs, buf, view, cols = entry
            inst.check_status(inst.get_real_raw(inst.fmu.component, vrs, len(vrs), buf),
                              "fmi2GetReal", row[0])
            row[cols] = view

        def deliver(entry, row, t):
            inst, vrs, buf, view, cols, source_cols = entry
            view[:] = row[source_cols]
            row[cols] = view
            inst.check_status(inst.set_real_raw(inst.fmu.component, vrs, len(vrs), buf),
                              "setting inputs", t)

        def exchange_and_record(k):
            """Gauss-Seidel: per component in order, set the inputs whose sources were read
            already, then read its outputs; Jacobi: read all, then set all. Then the remaining
            inputs, and outputs that depend on them but feed nothing (power) are read again."""
            t, row = times[k], data[k]
            row[0] = t
            for comp in order:
                if comp in early:
                    deliver(early[comp], row, t)
                if comp in reads:
                    read(reads[comp], row)
            for comp in order:
                if comp in late:
                    deliver(late[comp], row, t)
            for comp in order:
                if comp in rereads and comp in late:
                    read(rereads[comp], row)

        # -------- stepping (wall time per FMU doStep and for the exchanges, for benchmarks)
        clock = time.perf_counter
        spent = {inst.name: 0.0 for inst in fmus}
        spent["exchange"] = 0.0
        k = 0
        try:
            exchange_and_record(0)
            for k in range(n_steps):
                t, dt = times[k], times[k + 1] - times[k]
                for inst in fmus:
                    t0 = clock()
                    inst.check_status(inst.do_step_raw(inst.fmu.component, t, dt, 1), "fmi2DoStep", t)
                    spent[inst.name] += clock() - t0
                t0 = clock()
                exchange_and_record(k + 1)
                spent["exchange"] += clock() - t0
                if not np.all(np.isfinite(data[k + 1])):
                    bad = [columns[j - 1] for j in np.flatnonzero(~np.isfinite(data[k + 1])) if j > 0]
                    raise SimulationError(f"non-finite output(s) at t={times[k + 1]:.6g}: "
                                          f"{', '.join(bad[:5])}", bad[0].split(".")[0], times[k + 1])
        except SimulationError as exc:
            exc.partial = _structured(data[:k + 1], columns)
            raise
        result = _structured(data, columns)
        if timings is not None:
            timings.update(spent, steps=n_steps)
    finally:
        for inst in instances.values():
            inst.close()
        shutil.rmtree(workdir, ignore_errors=True)

    if output is not None:
        meta = {"ssp": str(system.path), "parameter_set": parameter_set,
                "start_values": {k: v for k, v in (start_values or {}).items()},
                "start_time": start, "stop_time": stop, "step_size": h, "order": order,
                "algorithm": algorithm,
                "units": {"time": "s", **_units(system, ssp_path)}}
        write_csv(result, output, meta)
    return result


def _structured(data: np.ndarray, columns: list) -> np.ndarray:
    dtype = np.dtype([("time", "f8")] + [(c, "f8") for c in columns])
    out = np.empty(data.shape[0], dtype=dtype)
    for j, name in enumerate(dtype.names):
        out[name] = data[:, j]
    return out


def _units(system: SystemInfo, ssp_path) -> dict:
    units = {}
    with zipfile.ZipFile(ssp_path) as z:
        root = etree.fromstring(z.read("SystemStructure.ssd"))
    for comp in root.iterfind(".//ssd:Component", NS):
        for con in comp.iterfind("ssd:Connectors/ssd:Connector", NS):
            real = con.find("ssc:Real", NS)
            if real is not None and real.get("unit"):
                units[f"{comp.get('name')}.{con.get('name')}"] = real.get("unit")
    return units


def write_csv(result: np.ndarray, path, meta: dict | None = None) -> Path:
    """Write a result as CSV (header: column names) and ``<stem>.meta.json`` (units, settings),
    each atomically: a reader never sees a half-written file."""
    path = Path(path)

    def write_rows(f):
        f.write(",".join(result.dtype.names) + "\n")
        np.savetxt(f, result.view((np.float64, len(result.dtype.names))).reshape(len(result), -1),
                   delimiter=",", fmt="%.17g")
    write_text(path, write_rows)
    if meta is not None:
        write_text(path.with_suffix(".meta.json"), lambda f: json.dump(meta, f, indent=1))
    return path


def read_csv(path) -> np.ndarray:
    """Read a CSV written by :func:`write_csv` back into a structured array."""
    path = Path(path)
    with open(path) as f:
        names = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return _structured(data, names[1:])
