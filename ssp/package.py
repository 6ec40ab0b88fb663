"""Generate the SSP 1.0 packages (``system.ssp``, ``path_following.ssp``) from the declarations
in :mod:`ssp.wiring` and the FMUs.

Archive layout::

    SystemStructure.ssd                 the system, binding the default parameter set
    <set>.ssd                           the same system binding another set (an SSP variant)
    resources/<Identifier>.fmu          the FMUs
    resources/<set>_<component>.ssv     one ParameterSet per scenario and component

Parameter sets: ``SystemStructure.ssd`` binds exactly one set per component, the default (the
system's first), so every SSP tool runs the same thing from it; each other set is an SSP 1.0
variant ``<set>.ssd`` at the archive's root binding that set alone; the ``.ssv`` files stay
under ``resources/`` for tools that take a set by its files. The SSDs carry DefaultExperiment
and the communication step, also as the OSP annotation libcosim reads.
"""
from __future__ import annotations

import os
import zipfile
from pathlib import Path
from typing import Any

from fmpy import read_model_description
from lxml import etree

from fmu_framework.atomic import atomic_output
from fmu_framework.units import base_unit_attributes, number

from . import wiring
from .namespaces import NS, OMS, OSP, SSC, SSD, SSV, value_text  # noqa: F401  (re-exported)

#: an FMI 3.0 type as SSP 1.0 names it (its connectors and .ssv values know Real and Integer)
SSP_TYPES = {"Float64": "Real", "Float32": "Real", "Int32": "Integer"}

def fmu_connectors(md: Any) -> list:
    """(name, kind, type, unit) for every input and output of a model description."""
    out = []
    for v in md.modelVariables:
        if v.causality in ("input", "output"):
            out.append((v.name, v.causality, SSP_TYPES.get(v.type, v.type), v.unit))
    return out


def n_links_of(plant_md: Any) -> int:
    """The link count of a plant FMU, from its model description."""
    return 1 + sum(1 for v in plant_md.modelVariables
                   if v.causality == "input" and v.name.startswith("u["))


def _value_element(parent, ns, vtype, value):
    etree.SubElement(parent, f"{ns}{vtype}", {"value": value_text(vtype, value)})


def parameter_set_xml(name: str, values: dict, md: Any) -> bytes:
    """One ssv file: the ParameterSet ``name`` for the component described by ``md``."""
    variables = {v.name: v for v in md.modelVariables}
    root = etree.Element(f"{SSV}ParameterSet", nsmap={"ssv": NS["ssv"], "ssc": NS["ssc"]},
                         version="1.0", name=name)
    params = etree.SubElement(root, f"{SSV}Parameters")
    for var_name, value in values.items():
        var = variables.get(var_name)
        if var is None or var.causality != "parameter":
            raise KeyError(f"parameter set {name!r}: {md.modelName} has no parameter {var_name!r}")
        p = etree.SubElement(params, f"{SSV}Parameter", name=var_name)
        _value_element(p, SSV, SSP_TYPES.get(var.type, var.type), value)
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def _omsimulator_annotation(system_element, step_size):
    """OMSimulator's C++ importer (its CLI) needs the system's master in its own annotation (an
    SSP vendor annotation, which other tools ignore): without it, `[NewSystem] internal error`."""
    annotations = etree.SubElement(system_element, f"{SSD}Annotations")
    ann = etree.SubElement(annotations, f"{SSC}Annotation", type="org.openmodelica")
    oms = etree.SubElement(ann, f"{OMS}Annotations", nsmap={"oms": NS["oms"]})
    info = etree.SubElement(oms, f"{OMS}SimulationInformation")
    etree.SubElement(info, f"{OMS}FixedStepMaster", description="oms-ma", stepSize=number(step_size),
                     absoluteTolerance="0.0001", relativeTolerance="0.0001")


def _variant_name(system: wiring.System, parameter_set: str) -> str:
    """The SSD's name: the system's for the default set, ``<system>_<set>`` for a variant
    (SSP tools that list variants, e.g. OMSimulator, need them named apart)."""
    return system.name if parameter_set == next(iter(system.parameter_sets)) else f"{system.name}_{parameter_set}"


