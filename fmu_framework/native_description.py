"""What a native FMU declares, generated from its variable table (fmu_framework.native_build
builds with it): the C tables its FMI layer checks values against, and its modelDescription.xml
for FMI 2.0 and FMI 3.0.

* ``fmu_variables.h`` / ``fmu_variables.c``: value references (``VR_<ROW>``, the first element
  of each row), index ranges (``DIM_<range>``), and the name, type, causality, variability,
  start and bounds of every variable;
* ``modelDescription.xml``: the same variables, units, bounds and dependencies as the pythonfmu
  flavour's. FMI 3.0 names the types Float64, Int32 and Boolean, takes value references in
  ModelStructure, and has the independent variable ``time`` (value reference N_VARIABLES).

An FMU whose spec has ``model_exchange`` (:class:`fmu_framework.table.ModelExchange`) declares
both interfaces, CoSimulation and ModelExchange, from one binary. Its native table is the FMU's
table followed by the rows Model Exchange needs, in this order (so no value reference of the
table moves, and the pythonfmu flavour, co-simulation only, keeps the table alone): the
model's own state rows (``locals``), a local ``der(<state>)`` for every state whose derivative
is not a row already, and ``event_indicator[1..Z]`` (FMI 3.0 declares indicators as variables).
"""
from __future__ import annotations

import ast
import math
import re
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from . import __version__
from .build import FmuSpec, insert_unit_definitions, output_dependencies, write_model_structure
from .table import DEFAULT_VARIABILITY, Variable, expand, model_description_extras
from .units import number

TYPES = {"Real": "T_REAL", "Integer": "T_INTEGER", "Boolean": "T_BOOLEAN"}
CAUSALITIES = {"parameter": "C_PARAMETER", "calculatedParameter": "C_CALCULATED",
               "input": "C_INPUT", "output": "C_OUTPUT", "local": "C_LOCAL"}
VARIABILITIES = {"fixed": "V_FIXED", "tunable": "V_TUNABLE", "discrete": "V_DISCRETE",
                 "continuous": "V_CONTINUOUS"}
FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}
LOG_CATEGORIES = (("logStatusWarning", "Log messages with warning status."),
                  ("logStatusDiscard", "Log messages with discard status."),
                  ("logStatusError", "Log messages with error status."),
                  ("logStatusFatal", "Log messages with fatal status."),
                  ("logAll", "Log all messages."))


def c_name(name: str) -> str:
    """A table or range name as a C identifier part: ``n-1`` -> ``n_1``, ``Kp_phi`` -> ``KP_PHI``
    (with ``upper``)."""
    return re.sub(r"\W", "_", name)


def _c_double(x) -> str:
    if x is None:
        return "0.0"
    x = float(x)
    if math.isinf(x):
        return "INFINITY" if x > 0 else "-INFINITY"
    return repr(x)


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


INDICATOR_SIZE = "Z"      # the index range of event_indicator[...] in a native table's sizes


@dataclass(frozen=True)
class Derivative(Variable):
    """The local ``der(<state>)`` of a state row (FMI 2.0 structured names: ``der(theta_dot[1])``)."""

    def names(self, sizes: dict) -> list[str]:
        """``der(name)`` or ``der(name[1])`` .. ``der(name[size])``."""
        inner = Variable(self.name[len("der("):-1], "local", size=self.size).names(sizes)
        return [f"der({name})" for name in inner]


def native_table(spec: FmuSpec, sizes: dict) -> tuple[tuple, dict]:
    """The rows of the native FMU and their sizes: the FMU's table, then (with Model Exchange)
    the model's state locals, the derivative locals and the event indicators (module doc)."""
    me = spec.model_exchange
    if me is None:
        return tuple(spec.table), dict(sizes)
    rows = {row.name: row for row in (*spec.table, *me.locals)}
    derivatives = tuple(
        Derivative(f"der({s.row})", "local", s.derivative_unit,
                   f"time derivative of {rows[s.row].name}" + (" [{k}]" if rows[s.row].size else ""),
                   size=rows[s.row].size)
        for s in me.states if s.derivative is None)
    sizes = {**sizes, INDICATOR_SIZE: int(me.event_indicators(sizes))}
    indicators = (Variable("event_indicator", "local", None, "event indicator {k} (a law's kink "
                           "crossed where it changes sign; docs/interfaces.md)", size=INDICATOR_SIZE),)
    return (*spec.table, *me.locals, *derivatives, *indicators), sizes


