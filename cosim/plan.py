"""What one communication point does, planned once per run: the order of the exchanges (from
the port graph, :mod:`cosim.graph`), the recorded columns, and the stages, each a typed
:class:`Stage` (read a block of one FMU's Real outputs into the row, or set a block of its
inputs from the row). The Python loop (:mod:`cosim.loop`) and the C loop (:mod:`cosim.stepper`)
run the same plan."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fmu_framework.table import block_indices

from .graph import exchange_stages, port_graph
from .instance import SimulationError
from .system import SystemInfo


@dataclass(frozen=True)
class Stage:
    """One stage of a communication point: ``kind`` "get" (read ``instance``'s outputs ``vrs``
    into ``buffer`` and the row at ``columns``) or "set" (take the row at ``sources``, set them
    as its inputs ``vrs`` and record them at ``columns``); ``view`` is ``buffer`` as numpy."""
    kind: str
    instance: Any
    vrs: Any
    buffer: Any
    view: np.ndarray
    columns: Any
    sources: Any = None

    def run(self, row: np.ndarray, t: float) -> None:
        """This stage at time ``t`` on ``row`` (SimulationError where the FMU refuses)."""
        inst = self.instance
        if self.kind == "set":
            self.view[:] = row[self.sources]
            row[self.columns] = self.view
            inst.check_status(inst.set_real_raw(inst.fmu.component, self.vrs, len(self.vrs), self.buffer),
                              "setting inputs", t)
        else:
            inst.check_status(inst.get_real_raw(inst.fmu.component, self.vrs, len(self.vrs), self.buffer),
                              "fmi2GetReal", row[0])
            row[self.columns] = self.view


@dataclass
class Plan:
    """What one communication point does, built once: the components (in the order of their
    first exchange; they step in it), the recorded columns, and the stages in exchange order."""
    order: list
    columns: list
    stages: list[Stage] = field(default_factory=list)
    native_layout: Any = field(default=None, repr=False, compare=False)   # cosim.stepper.layout_of's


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


def _columns(cols):
    """Row positions of a block: a slice where they run consecutively (a copy into a view, not a
    scatter), else an index array."""
    return block_indices(cols, 0, max(cols) + 1)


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
        vrs, buffer = instances[comp].reals(names)
        sources = _columns([col[source[comp, n]] for n in names]) if kind == "set" else None
        plan.stages.append(Stage(kind, instances[comp], vrs, buffer, np.ctypeslib.as_array(buffer),
                                 _columns([col[comp, n] for n in names]), sources))
    return plan


def exchange(plan: Plan, row: np.ndarray, t: float) -> None:
    """One communication point into ``row``: the plan's stages in order (Gauss-Seidel along
    the port graph, or Jacobi: every output read, then every input set)."""
    row[0] = t
    for stage in plan.stages:
        stage.run(row, t)


def check_finite(plan: Plan, row: np.ndarray, t: float) -> None:
    """SimulationError naming the columns where ``row`` is not finite."""
    if not np.isfinite(row).all():
        bad = [plan.columns[j - 1] for j in np.flatnonzero(~np.isfinite(row)) if j > 0]
        raise SimulationError(f"non-finite output(s) at t={t:.6g}: {', '.join(bad[:5])}",
                              bad[0].split(".")[0], t)