def system_structure_xml(mds: dict, n_links: int, step_size: float,
                         system: wiring.System = wiring.SNAKE_ROBOT, parameter_set: str | None = None) -> bytes:
    """An SSD of ``system`` binding exactly one parameter set per component: ``parameter_set``
    (default: the system's first, for SystemStructure.ssd; another for its variant
    ``<set>.ssd``). Each component declares its outputs and the inputs the system connects (an
    input left unconnected keeps its start value, as in the FMU)."""
    parameter_set = parameter_set or next(iter(system.parameter_sets))
    root = etree.Element(f"{SSD}SystemStructureDescription",
                         nsmap={"ssd": NS["ssd"], "ssc": NS["ssc"], "ssv": NS["ssv"], "osp": NS["osp"]},
                         version="1.0", name=_variant_name(system, parameter_set),
                         generationTool="snake-cosim ssp.package")
    root_system = etree.SubElement(root, f"{SSD}System", name=system.name,
                                   description=system.description)
    elements = etree.SubElement(root_system, f"{SSD}Elements")
    wires = system.connections(n_links)
    fed = {(w.end_element, w.end_connector) for w in wires}
    units = set()
    for comp, spec in system.components.items():
        md = mds[comp]
        c = etree.SubElement(elements, f"{SSD}Component", name=comp,
                             type="application/x-fmu-sharedlibrary",
                             source=f"resources/{spec.identifier}.fmu")
        conns = etree.SubElement(c, f"{SSD}Connectors")
        for name, kind, vtype, unit in fmu_connectors(md):
            if kind == "input" and (comp, name) not in fed:
                continue
            con = etree.SubElement(conns, f"{SSD}Connector", name=name, kind=kind)
            attrs = {"unit": unit} if unit else {}
            etree.SubElement(con, f"{SSC}{vtype}", attrs)
            if unit:
                units.add(unit)
        bindings = etree.SubElement(c, f"{SSD}ParameterBindings")
        for set_name in (parameter_set,):
            etree.SubElement(bindings, f"{SSD}ParameterBinding",
                             type="application/x-ssp-parameter-set",
                             source=f"resources/{set_name}_{comp}.ssv")
    connections = etree.SubElement(root_system, f"{SSD}Connections")
    for w in wires:
        etree.SubElement(connections, f"{SSD}Connection", startElement=w.start_element,
                         startConnector=w.start_connector, endElement=w.end_element,
                         endConnector=w.end_connector)
    _omsimulator_annotation(root_system, step_size)
    # ssd:Units (after System, before DefaultExperiment)
    if units:
        units_el = etree.SubElement(root, f"{SSD}Units")
        for unit in sorted(units):
            u = etree.SubElement(units_el, f"{SSC}Unit", name=unit)
            etree.SubElement(u, f"{SSC}BaseUnit", base_unit_attributes(unit))
    exp = etree.SubElement(root, f"{SSD}DefaultExperiment", startTime=number(wiring.START_TIME),
                           stopTime=number(system.stop_time))
    annotations = etree.SubElement(exp, f"{SSD}Annotations")
    ann = etree.SubElement(annotations, f"{SSC}Annotation", type="com.opensimulationplatform")
    algo = etree.SubElement(ann, f"{OSP}Algorithm")
    etree.SubElement(algo, f"{OSP}FixedStepAlgorithm", baseStepSize=number(step_size))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def build_system_ssp(fmus: dict, dest: str | os.PathLike = "build/system.ssp",
                     system: wiring.System = wiring.SNAKE_ROBOT, step_size: float = wiring.STEP_SIZE,
                     container_fmu: str | os.PathLike | None = None) -> Path:
    """Write the SSP archive of ``system`` from ``fmus`` ({component: .fmu path}) atomically and
    return its path.

    With ``container_fmu``, its entries (modelDescription.xml, binaries/, resources/) are added
    at the archive root too, so that FMU tools (``fmpy simulate``) can run the archive as one
    FMU; SSP tools ignore those extra root entries."""
    fmus = {comp: Path(fmus[comp]) for comp in system.components}
    mds = {comp: read_model_description(str(path)) for comp, path in fmus.items()}
    for comp, spec in system.components.items():
        got = mds[comp].coSimulation.modelIdentifier
        if got != spec.identifier:
            raise ValueError(f"{fmus[comp]} has modelIdentifier {got!r}, expected "
                             f"{spec.identifier!r}")
    n = n_links_of(mds["plant"])
    dest = Path(dest)
    with atomic_output(dest) as partial, zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as z:
        default, *variants = system.parameter_sets
        z.writestr("SystemStructure.ssd", system_structure_xml(mds, n, step_size, system, default))
        for set_name in variants:                 # SSP 1.0 variants: further .ssd at the root
            z.writestr(f"{set_name}.ssd", system_structure_xml(mds, n, step_size, system, set_name))
        for comp, spec in system.components.items():
            z.write(fmus[comp], f"resources/{spec.identifier}.fmu")
        for set_name in system.parameter_sets:
            for comp, values in system.parameter_set_values(set_name, n).items():
                z.writestr(f"resources/{set_name}_{comp}.ssv",
                           parameter_set_xml(set_name, values, mds[comp]))
        if container_fmu is not None:
            with zipfile.ZipFile(container_fmu) as zc:
                taken = set(z.namelist())
                for item in zc.infolist():
                    if item.filename in taken:
                        raise ValueError(f"container entry {item.filename!r} clashes with the SSP")
                    z.writestr(item, zc.read(item.filename))
    return dest