def state_references(spec: FmuSpec, sizes: dict) -> tuple[list[int], list[int]]:
    """The value references of the state vector's elements and of their derivatives, in the C
    model's order (empty without Model Exchange)."""
    me = spec.model_exchange
    if me is None:
        return [], []
    table, sizes = native_table(spec, sizes)
    vr_of = {name: vr for vr, (name, _, _) in enumerate(expand(table, sizes))}
    rows = {row.name: row for row in table}
    states, derivatives = [], []
    for s in me.states:
        names = rows[s.row].names(sizes)
        states += [vr_of[n] for n in names]
        der = rows[s.derivative].names(sizes) if s.derivative else [f"der({n})" for n in names]
        derivatives += [vr_of[n] for n in der]
    return states, derivatives


def variables_header(spec: FmuSpec, sizes: dict, guid: str) -> str:
    """fmu_variables.h: identifier, GUID, sizes, the value reference and count of every row,
    the Model Exchange counts (N_STATES, N_EVENT_INDICATORS; 0 without it)."""
    table, sizes = native_table(spec, sizes)
    lines = ["/* generated by fmu_framework.native_build from the variable table: do not edit */",
             "#ifndef SNAKE_FMU_VARIABLES_H", "#define SNAKE_FMU_VARIABLES_H", "",
             '#include "fmu_table.h"', "",
             f"#define MODEL_IDENTIFIER {_c_string(spec.identifier)}",
             f"#define MODEL_GUID {_c_string(guid)}"]
    lines += [f"#define DIM_{c_name(key)} {int(value)}" for key, value in sizes.items()]
    states, _ = state_references(spec, sizes)
    lines += [f"#define MODEL_EXCHANGE {int(spec.model_exchange is not None)}",
              f"#define N_STATES {len(states)}",
              f"#define N_EVENT_INDICATORS {int(sizes.get(INDICATOR_SIZE, 0))}"]
    vr, rows = 0, []
    for row in table:
        rows.append(f"    VR_{c_name(row.name).upper()} = {vr}, COUNT_{c_name(row.name).upper()} = "
                    f"{row.count(sizes)},")
        vr += row.count(sizes)
    lines += ["", "enum {", *rows, f"    N_VARIABLES = {vr}", "};", "",
              f"#define N_OUTPUTS {len(output_references(table, sizes))}",
              "extern const fmu_variable VARIABLES[N_VARIABLES];",
              "/* the state vector's value references and its derivatives' (Model Exchange) */",
              "extern const unsigned STATE_VRS[N_STATES + 1], DERIVATIVE_VRS[N_STATES + 1];",
              "/* the outputs' value references (each refresh checks them: not the whole table) */",
              "extern const unsigned OUTPUT_REFERENCES[N_OUTPUTS + 1];",
              "", "#endif", ""]
    return "\n".join(lines)


def variables_source(spec: FmuSpec, sizes: dict) -> str:
    """fmu_variables.c: the table the FMI layer checks values against, one entry per variable."""
    entries = []
    states, derivatives = state_references(spec, sizes)
    table, sizes = native_table(spec, sizes)
    for name, row, i in expand(table, sizes):
        upper = row.upper(sizes)
        flags = [f for f, on in (("F_MIN", row.min is not None), ("F_MIN_EXCLUSIVE", row.min_exclusive),
                                 ("F_MAX", upper is not None)) if on]
        start = row.start_of(i)
        start = 0.0 if start is None else float(start)
        variability = row.variability or DEFAULT_VARIABILITY[row.causality]
        entries.append(
            f"    {{{_c_string(name)}, {TYPES[row.type]}, {CAUSALITIES[row.causality]}, "
            f"{VARIABILITIES[variability]}, {' | '.join(flags) or '0'}, {_c_double(start)}, "
            f"{_c_double(row.min)}, {_c_double(upper)}, {_c_string(repr(row.min))}, "
            f"{_c_string(repr(upper))}}},")
    vrs = lambda refs: "{" + ", ".join(map(str, [*refs, 0])) + "}"
    return "\n".join(["/* generated by fmu_framework.native_build from the variable table: do not edit */",
                      "#include <math.h>", "", '#include "fmu_variables.h"', "",
                      "const fmu_variable VARIABLES[N_VARIABLES] = {", *entries, "};",
                      f"const unsigned STATE_VRS[N_STATES + 1] = {vrs(states)};",
                      f"const unsigned DERIVATIVE_VRS[N_STATES + 1] = {vrs(derivatives)};",
                      f"const unsigned OUTPUT_REFERENCES[N_OUTPUTS + 1] = {vrs(output_references(table, sizes))};",
                      ""])


