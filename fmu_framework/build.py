"""Build a pythonfmu FMU from its spec: slave script, pure model package, variable table.

One function, :func:`build_fmu`, serves every FMU of the project; each FMU declares an
:class:`FmuSpec` beside its slave script (``plant_fmu/spec.py``, ``controller_fmu/spec.py``).
After pythonfmu has built the archive, its modelDescription.xml is completed from the variable
table with what pythonfmu cannot write: units and UnitDefinitions, min/max, ModelStructure
output dependencies and InitialUnknowns, version and generation tool. (pythonfmu writes the
DefaultExperiment itself, from the slave's ``default_experiment``, which the slave reads from
the build config.)

The finished FMU is written atomically (temporary file in the destination folder, then
``os.replace``), so an interrupted build never leaves a half-written ``.fmu``.
"""
from __future__ import annotations

import json
import os
import shutil
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import __version__
from .atomic import PathLike, atomic_output
from .compiler import compile_c, source_files
from .loader import load_extension
from .table import BUILD_CONFIG, model_description_extras
from .units import base_unit_attributes, number
from .wrapper import choose_wrapper

#: the framework's modules every pythonfmu FMU carries, as {file in the FMU's package: source}
RUNTIME_SOURCES = {"fmu_runtime.py": Path(__file__).with_name("runtime.py"),
                   "fmu_table.py": Path(__file__).with_name("table.py"),
                   "fmu_loader.py": Path(__file__).with_name("loader.py")}
#: build options naming a Python extension ("module:Class", importable in the host): a ground
#: law for the plant, a heading law for the controller. The pythonfmu flavour runs them (with
#: its numpy model: they have no C version); the native build refuses them.
EXTENSION_OPTIONS = ("ground_law", "heading_law")


@dataclass(frozen=True)
class FmuSpec:
    """What the build needs to know of one FMU.

    ``script``: the slave script (its class derives from ``fmu_runtime.TableSlave``);
    ``package``: the pure model package bundled beside it (it gets ``fmu_runtime.py``,
    ``fmu_table.py`` and ``fmu_loader.py``);
    ``table``: the variable table; ``sizes(n, **options)``: the table's index ranges for a snake
    of n links (and the FMU's own build options);
    ``check_links``: validates n (raises ValueError naming it) and returns it;
    ``native(package_copy, **options) -> dict``: optional, compiles what the FMU ships besides
    Python into its staged package (e.g. the plant's C kernel) and returns what it built, for
    the build config;
    ``inert``: the FMU's inert-parameter table (:class:`fmu_framework.table.Inert` rules,
    declared next to its variable table): which parameters have no effect under which settings
    (e.g. the controller's v_ref while reference_source = 1). ``run`` and ``sweep`` refuse a
    value the user gives to one of them; docs/interfaces.md prints the table. ``input_uses``:
    its input-use table (:class:`fmu_framework.table.InputUse` rules): which inputs it reads
    under which settings; a run that leaves one of them unconnected warns.

    The native flavour (fmu_framework.native_build): ``c_sources``, the C files of the model
    (its kernel and its ``fmu_model.c``; a ``.h`` of the same stem goes along), None for a model
    without one; ``c_headers(sizes) -> {file name: text}``, the headers generated for them (e.g.
    the kernel's packed layout); ``native_refusal(options) -> reason or None``, why build
    options (a Python extension) cannot go native."""

    identifier: str
    script: Path
    package: Path
    table: tuple
    sizes: Callable[[int], dict]
    check_links: Callable[[int], int]
    options: dict = field(default_factory=lambda: {"canGetAndSetFMUstate": True,
                                                   "canSerializeFMUstate": True})
    native: Callable[..., dict] | None = None
    inert: tuple = ()
    input_uses: tuple = ()
    c_sources: tuple[Path, ...] | None = None
    c_headers: Callable[[dict], dict] | None = None
    native_refusal: Callable[[dict], str | None] | None = None
    model_exchange: Any = None


def check_extensions(options: dict) -> None:
    """ValueError naming the option unless each extension option names a class the build's
    Python can import ("module:Class"): the FMU would otherwise fail only when a host
    instantiates it."""
    for key in EXTENSION_OPTIONS:
        spec = options.get(key)
        if not spec:
            continue
        try:
            found = load_extension(str(spec))
        except (ImportError, AttributeError) as exc:
            raise ValueError(f"{key}={spec!r} is invalid: {exc}") from None
        if not isinstance(found, type):
            raise ValueError(f"{key}={spec!r} is invalid: it must name a class as 'module:Class'")


def python_extension(options: dict) -> str | None:
    """Why build options cannot go native: a Python law named by an extension option."""
    named = [f"{k}={options[k]!r}" for k in EXTENSION_OPTIONS if options.get(k)]
    return f"{', '.join(named)} is Python, with no C version" if named else None


