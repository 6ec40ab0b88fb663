"""An archive's FMUs, extracted and instantiated once and run again and again
(:class:`LoadedSystem`): loading (:func:`load_instances`, under an ASCII folder:
:func:`ascii_temp_dir`), initialisation (:func:`initialise`), and one run's plan and loop."""
from __future__ import annotations

import os
import shutil
import tempfile
import time
import zipfile
from collections.abc import Callable, Iterable

import numpy as np

from .instance import FmuInstance, claim_logger_proxy
from .loop import interruptible, step_loop
from .plan import Plan, plan_exchange
from .results import structured
from .run import Run, check_result_size
from .system import SystemInfo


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


def initialise(run: Run, instances: dict, order: list) -> None:
    """Set up, apply the parameter set and the overrides, leave initialisation mode."""
    for comp in order:
        inst = instances[comp]
        inst.call("fmi2SetupExperiment", inst.fmu.setupExperiment, None, run.start, run.stop)
        inst.call("fmi2EnterInitializationMode", inst.fmu.enterInitializationMode)
        values = run.system.components[comp].parameter_sets.get(run.parameter_set, [])
        inst.set_values_once_checked(run.parameter_set, [(name, value) for name, _type, value in values])
        for name, value in run.overrides.get(comp, {}).items():
            inst.set_value(name, value, check_bounds=True)
        inst.call("fmi2ExitInitializationMode", inst.fmu.exitInitializationMode)


def fmu_warnings(instances: Iterable) -> list[str]:
    """The fmi2Warning messages the instances logged, each once, as "instance: text" (a
    leading "[instance] " of the text dropped)."""
    said = []
    for inst in instances:
        for status, text in inst.messages:
            if status == 1:
                text = text.removeprefix(f"[{inst.name}] ").strip()
                said.append(f"{inst.name}: {text}")
    return list(dict.fromkeys(said))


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
        self.warnings: list[str] = []      # the last run's fmi2Warning messages, "instance: text"
        self._plans: dict = {}             # algorithm -> Plan, built once per load

    def _ready(self):
        if self.instances:
            claim_logger_proxy()
            for inst in self.instances.values():
                inst.call("fmi2Reset", inst.fmu.reset)
                inst.messages.clear()
            return
        self.workdir = workdir = tempfile.mkdtemp(prefix="cosim_master_", dir=ascii_temp_dir())
        try:
            load_instances(self.system, workdir, self.instances)
        except BaseException:
            self.close()
            raise
        self.order = self.plan("gauss-seidel").order

    def plan(self, algorithm: str) -> Plan:
        """The exchange plan of ``algorithm`` for the loaded instances, built once per load: the
        system and its instances stay as they are between runs (fmi2Reset keeps them)."""
        if algorithm not in self._plans:
            self._plans[algorithm] = plan_exchange(self.system, self.instances, algorithm)
        return self._plans[algorithm]

    def run(self, run: Run, timings: dict | None = None, time_limit: float | None = None,
            progress: Callable[[float], None] | None = None) -> np.ndarray:
        """Run ``run`` (whose system is this one) and return the structured result; stop with
        SimulationError (``timed_out``) after ``time_limit`` wall seconds of stepping;
        ``progress(t)``: told the time reached now and then (cosim.loop.step_loop)."""
        try:
            self._ready()
            order, instances = self.order, self.instances
            initialise(run, instances, order)
            plan = self.plan(run.algorithm)
            # at t_0 values go along the signal flow in either order (libcosim and ecos also
            # initialise chains of direct feedthrough, e.g. guidance -> controller, so)
            initial = self.plan("gauss-seidel")
            check_result_size(len(run.times), 1 + len(plan.columns), run.step)
            data = np.full((len(run.times), 1 + len(plan.columns)), np.nan)
            fmus = [instances[c] for c in order]
            spent = {inst.name: 0.0 for inst in fmus} | {"exchange": 0.0}
            deadline = None if time_limit is None else time.perf_counter() + time_limit
            t0 = time.perf_counter()
            with interruptible() as stop:
                step_loop(plan, fmus, run.times, data, spent, initial, stop, deadline, progress)
            spent["loop"] = time.perf_counter() - t0
        except BaseException:
            self.warnings = fmu_warnings(self.instances.values())
            self.close()
            raise
        self.warnings = fmu_warnings(fmus)
        self.runs += 1
        if timings is not None:
            timings.update(spent, steps=len(run.times) - 1)
        return structured(data, plan.columns)

    def close(self) -> None:
        """Free the instances and remove the extracted FMUs."""
        for inst in self.instances.values():
            inst.close()
        self.instances = {}
        self._plans = {}
        if self.workdir is not None:
            shutil.rmtree(self.workdir, ignore_errors=True)
            self.workdir = None
