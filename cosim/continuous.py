"""The closed loop as one ODE: every component of an SSP archive through its Model Exchange
interface, the states of all of them integrated together with event location - the
continuous-time system the sampled co-simulation approximates (the paper's Simulink model
is continuous; its 10 ms loop is the sampled twin), and the reference the co-simulation
converges to as its step shrinks.

The integrator is Dormand and Prince's 8(5,3) (scipy's DOP853: Hairer, Norsett and Wanner,
*Solving ODEs I*, 2nd ed., Springer 1993, sec. II.10) with its dense output; after every
accepted step the components' event indicators are read at the new state, and where one changed
sign the earliest crossing is located by bisection on the dense output (to ``1e-12`` s), the
components go through event mode there (FMI 2.0 section 3.1, fmi2NewDiscreteStates until no
component needs another) and the integration restarts from the event. The signals between
components travel in the exchange order of the port graph (:func:`cosim.plan.exchange_order`)
at every evaluation of the derivatives, so no signal is sampled.

Use it where a continuous-time reference is wanted (tests/cosim/test_continuous.py, the
report's sampled-against-continuous table); tools that import Model Exchange (OMSimulator's SC
systems, Simulink, OpenModelica) are the way to run the FMUs so in production (docs/tools.md).
"""
from __future__ import annotations

import ctypes
import os
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Model

from .plan import exchange_order
from .system import as_system
from .values import as_bool, as_int, as_real

#: where bisection stops: the width of the bracket around an event, in seconds
EVENT_TIME_TOLERANCE = 1e-12


class NoModelExchange(ValueError):
    """A component's FMU has no Model Exchange interface (the pythonfmu flavour)."""


@dataclass
class MeComponent:
    """One component as Model Exchange: its fmpy FMU2Model, ctypes buffers, and where its
    states sit in the system's state vector."""
    name: str
    model: FMU2Model
    md: object
    variables: dict
    offset: int
    nx: int
    nz: int
    buffers: dict = field(default_factory=dict)

    def set_states(self, x: np.ndarray) -> None:
        """This component's part of the system's state vector ``x`` into the FMU."""
        self.buffers["x"][:] = x[self.offset:self.offset + self.nx]
        self.model.setContinuousStates(self.buffers["x"], self.nx)

    def derivatives(self) -> np.ndarray:
        """The FMU's state derivatives at its current time, states and inputs."""
        self.model.getDerivatives(self.buffers["dx"], self.nx)
        return np.frombuffer(self.buffers["dx"], dtype=float)

    def indicators(self) -> np.ndarray:
        """The FMU's event indicators (none: an empty array)."""
        if not self.nz:
            return np.zeros(0)
        self.model.getEventIndicators(self.buffers["z"], self.nz)
        return np.array(self.buffers["z"])

    def states(self) -> np.ndarray:
        """The FMU's continuous states (a copy)."""
        self.model.getContinuousStates(self.buffers["x"], self.nx)
        return np.array(self.buffers["x"])


def _load(name: str, fmu: Path, offset: int, start: dict) -> MeComponent:
    """The component instantiated as Model Exchange, in initialization mode with ``start``."""
    md = read_model_description(str(fmu))
    if md.modelExchange is None:
        raise NoModelExchange(f"component {name!r}: {fmu.name} has no Model Exchange interface (the pythonfmu "
                              "flavour is co-simulation only): build the native FMUs (snake-cosim build)")
    unzipped = extract(str(fmu), unzipdir=str(fmu.with_name(f"{name}.unzipped")))   # in the run's folder
    model = FMU2Model(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.modelExchange.modelIdentifier,
                      instanceName=name)
    model.instantiate()
    model.setupExperiment(startTime=0.0)
    model.enterInitializationMode()
    variables = {v.name: v for v in md.modelVariables}
    setters: dict[str, Any] = {"Real": model.setReal, "Integer": model.setInteger, "Boolean": model.setBoolean}
    convert: dict[str, Any] = {"Real": as_real, "Integer": as_int, "Boolean": as_bool}   # cosim.values' one parse
    for key, text in start.items():
        v = variables[key]
        setters[v.type]([v.valueReference], [convert[v.type](f"{name}.{key}", text)])
    nx, nz = md.numberOfContinuousStates, md.numberOfEventIndicators
    buffers = {"x": (ctypes.c_double * max(nx, 1))(), "dx": (ctypes.c_double * max(nx, 1))(),
               "z": (ctypes.c_double * max(nz, 1))()}
    return MeComponent(name, model, md, variables, offset, nx, nz, buffers)