def complete_model_description(xml_bytes: bytes, extras: dict) -> bytes:
    """Return modelDescription.xml with units, min/max, dependencies and InitialUnknowns added."""
    root = ET.fromstring(xml_bytes)
    import pythonfmu  # the pythonfmu flavour's build alone needs it
    root.set("generationTool", f"snake-cosim {__version__} (pythonfmu {pythonfmu.__version__})")
    root.set("version", __version__)
    variables = _child(root, "ModelVariables")
    used_units = set()
    for sv in variables:
        extra = extras.get(sv.get("name"), {})
        real, integer = sv.find("Real"), sv.find("Integer")
        if real is not None and extra.get("unit"):
            real.set("unit", extra["unit"])
            used_units.add(extra["unit"])
        if real is not None and extra.get("start") is not None:
            real.set("start", number(extra["start"]))     # the exact double
        for element, text in ((real, number), (integer, lambda x: str(int(x)))):
            for key in ("min", "max"):
                if element is not None and extra.get(key) is not None:
                    element.set(key, text(extra[key]))
    insert_unit_definitions(root, used_units)
    write_model_structure(root, variables, extras)
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def _child(root: ET.Element, tag: str) -> ET.Element:
    """The child ``tag`` of a model description (ValueError where it has none)."""
    element = root.find(tag)
    if element is None:
        raise ValueError(f"modelDescription.xml has no <{tag}>")
    return element


def insert_unit_definitions(root: ET.Element, units: set) -> None:
    """(Re)write <UnitDefinitions> right after <CoSimulation> (the schema's order)."""
    for old in root.findall("UnitDefinitions"):
        root.remove(old)
    if units:
        unit_defs = ET.Element("UnitDefinitions")
        for unit in sorted(units):
            u = ET.SubElement(unit_defs, "Unit", name=unit)
            ET.SubElement(u, "BaseUnit", base_unit_attributes(unit))
        root.insert(list(root).index(_child(root, "CoSimulation")) + 1, unit_defs)


def write_model_structure(root: ET.Element, variables: ET.Element, extras: dict,
                          states: tuple[str, ...] = (), derivatives: tuple[str, ...] = ()) -> None:
    """<ModelStructure>: outputs with their input dependencies (``extras[name]["depends_on"]``,
    FMI names; None: not stated); with Model Exchange, the ``derivatives`` of the ``states``
    (FMI names, in the state vector's order): each output then also depends on the states (a
    state output on itself alone), the derivatives on everything (not stated). Every output,
    calculated parameter, state and derivative is an initial unknown (FMI 2.0, section 2.2.8)."""
    index = {sv.get("name", ""): k + 1 for k, sv in enumerate(variables)}
    structure = root.find("ModelStructure")
    if structure is None:
        structure = ET.SubElement(root, "ModelStructure")
    for child in list(structure):
        structure.remove(child)
    outputs = [sv.get("name", "") for sv in variables if sv.get("causality") == "output"]
    if outputs:
        node = ET.SubElement(structure, "Outputs")
        for name in outputs:
            attrs = {"index": str(index[name])}
            deps = output_dependencies(name, extras, states)
            if deps is not None:
                attrs["dependencies"] = " ".join(str(index[d]) for d in deps)
            ET.SubElement(node, "Unknown", attrs)
    if derivatives:
        node = ET.SubElement(structure, "Derivatives")
        for name in derivatives:
            ET.SubElement(node, "Unknown", index=str(index[name]))
    calculated = [sv.get("name", "") for sv in variables if sv.get("causality") == "calculatedParameter"]
    initial = set(outputs) | set(calculated) | set(states) | set(derivatives)
    if initial:
        node = ET.SubElement(structure, "InitialUnknowns")
        for name in sorted(initial, key=index.__getitem__):
            ET.SubElement(node, "Unknown", index=str(index[name]))


def output_dependencies(name: str, extras: dict, states: tuple[str, ...]) -> list[str] | None:
    """The knowns an output depends on: its inputs (the table's ``depends_on``; None: not
    stated, so all), and with Model Exchange the continuous states (a state output: itself)."""
    deps = extras.get(name, {}).get("depends_on")
    if deps is None or not states:
        return deps
    return [*deps, name] if name in states else [*deps, *states]


