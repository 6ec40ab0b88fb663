"""The same system as one FMI 2.0 co-simulation FMU, built with fmpy's container
(``fmpy.container_fmu``, a Rust master shipped in fmpy's wheel), so that the stock
``fmpy simulate build/system.ssp`` runs the closed loop.

fmpy 0.3.32's ``create_container_fmu`` needs three corrections for the container binary it
ships, applied by :func:`_patch`:

1. connections in ``resources/container.json`` must say ``"variableType": "Float64"``, not "Real";
2. start values there must be JSON strings;
3. the container numbers its variables from value reference 1 (0 is no variable), while
   ``create_container_fmu`` writes them from 0: the modelDescription's value references are
   shifted by one.

Exposed: the variables marked ``exposed`` in the FMUs' variable tables (the scenario
parameters: controller gains and gait, plant m, l, c_t, c_n; and the main outputs). The
container's start values are the ``closed_loop`` parameter set, so its
DefaultExperiment (0..20 s, step 0.01 s) is the paper's closed loop.
"""
from __future__ import annotations

import copy
import json
import os
import shutil
import tempfile
import uuid
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Sequence
from pathlib import Path

from fmpy import read_model_description
from fmpy.container_fmu import Configuration
from fmpy.container_fmu.cli import create_container_fmu
from fmpy.container_fmu.config import Component, Connection
from fmpy.model_description import CoSimulation, DefaultExperiment, ModelDescription

from fmu_framework import __version__
from fmu_framework.atomic import atomic_output
from fmu_framework.build import insert_unit_definitions, write_model_structure
from fmu_framework.units import number

from . import wiring
from .package import n_links_of, value_text

CONTAINER_IDENTIFIER = "container_fmu"     # fixed by fmpy's container binary


def exposed_variables(n_links: int, system: wiring.System = wiring.SNAKE_ROBOT,
                      sizes: dict | None = None) -> list[tuple[str, str]]:
    """[(component, variable name)] the container exposes, in order: the rows marked
    ``exposed`` in each component's variable table, parameters first, then outputs.
    ``sizes``: {component: the table's sizes} of the built FMUs (default: the spec's)."""
    sizes = sizes or {comp: spec.sizes(n_links) for comp, spec in system.components.items()}
    return [(comp, name)
            for causality in ("parameter", "output")
            for comp, spec in system.components.items()
            for row in spec.table if row.exposed and row.causality == causality
            for name in row.names(sizes[comp])]


def container_names(exposed: Sequence[tuple[str, str]]) -> list[str]:
    """The container's name of each exposed variable: its own, or ``component.name`` where
    two components expose the same name."""
    count: dict[str, int] = {}
    for _, name in exposed:
        count[name] = count.get(name, 0) + 1
    return [name if count[name] == 1 else f"{comp}.{name}" for comp, name in exposed]


def _sizes_of(md, spec) -> dict:
    """The index ranges of a built FMU, counted from its model description."""
    names = [v.name for v in md.modelVariables]
    out = {}
    for row in spec.table:
        if row.size is not None:
            out[row.size] = sum(1 for nm in names if nm.startswith(row.name + "["))
    return out