def output_references(table: Sequence[Variable], sizes: dict) -> list[int]:
    """The value references of the outputs, in order."""
    return [vr for vr, (_, row, _) in enumerate(expand(table, sizes)) if row.causality == "output"]


def slave_description(script: Path) -> str:
    """The ``description`` the pythonfmu slave class of ``script`` declares (read, not imported:
    the one text of both flavours)."""
    tree = ast.parse(script.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "description" for t in node.targets):
            return ast.literal_eval(node.value)
    return ""


def _root(spec: FmuSpec, fmi_version: str, token: tuple[str, str]) -> ET.Element:
    return ET.Element("fmiModelDescription", {
        "fmiVersion": fmi_version, "modelName": spec.identifier, token[0]: token[1],
        "description": slave_description(spec.script), "author": "snake-cosim developers",
        "version": __version__, "generationTool": f"snake-cosim {__version__} (native C, FMI {fmi_version})",
        "variableNamingConvention": "structured"})


def _common(root: ET.Element, default_experiment: dict) -> None:
    """<LogCategories> and <DefaultExperiment>, the same in both versions."""
    categories = ET.SubElement(root, "LogCategories")
    for name, text in LOG_CATEGORIES:
        ET.SubElement(categories, "Category", name=name, description=text)
    ET.SubElement(root, "DefaultExperiment", {
        "startTime": number(default_experiment["start_time"]),
        "stopTime": number(default_experiment["stop_time"]),
        "stepSize": number(default_experiment["step_size"])})


def _attributes(row, i: int, extra: dict, units: set) -> dict:
    """start, unit, min, max of element ``i`` of a row, as XML attributes."""
    attrs = {}
    if row.causality in ("parameter", "input"):
        start = row.start_of(i)
        attrs["start"] = ("true" if start else "false") if row.type == "Boolean" else \
            str(int(start)) if row.type == "Integer" else number(start)
    if row.type == "Real" and extra["unit"]:
        attrs["unit"] = extra["unit"]
        units.add(extra["unit"])
    for key in ("min", "max"):
        if row.type != "Boolean" and extra[key] is not None:
            attrs[key] = str(int(extra[key])) if row.type == "Integer" else number(extra[key])
    return attrs


#: what both FMI 2.0 interfaces of a native FMU declare alike
FMI2_CAPABILITIES = {"needsExecutionTool": "false", "canBeInstantiatedOnlyOncePerProcess": "false",
                     "canNotUseMemoryManagementFunctions": "true", "canGetAndSetFMUstate": "true",
                     "canSerializeFMUstate": "true"}


def _interface_2(root: ET.Element, tag: str, identifier: str, sources: tuple[str, ...], **capabilities: str) -> None:
    """<ModelExchange> or <CoSimulation> with the shared capabilities, its own, and the sources."""
    node = ET.SubElement(root, tag, {"modelIdentifier": identifier, **FMI2_CAPABILITIES, **capabilities})
    files = ET.SubElement(node, "SourceFiles")
    for name in sources:
        ET.SubElement(files, "File", name=name)