class ContinuousLoop:
    """The components of an archive as one ODE: x = the components' states, in the order the
    archive lists the components; :meth:`rhs` exchanges every signal, then asks each for its
    derivatives."""

    def __init__(self, archive: str | os.PathLike, parameter_set: str | None, folder: Path):
        system = as_system(archive)
        self.system = system
        pset = parameter_set or system.default_set
        values = system.set_values(pset) if pset else {}
        with zipfile.ZipFile(archive) as z:
            z.extractall(folder)
        self.components: dict[str, MeComponent] = {}
        offset = 0
        for name, info in system.components.items():
            start = {k[len(name) + 1:]: v for k, v in values.items() if k.startswith(name + ".")}
            comp = _load(name, folder / info.source, offset, start)
            self.components[name] = comp
            offset += comp.nx
        self.n = offset
        sources = {(ee, ec): (se, sc) for se, sc, ee, ec in system.connections}
        #: the exchange, resolved once: (get?, component, value references, the sources of a set)
        self.stages = [(kind == "get", self.components[comp], [self.components[comp].variables[n].valueReference
                                                               for n in names],
                        [(comp, n) for n in names] if kind == "get" else [sources[comp, n] for n in names])
                       for kind, comp, names in exchange_order(system, self.components)]
        self.outputs = [(c, n) for c, comp in self.components.items() for n, v in comp.variables.items()
                        if v.causality == "output" and v.type == "Real"]

    def exchange(self) -> None:
        """Every connection's value from its output to its input, in the port graph's order."""
        values: dict = {}
        for get, component, refs, ports in self.stages:
            if get:
                values.update(zip(ports, component.model.getReal(refs)))
            else:
                component.model.setReal(refs, [values[port] for port in ports])

    def set_state(self, t: float, x: np.ndarray) -> None:
        """Time and states of every component, then every signal exchanged."""
        for c in self.components.values():
            c.model.setTime(t)
            c.set_states(x)
        self.exchange()

    def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
        """dx/dt of the system at (t, x): the integrator's right-hand side."""
        self.set_state(t, x)
        return np.concatenate([c.derivatives() for c in self.components.values()])

    def indicators(self) -> np.ndarray:
        """Every component's event indicators, in the components' order."""
        return np.concatenate([c.indicators() for c in self.components.values()])

    def states(self) -> np.ndarray:
        """The system's state vector, read from the components."""
        return np.concatenate([c.states() for c in self.components.values()])

    def record(self) -> list[float]:
        """Every Real output of every component, in :attr:`outputs`' order."""
        by_comp: dict = {}
        for c, n in self.outputs:
            by_comp.setdefault(c, []).append(n)
        row = []
        for c, names in by_comp.items():
            comp = self.components[c]
            row += comp.model.getReal([comp.variables[n].valueReference for n in names])
        return row

    def event_iteration(self) -> None:
        """Event mode at the current time: fmi2NewDiscreteStates until none needs another."""
        for c in self.components.values():
            c.model.enterEventMode()
        self._iterate()

    def _iterate(self) -> None:
        for _ in range(100):
            self.exchange()
            again = [c.model.newDiscreteStates()[0] for c in self.components.values()]
            if not any(again):
                break
        self.exchange()
        for c in self.components.values():
            c.model.enterContinuousTimeMode()

    def start(self) -> None:
        """Out of initialization mode, through the initial event iteration, into continuous time."""
        self.exchange()
        for c in self.components.values():
            c.model.exitInitializationMode()
        self._iterate()

    def close(self) -> None:
        """Terminate and free every component."""
        for c in self.components.values():
            c.model.terminate()
            c.model.freeInstance()


def _first_crossing(loop: ContinuousLoop, dense, t0: float, t1: float, z0: np.ndarray) -> float:
    """The earliest time in (t0, t1] where an indicator's sign differs from ``z0`` (bisection on
    the step's dense output); returns the right end of the final bracket."""
    lo, hi = t0, t1
    while hi - lo > EVENT_TIME_TOLERANCE * max(1.0, abs(hi)):
        mid = 0.5 * (lo + hi)
        loop.set_state(mid, dense(mid))
        if np.any((loop.indicators() > 0) != (z0 > 0)):
            hi = mid
        else:
            lo = mid
    return hi


def continuous_run(archive: str | os.PathLike, parameter_set: str | None = None, stop_time: float | None = None,
                   output_interval: float = 0.01, rtol: float = 1e-9, atol: float = 1e-11,
                   max_step: float = np.inf) -> np.ndarray:
    """The archive's components as one ODE (module doc) from 0 to ``stop_time`` (default: the
    archive's); every Real output of every component at each multiple of ``output_interval``
    (columns ``component.output``, as the master names them), plus ``events``, the count so far.
    NoModelExchange names a component without the interface."""
    from scipy.integrate import DOP853
    system = as_system(archive)
    stop = float(system.experiment.stop_time if stop_time is None else stop_time)
    grid = np.arange(0.0, stop + output_interval / 2, output_interval)
    rows, events = [], 0
    with tempfile.TemporaryDirectory(prefix="snake_continuous_") as tmp:
        loop = ContinuousLoop(archive, parameter_set, Path(tmp))
        try:
            loop.start()
            t, x = 0.0, loop.states()
            loop.set_state(t, x)
            rows.append([t, *loop.record(), 0])
            k = 1
            while t < stop and k < len(grid):
                solver = DOP853(loop.rhs, t, x, stop, rtol=rtol, atol=atol, max_step=max_step)
                loop.set_state(t, x)
                z = loop.indicators()
                while solver.status == "running":
                    solver.step()
                    if solver.status == "failed":
                        raise RuntimeError(f"the continuous loop failed at t={solver.t!r}: {solver.message}")
                    t0, t1, dense = solver.t_old, solver.t, solver.dense_output()
                    loop.set_state(t1, solver.y)
                    crossed = np.any((loop.indicators() > 0) != (z > 0))
                    end = _first_crossing(loop, dense, t0, t1, z) if crossed else t1
                    while k < len(grid) and grid[k] <= end:
                        loop.set_state(grid[k], dense(grid[k]))
                        rows.append([grid[k], *loop.record(), events])
                        k += 1
                    if crossed:
                        loop.set_state(end, dense(end))
                        loop.event_iteration()
                        events += 1
                        t, x = end, loop.states()
                        break
                    t, x = t1, solver.y
                    loop.set_state(t, x)
                    for c in loop.components.values():
                        c.model.completedIntegratorStep()
                    z = loop.indicators()
        finally:
            loop.close()
    names = ["time", *(f"{c}.{n}" for c, n in loop.outputs), "events"]
    result = np.zeros(len(rows), dtype=[(name, float) for name in names])
    for j, name in enumerate(names):
        result[name] = [row[j] for row in rows]
    return result
