"""Build a pythonfmu FMU from a slave script + its pure model package, then complete its
modelDescription.xml with what pythonfmu cannot write (units, min/max, ModelStructure
dependencies and InitialUnknowns, DefaultExperiment, generation tool).

The finished FMU is written atomically (temporary file in the destination folder, then
``os.replace``), so an interrupted build never leaves a half-written ``.fmu``.
"""
from __future__ import annotations

import importlib.util
import json
import shutil
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pythonfmu
from pythonfmu.builder import FmuBuilder

from . import __version__
from .atomic import atomic_output

RUNTIME_SOURCE = Path(__file__).with_name("fmu_runtime.py")

#: SI base-unit exponents of every unit the FMUs use (FMI 2.0 <BaseUnit>).
UNITS = {
    "m": {"m": 1}, "rad": {"rad": 1}, "s": {"s": 1}, "kg": {"kg": 1},
    "N.m": {"kg": 1, "m": 2, "s": -2}, "W": {"kg": 1, "m": 2, "s": -3},
    "1/s": {"s": -1}, "m/s": {"m": 1, "s": -1}, "rad/s": {"rad": 1, "s": -1},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "N.m/(rad.s)": {"kg": 1, "m": 2, "s": -3, "rad": -1},
    "s-1.m-1": {"s": -1, "m": -1}, "rad.s-1/(m.s-1)": {"rad": 1, "m": -1},
    "1": {},
}


def _load_slave_extras(script: Path, package: str, staging: Path):
    """Instantiate the slave as pythonfmu does at build time and return its ``xml_extras``."""
    for name in [k for k in sys.modules if k == package or k.startswith(package + ".")]:
        del sys.modules[name]
    sys.path.insert(0, str(staging))
    try:
        spec = importlib.util.spec_from_file_location(script.stem, staging / script.name)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        slave = getattr(module, script.stem)(instance_name="build", resources=str(staging))
    finally:
        sys.path.remove(str(staging))
    return slave.xml_extras


def _fmt(x) -> str:
    return f"{x:.16g}"


def complete_model_description(xml_bytes: bytes, extras: dict, *, default_experiment: dict,
                               description: str | None = None) -> bytes:
    """Return modelDescription.xml with units, min/max, dependencies and InitialUnknowns added."""
    root = ET.fromstring(xml_bytes)
    root.set("generationTool", f"snake-cosim {__version__} (pythonfmu {pythonfmu.__version__})")
    root.set("version", __version__)
    if description:
        root.set("description", description)
    variables = root.find("ModelVariables")
    index = {sv.get("name"): k + 1 for k, sv in enumerate(variables)}
    used_units = set()
    for sv in variables:
        extra = extras.get(sv.get("name"), {})
        real = sv.find("Real")
        if real is None:
            continue
        if extra.get("unit"):
            real.set("unit", extra["unit"])
            used_units.add(extra["unit"])
        for key in ("min", "max"):
            if extra.get(key) is not None:
                real.set(key, _fmt(extra[key]))
    # UnitDefinitions must come before LogCategories / DefaultExperiment / ModelVariables.
    for old in root.findall("UnitDefinitions") + root.findall("DefaultExperiment"):
        root.remove(old)
    position = list(root).index(root.find("CoSimulation")) + 1
    if used_units:
        unit_defs = ET.Element("UnitDefinitions")
        for unit in sorted(used_units):
            u = ET.SubElement(unit_defs, "Unit", name=unit)
            ET.SubElement(u, "BaseUnit", {k: str(v) for k, v in UNITS[unit].items()})
        root.insert(position, unit_defs)
    experiment = ET.Element("DefaultExperiment", {k: _fmt(v) for k, v in default_experiment.items()})
    root.insert(list(root).index(variables), experiment)
    # ModelStructure: outputs with their input dependencies; every output is an initial unknown.
    structure = root.find("ModelStructure")
    for child in list(structure):
        structure.remove(child)
    outputs = [sv for sv in variables if sv.get("causality") == "output"]
    if outputs:
        node = ET.SubElement(structure, "Outputs")
        for sv in outputs:
            attrs = {"index": str(index[sv.get("name")])}
            deps = extras.get(sv.get("name"), {}).get("depends_on")
            if deps is not None:
                attrs["dependencies"] = " ".join(str(index[d]) for d in deps)
            ET.SubElement(node, "Unknown", attrs)
        node = ET.SubElement(structure, "InitialUnknowns")
        for sv in outputs:
            ET.SubElement(node, "Unknown", index=str(index[sv.get("name")]))
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def build_fmu(script: Path, package_dir: Path, dest: Path, *, config_name: str, config: dict,
              default_experiment: dict, **options) -> Path:
    """Build ``dest`` (an .fmu) from ``script`` (slave class named like the file) and the pure
    model package ``package_dir``; ``config`` is bundled as ``resources/<config_name>``."""
    script, package_dir, dest = Path(script), Path(package_dir), Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="snake_fmu_") as tmp:
        staging = Path(tmp) / "staging"
        package_copy = staging / package_dir.name
        shutil.copytree(package_dir, package_copy, ignore=shutil.ignore_patterns("__pycache__"))
        shutil.copy2(RUNTIME_SOURCE, package_copy / "fmu_runtime.py")
        shutil.copy2(script, staging / script.name)
        (staging / config_name).write_text(json.dumps({**config, "version": __version__}))
        raw = Path(tmp) / "raw.fmu"
        FmuBuilder.build_FMU(staging / script.name, dest=raw,
                             project_files=[package_copy, staging / config_name], **options)
        extras = _load_slave_extras(script, package_dir.name, staging)
        with atomic_output(dest) as partial:
            with zipfile.ZipFile(raw) as zin, zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zout:
                for item in zin.infolist():
                    data = zin.read(item.filename)
                    if item.filename == "modelDescription.xml":
                        data = complete_model_description(
                            data, extras, default_experiment=default_experiment)
                    zout.writestr(item.filename, data)
    return dest