def _state_names(spec: FmuSpec, sizes: dict) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The FMI names of the state vector and of its derivatives (empty without Model Exchange)."""
    table, native_sizes = native_table(spec, sizes)
    names = [name for name, _, _ in expand(table, native_sizes)]
    states, derivatives = state_references(spec, sizes)
    return tuple(names[vr] for vr in states), tuple(names[vr] for vr in derivatives)


def model_description(spec: FmuSpec, sizes: dict, guid: str, default_experiment: dict,
                      sources: tuple[str, ...], fmi_version: int = 2) -> bytes:
    """The modelDescription.xml of the native FMU (FMI 2.0 or 3.0), from the variable table:
    CoSimulation, and ModelExchange where the spec has ``model_exchange``."""
    if fmi_version == 3:
        return _model_description_3(spec, sizes, guid, default_experiment)
    table, native_sizes = native_table(spec, sizes)
    states, derivatives = _state_names(spec, sizes)
    root = _root(spec, "2.0", ("guid", guid))
    if spec.model_exchange is not None:
        root.set("numberOfEventIndicators", str(native_sizes[INDICATOR_SIZE]))
        _interface_2(root, "ModelExchange", spec.identifier, sources, completedIntegratorStepNotNeeded="false",
                     providesDirectionalDerivative="false")
    _interface_2(root, "CoSimulation", spec.identifier, sources, canHandleVariableCommunicationStepSize="true",
                 canInterpolateInputs="false")
    _common(root, default_experiment)
    variables = ET.SubElement(root, "ModelVariables")
    extras = model_description_extras(table, native_sizes)
    rows = expand(table, native_sizes)
    state_index = {name: k for k, (name, _, _) in enumerate(rows)}
    derivative_of = dict(zip(derivatives, states))
    units: set = set()
    for vr, (name, row, i) in enumerate(rows):
        sv = ET.SubElement(variables, "ScalarVariable", {
            "name": name, "valueReference": str(vr), "description": row.text(i + 1),
            "causality": row.causality,
            "variability": row.variability or DEFAULT_VARIABILITY[row.causality]})
        attrs = _attributes(row, i, extras[name], units)
        if name in derivative_of:
            attrs["derivative"] = str(state_index[derivative_of[name]] + 1)
        ET.SubElement(sv, row.type, attrs)
    ET.SubElement(root, "ModelStructure")
    insert_unit_definitions(root, units)
    write_model_structure(root, variables, extras, states, derivatives)
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def _model_description_3(spec: FmuSpec, sizes: dict, token: str, default_experiment: dict) -> bytes:
    table, native_sizes = native_table(spec, sizes)
    states, derivatives = _state_names(spec, sizes)
    root = _root(spec, "3.0", ("instantiationToken", token))
    if spec.model_exchange is not None:
        ET.SubElement(root, "ModelExchange", {
            "modelIdentifier": spec.identifier, "needsCompletedIntegratorStep": "true",
            "canBeInstantiatedOnlyOncePerProcess": "false", "canGetAndSetFMUState": "true",
            "canSerializeFMUState": "true", "providesDirectionalDerivatives": "false"})
    ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": spec.identifier, "canHandleVariableCommunicationStepSize": "true",
        "canBeInstantiatedOnlyOncePerProcess": "false", "canGetAndSetFMUState": "true",
        "canSerializeFMUState": "true", "hasEventMode": "false", "providesIntermediateUpdate": "false",
        "mightReturnEarlyFromDoStep": "false"})
    _common(root, default_experiment)
    variables = ET.SubElement(root, "ModelVariables")
    extras = model_description_extras(table, native_sizes)
    rows = expand(table, native_sizes)
    ET.SubElement(variables, "Float64", name="time", valueReference=str(len(rows)),
                  causality="independent", variability="continuous", description="simulation time")
    units: set = set()
    vr_of = {}
    derivative_of = dict(zip(derivatives, states))
    for vr, (name, row, i) in enumerate(rows):
        vr_of[name] = vr
        variability = row.variability or DEFAULT_VARIABILITY[row.causality]
        if row.type != "Real" and variability == "continuous":
            variability = "discrete"            # FMI 3.0: only Float64 may be continuous
        attrs = _attributes(row, i, extras[name], units)
        if name in derivative_of:
            attrs["derivative"] = str(vr_of[derivative_of[name]])
        ET.SubElement(variables, FMI3_TYPES[row.type], {
            "name": name, "valueReference": str(vr), "description": row.text(i + 1),
            "causality": row.causality, "variability": variability, **attrs})
    structure = ET.SubElement(root, "ModelStructure")
    outputs = [name for name, row, _ in rows if row.causality == "output"]
    for name in outputs:
        deps = output_dependencies(name, extras, states)
        attrs = {"valueReference": str(vr_of[name])}
        if deps is not None:
            attrs["dependencies"] = " ".join(str(vr_of[d]) for d in deps)
        ET.SubElement(structure, "Output", attrs)
    for name in derivatives:
        ET.SubElement(structure, "ContinuousStateDerivative", valueReference=str(vr_of[name]))
    initial = set(outputs) | set(states) | set(derivatives) | {
        name for name, row, _ in rows if row.causality == "calculatedParameter"}
    for name in sorted(initial, key=vr_of.__getitem__):
        ET.SubElement(structure, "InitialUnknown", valueReference=str(vr_of[name]))
    for name, row, _ in rows:
        if row.name == "event_indicator" and spec.model_exchange is not None:
            ET.SubElement(structure, "EventIndicator", valueReference=str(vr_of[name]))
    insert_unit_definitions(root, units)
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def build_description(identifier: str, sources: tuple[str, ...]) -> bytes:
    """FMI 3.0's sources/buildDescription.xml: the C files to compile, in C99."""
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    config = ET.SubElement(root, "BuildConfiguration", modelIdentifier=identifier)
    files = ET.SubElement(config, "SourceFileSet", language="C99")
    for name in sources:
        ET.SubElement(files, "SourceFile", name=name)
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)