def build_fmu(spec: FmuSpec, dest: PathLike, n_links: int, default_experiment: dict,
              **options: Any) -> Path:
    """Build ``dest`` (an .fmu) for a snake of ``n_links`` links; ``default_experiment``:
    {"start_time", "stop_time", "step_size"} written into the FMU's DefaultExperiment;
    ``options``: ``wrapper`` (fmu_framework.wrapper: "auto", "patched" or "pythonfmu"), and the
    build-time sizes and choices the spec takes (e.g. patches, pegs, kernel)."""
    wrapper = options.pop("wrapper", "auto")
    check_extensions(options)
    n = spec.check_links(n_links)
    sizes = spec.sizes(n, **options)
    library, wrapper_record = choose_wrapper(wrapper)
    _forget_modules(spec)         # pythonfmu imports the staged copy by name: no stale module
    staging = Path(tempfile.mkdtemp(prefix="snake_fmu_"))
    try:
        return _build(spec, Path(dest), n, sizes, default_experiment, options, library,
                      wrapper_record, staging)
    finally:
        # nor leave the staged one behind: an FMU of this identifier instantiated later in this
        # process would import it instead of its own (pythonfmu imports by module name). Only
        # the modules imported from the staging folder: those of live FMU instances stay.
        _forget_modules(spec, inside=staging)
        shutil.rmtree(staging, ignore_errors=True)


def pythonfmu_builder() -> Any:
    """pythonfmu's FmuBuilder, from a pythonfmu that has its binaries. A pythonfmu FMU carries a
    copy of the package in its resources, and its wrapper puts that folder on sys.path when it
    is loaded: in a process that loaded one before pythonfmu itself was imported, ``import
    pythonfmu`` finds the FMU's copy, which has no binaries, and every FMU built from it would
    have none. Refused, naming where it came from."""
    import pythonfmu.builder as builder
    binaries = Path(builder.__file__).parent / "resources" / "binaries"
    if not any(binaries.rglob("*.so")) and not any(binaries.rglob("*.dll")):
        raise RuntimeError(f"pythonfmu was imported from {str(binaries.parents[1])!r}, a copy without its "
                           "binaries (a pythonfmu FMU's resources, put on sys.path when that FMU was loaded "
                           "in this process): import pythonfmu before loading FMUs, or build in a new process")
    return builder.FmuBuilder


def _forget_modules(spec: FmuSpec, inside: Path | None = None):
    for name in [k for k in sys.modules if k.split(".")[0] in (spec.package.name, spec.script.stem)]:
        where = getattr(sys.modules[name], "__file__", None) or ""
        if inside is None or where.startswith(str(inside)):
            del sys.modules[name]


def _build(spec: FmuSpec, dest: Path, n: int, sizes: dict, default_experiment: dict, options,
           library, wrapper_record, tmp: Path) -> Path:
    dest.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tmp) / "staging"
    package_copy = staging / spec.package.name
    shutil.copytree(spec.package, package_copy, ignore=shutil.ignore_patterns("__pycache__"))
    for name, source in RUNTIME_SOURCES.items():
        shutil.copy2(source, package_copy / name)
    shutil.copy2(spec.script, staging / spec.script.name)
    config = {"sizes": sizes, "default_experiment": default_experiment, "version": __version__,
              "wrapper": wrapper_record,
              "extensions": {k: options[k] for k in EXTENSION_OPTIONS if options.get(k)}}
    if spec.native is not None:
        config["native"] = spec.native(package_copy, **options)
    (staging / BUILD_CONFIG).write_text(json.dumps(config))
    raw = Path(tmp) / "raw.fmu"
    FmuBuilder = pythonfmu_builder()
    FmuBuilder.build_FMU(staging / spec.script.name, dest=raw,
                         project_files=[package_copy, staging / BUILD_CONFIG], **spec.options)
    extras = model_description_extras(spec.table, sizes)
    with atomic_output(dest) as partial:
        with zipfile.ZipFile(raw) as zin, zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zout:
            patched = None if library is None else \
                f"binaries/{wrapper_record['platform']}/{spec.identifier}.so"
            for item in zin.infolist():
                data = zin.read(item.filename)
                if item.filename == "modelDescription.xml":
                    data = complete_model_description(data, extras)
                elif item.filename == patched:
                    data = Path(library).read_bytes()      # the patched wrapper (wrapper.py)
                zout.writestr(item.filename, data)
    return dest


def compile_library(source: str | os.PathLike, dest: str | os.PathLike, cc: str | None = None,
                    headers: dict[str, str] | None = None) -> Any:
    """The C kernel ``source`` (with the ``.h`` of its stem and the generated ``headers``
    {file name: text} it includes) as the shared library ``dest``: compiled for the purpose
    "kernel" by the one compile path (fmu_framework.compiler, cached by content) with the
    system C compiler (``cc``, else $CC, else ``cc``), then copied to ``dest``."""
    source = Path(source)
    library = compile_c(source_files(source, **(headers or {})), [source.name], Path(dest).name, "kernel",
                        cc=cc, what=source.name)
    shutil.copyfile(library, dest)
    return dest