def build_container_fmu(fmus: dict, dest: str | os.PathLike, system: wiring.System = wiring.SNAKE_ROBOT,
                        step_size: float = wiring.STEP_SIZE) -> Path:
    """Write the container FMU of ``system`` ({component: .fmu path}) to ``dest`` (atomically)."""
    paths = {comp: Path(fmus[comp]) for comp in system.components}
    mds = {c: read_model_description(str(p)) for c, p in paths.items()}
    n = n_links_of(mds["plant"])
    with tempfile.TemporaryDirectory(prefix="snake_container_") as tmp_name:
        tmp = Path(tmp_name)
        comps = {}
        for c, p in paths.items():
            # the container extracts each FMU to resources/<file stem>; keep the identifier
            local = tmp / f"{mds[c].coSimulation.modelIdentifier}.fmu"
            shutil.copy2(p, local)
            comps[c] = Component(name=c, filename=local, modelDescription=mds[c])
        byname = {c: {v.name: v for v in md.modelVariables} for c, md in mds.items()}
        connections = [Connection(startElement=comps[w.start_element],
                                  startConnectors=[byname[w.start_element][w.start_connector]],
                                  endElement=comps[w.end_element],
                                  endConnectors=[byname[w.end_element][w.end_connector]])
                       for w in system.connections(n)]
        default = system.parameter_set_values(next(iter(system.parameter_sets)), n)
        variables, mappings = [], {}
        exposed = exposed_variables(n, system, {c: _sizes_of(mds[c], spec)
                                                for c, spec in system.components.items()})
        for (comp, name), outer in zip(exposed, container_names(exposed)):
            inner = byname[comp][name]
            var = copy.copy(inner)
            var.name, var.derivative = outer, None     # the container is co-simulation: no states
            if var.causality == "parameter":
                value = default[comp].get(name, inner.start)
                var.start = value_text(var.type, value)
                var.variability = "tunable" if comp == "controller" else "fixed"
            else:
                var.start = None
                var.initial = None
            var.description = f"{comp}.{name}: {inner.description or ''}".strip()
            variables.append(var)
            mappings[var] = [(comps[comp], inner)]
        md = ModelDescription()
        md.fmiVersion = "2.0"
        md.modelName = system.name
        md.description = (f"{system.description}, as one FMU: fmpy container of "
                          + ", ".join(spec.identifier for spec in system.components.values()))
        md.guid = md.instantiationToken = "{" + str(uuid.uuid4()) + "}"
        md.generationTool = f"snake-cosim {__version__} (fmpy.container_fmu)"
        md.coSimulation = CoSimulation(modelIdentifier=CONTAINER_IDENTIFIER,
                                       fixedInternalStepSize=step_size)
        md.defaultExperiment = DefaultExperiment(startTime=number(wiring.START_TIME),
                                                 stopTime=number(system.stop_time),
                                                 stepSize=number(step_size))
        md.modelVariables = variables
        config = Configuration(parallelDoStep=False, modelDescription=md,
                               components=list(comps.values()),
                               connections=connections, variableMappings=mappings)
        raw = tmp / "raw.fmu"
        (tmp / "unzipped").mkdir()   # create_container_fmu deletes the folder it is given
        create_container_fmu(config, tmp / "unzipped", raw)
        with atomic_output(dest) as partial:
            _patch(raw, partial, variables)
    return Path(dest)


def _patch(raw, out, variables):
    """Apply the three corrections and complete the model description (units, structure)."""
    with zipfile.ZipFile(raw) as zin, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "resources/container.json":
                config = json.loads(data)
                for c in config["connections"]:
                    if c["variableType"] == "Real":
                        c["variableType"] = "Float64"                      # correction 1
                for v in config["variables"]:
                    if "start" in v:
                        v["start"] = [s if isinstance(s, str) else json.dumps(s) for s in v["start"]]  # 2
                data = json.dumps(config, indent=1).encode()
            elif item.filename == "modelDescription.xml":
                data = _complete_container_xml(data, variables)
            if item.is_dir() or item.filename == "Container.zip":   # make_archive zips its own stub
                continue
            zout.writestr(item.filename, data)


def _complete_container_xml(data: bytes, variables) -> bytes:
    root = ET.fromstring(data)
    mvars = root.find("ModelVariables")
    if mvars is None:
        raise ValueError("the container's modelDescription.xml has no <ModelVariables>")
    units = set()
    for k, sv in enumerate(mvars):
        sv.set("valueReference", str(k + 1))                              # correction 3
        var = variables[k]
        typ = sv[0]
        if var.unit:
            typ.set("unit", var.unit)
            units.add(var.unit)
        for key in ("min", "max"):
            value = getattr(var, key)
            if value is not None:
                typ.set(key, str(int(float(value))) if typ.tag == "Integer" else number(value))
        if var.description:
            sv.set("description", var.description)
    insert_unit_definitions(root, units)
    root.set("version", __version__)
    write_model_structure(root, mvars, {sv.get("name"): {"depends_on": []} for sv in mvars
                                        if sv.get("causality") == "output"})
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)
