"""Reading a system: an SSP 1.0 archive as the project master runs it.

``fmpy.ssp.ssd.read_ssd`` (schema-validated) gives components, connectors, connections and
parameter bindings; the SSD's DefaultExperiment and the OSP ``FixedStepAlgorithm`` step size are
read here (fmpy's reader skips them).
"""
from __future__ import annotations

import functools
import hashlib
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from fmpy.ssp.ssd import read_ssd
from lxml import etree

from fmu_framework.numbers import read_number
from ssp.namespaces import NS

from .records import check_input_file
from .values import as_number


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
    #: {(set name, variable): unit} of the values whose .ssv gives a unit
    parameter_units: dict = field(default_factory=dict)


@dataclass(frozen=True)
class VariableInfo:
    """One variable of a component's FMU, as its model description declares it."""
    name: str
    causality: str
    type: str
    unit: str | None = None
    start: str | None = None
    min: float | None = None
    max: float | None = None


#: run settings a variant or a set of start values may carry besides variables
RUN_KEYS = ("step_size", "stop_time")


@dataclass
class SystemInfo:
    """An SSP archive as the project runs it, read once per content (:func:`cached_system`):
    components and their connectors, connections, parameter sets, experiment, and - read from
    the FMUs when first asked - every variable with causality, type, unit, start and bounds.
    It resolves the names users give (:meth:`resolve`), for every command alike."""
    path: Path
    components: dict
    connections: list  # [(start element, start connector, end element, end connector)]
    experiment: Experiment
    parameter_set_names: list = field(default_factory=list)
    #: {(component, connector): (SSP type, unit or None)} as SystemStructure.ssd declares them
    connector_types: dict = field(default_factory=dict, repr=False, compare=False)
    _variables: dict | None = field(default=None, repr=False, compare=False)
    _set_values: dict = field(default_factory=dict, repr=False, compare=False)
    _units: dict | None = field(default=None, repr=False, compare=False)
    _parameter_types: dict | None = field(default=None, repr=False, compare=False)
    _resolved: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def default_set(self) -> str | None:
        """The parameter set SystemStructure.ssd binds (the first)."""
        return self.parameter_set_names[0] if self.parameter_set_names else None

    @property
    def variables(self) -> dict[str, dict[str, VariableInfo]]:
        """{component: {variable: VariableInfo}} from the FMUs' model descriptions."""
        if self._variables is None:
            found = _read_variables(self.path, self.components)
            _check_connectors(self, found)
            self._variables = found
        return self._variables

    def parameter_types(self) -> dict[str, dict[str, str]]:
        """{component: {parameter: FMI type}} (built once: every variant's names are resolved
        against it; read it, do not modify it)."""
        if self._parameter_types is None:
            self._parameter_types = {c: {n: v.type for n, v in vs.items() if v.causality == "parameter"}
                                     for c, vs in self.variables.items()}
        return self._parameter_types

    def units(self) -> dict[str, str]:
        """{"component.connector": unit} of every connector with a unit (built once: every run's
        metadata asks; a copy, so the caller may change it)."""
        if self._units is None:
            found = {f"{c}.{name}": self.variables[c][name].unit for c, info in self.components.items()
                     for name, _ in info.connectors if name in self.variables[c]}
            self._units = {name: unit for name, unit in found.items() if unit}
        return dict(self._units)

    def set_values(self, parameter_set: str) -> dict[str, str]:
        """{"component.variable": value text} of a parameter set (built once per set: a sweep
        asks for it at every variant; read it, do not modify it)."""
        if parameter_set not in self._set_values:
            self._set_values[parameter_set] = {
                f"{comp}.{name}": value for comp, info in self.components.items()
                for name, _typ, value in info.parameter_sets.get(parameter_set, [])}
        return self._set_values[parameter_set]

    def declared(self, component: str, variable: str) -> VariableInfo | None:
        """The variable as its FMU declares it, or None (also where an FMU cannot be read:
        loading it says why)."""
        try:
            return self.variables.get(component, {}).get(variable)
        except Exception:
            return None

    def value_of(self, parameter_set: str | None, values: dict, name: str,
                 default: float | None = None) -> float | None:
        """``component.variable`` as a run uses it: ``values``' (the user's), else the set's,
        else the FMU's start, else ``default``; as a number (Booleans 0/1), ``default`` where it
        is none."""
        value = values.get(name)
        if value is None and parameter_set:
            value = self.set_values(parameter_set).get(name)
        if value is None:
            info = self.declared(*name.partition(".")[::2])
            value = None if info is None else info.start
        number = None if value is None else as_number(value)
        return default if number is None else number

    def resolved(self, parameter_set: str | None, values: dict) -> dict:
        """{component: {parameter: [value, source]}}: every parameter of every FMU as a run with
        ``values`` (the user's, "component.variable" -> value) on ``parameter_set`` uses it, and
        where it came from: "override" (the user's), "set" (the parameter set's) or "default"
        (the FMU's start). Values as numbers (Booleans 1/0), the text where not a number. The
        set's resolution is made once per set; a run's values are applied to a copy of it."""
        if parameter_set not in self._resolved:
            chosen = self.set_values(parameter_set) if parameter_set else {}
            self._resolved[parameter_set] = {
                comp: {name: _resolved_value(chosen[f"{comp}.{name}"], "set") if f"{comp}.{name}" in chosen
                       else _resolved_value(info.start, "default")
                       for name, info in variables.items() if info.causality == "parameter"}
                for comp, variables in self.variables.items()}
        found = {comp: dict(names) for comp, names in self._resolved[parameter_set].items()}
        for key, text in values.items():
            comp, _, name = key.partition(".")
            if name in found.get(comp, {}):
                found[comp][name] = _resolved_value(text, "override")
        return found

    def resolve(self, values: dict, unknown: str = "refuse") -> dict:
        """Names users give resolved to ``component.variable``: an index-less per-link name means
        every link, a bare name one that exactly one component has; a parameter given twice
        under two names is refused. ``unknown``: "refuse" (ValueError naming the key) or "pass"
        (kept as given: the master says what is wrong with it, e.g. an input)."""
        params = self.parameter_types()
        out: dict[str, object] = {}
        given_as: dict[str, str] = {}
        for key, value in values.items():
            if key in RUN_KEYS:
                out[key] = float(value)
                continue
            resolved = _candidates(key, params)
            if len(resolved) != 1:
                if unknown == "pass" and not resolved:
                    resolved = [[tuple(key.split(".", 1)) if "." in key else ("", key)]]
                else:
                    where = "several components have it" if resolved else "no such parameter"
                    raise ValueError(f"parameter {key!r}: {where} (components: {', '.join(params)})")
            for comp, var in resolved[0]:
                name = f"{comp}.{var}" if comp else var
                if name in out:
                    raise ValueError(f"parameter {key}={value!r} sets {name} again (given already as "
                                     f"{given_as[name]}={values[given_as[name]]!r}): give it once")
                out[name], given_as[name] = value, key
        return out


def _candidates(key, params):
    """Every resolution of ``key``: one list of (component, variable) per component that has it."""
    if "." in key:
        comp, var = key.split(".", 1)
        pairs = [(comp, var)] if comp in params else []
    else:
        pairs = [(c, key) for c in params]
    resolved = []
    for comp, var in pairs:
        if var in params[comp]:
            resolved.append([(comp, var)])
        else:
            indexed = [v for v in params[comp] if v.startswith(var + "[")]
            if indexed:
                resolved.append([(comp, v) for v in indexed])
    return resolved


def _read_variables(path, components) -> dict:
    """{component: {name: VariableInfo}} from the model descriptions of the archive's FMUs."""
    import os
    import tempfile

    from fmpy import read_model_description

    from .instance import FMI2_TYPE_NAMES
    out = {}
    with zipfile.ZipFile(path) as z, tempfile.TemporaryDirectory() as tmp:
        for comp, info in components.items():
            fmu = os.path.join(tmp, f"{comp}.fmu")
            with open(fmu, "wb") as f:
                f.write(z.read(info.source))
            md = read_model_description(fmu)
            out[comp] = {v.name: VariableInfo(v.name, v.causality, FMI2_TYPE_NAMES.get(v.type, v.type), v.unit, v.start,
                                              _float(v.min), _float(v.max))
                         for v in md.modelVariables}
    return out


def _float(x):
    """A model description's min or max (xs:double: blanks around it are collapsed)."""
    return None if x is None else read_number(x.strip() if isinstance(x, str) else x)


def _resolved_value(text, source: str) -> list:
    """[value, source] of SystemInfo.resolved: a number where the text is one."""
    number = as_number(text)
    return [text if number is None else number, source]


def as_system(system_or_path: SystemInfo | str | os.PathLike) -> SystemInfo:
    """A SystemInfo as given, or the cached one of an archive's path."""
    return system_or_path if isinstance(system_or_path, SystemInfo) else cached_system(system_or_path)


def cached_system(path: str | os.PathLike) -> SystemInfo:
    """:func:`read_system`, once per process for each archive content (the SSD's schema
    validation is the costly part): an archive rebuilt at the same path is read again. The
    SystemInfo returned is shared: read it, do not modify it."""
    check_input_file(path, "SSP file")    # before its bytes are read: a FIFO would block
    try:
        key = archive_key(path)
    except OSError:
        return read_system(path)          # its error names the path
    return _cached_system(key, str(path))


def archive_key(path: str | os.PathLike) -> tuple:
    """(resolved path, content digest): what tells one archive from another. A rebuilt archive
    gets a new key even with the same size and modification time."""
    real = os.path.realpath(path)
    return real, _digest_of(real)


def archive_digest(path: str | os.PathLike) -> str:
    """SHA-256 of the archive's bytes (hex). Computed again only when the file's inode, size or
    modification time changed since the last call for that path."""
    return _digest_of(os.path.realpath(path))


def _digest_of(real: str) -> str:
    st = os.stat(real)
    stamp = (real, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)
    digest = _digests.get(stamp)
    if digest is None:
        h = hashlib.sha256()
        with open(real, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
        digest = h.hexdigest()
        if len(_digests) > 64:
            _digests.clear()
        _digests[stamp] = digest
    return digest


_digests: dict = {}


@functools.lru_cache(maxsize=16)
def _cached_system(_key, path) -> SystemInfo:
    return read_system(path)


def read_system(path: str | os.PathLike) -> SystemInfo:
    """Read and validate an SSP archive: what the master needs to run it."""
    path = Path(path)
    ssd = _read_ssd(path)
    with zipfile.ZipFile(path) as z:
        names = set(z.namelist())
        root = etree.fromstring(z.read("SystemStructure.ssd"))
    components, set_names = {}, []
    for element in ssd.system.elements:
        if element.source not in names:
            raise ValueError(f"component {element.name!r}: its FMU {element.source!r} is "
                             f"missing from {str(path)!r}")
        sets = {ps.name: [(p.name, p.type, p.value) for p in ps.parameters]
                for binding in element.parameterBindings for ps in binding.parameterValues}
        units = {(ps.name, p.name): p.unit for binding in element.parameterBindings
                 for ps in binding.parameterValues for p in ps.parameters if getattr(p, "unit", None)}
        set_names += [name for name in sets if name not in set_names]
        components[element.name] = ComponentInfo(
            element.name, element.source, [(c.name, c.kind) for c in element.connectors], sets, units)
    for name in _variant_sets(path, names, components):
        if name not in set_names:
            set_names.append(name)
    connections = [_checked_connection(c, components) for c in ssd.system.connections]
    _check_inputs_fed_once(path, connections)
    return SystemInfo(path, components, connections, _experiment(root, path), set_names,
                      connector_types=_connector_types(root))


def _variant_sets(path: Path, names: set, components: dict) -> list:
    """The parameter sets the archive's SSP variants (``<set>.ssd`` at its root besides
    SystemStructure.ssd) bind, added to ``components``; their names in archive order."""
    from fmpy.ssp.ssd import read_ssv
    found = []
    with zipfile.ZipFile(path) as z:
        variants = [n for n in z.namelist() if n.endswith(".ssd") and "/" not in n
                    and n != "SystemStructure.ssd"]
        for variant in variants:
            root = etree.fromstring(z.read(variant))
            for comp in root.iterfind(".//ssd:Component", NS):
                info = components.get(comp.get("name"))
                for binding in comp.iterfind("ssd:ParameterBindings/ssd:ParameterBinding", NS):
                    source = binding.get("source")
                    if info is None or source not in names:
                        raise ValueError(f"{str(path)!r}: {variant} binds {source!r} of component "
                                         f"{comp.get('name')!r}, which the archive lacks")
                    ps = read_ssv(str(path), resource=source)
                    info.parameter_sets[ps.name] = [(p.name, p.type, p.value) for p in ps.parameters]
                    info.parameter_units.update({(ps.name, p.name): p.unit for p in ps.parameters
                                                 if getattr(p, "unit", None)})
                    found.append(ps.name)
    return list(dict.fromkeys(found))


def _read_ssd(path: Path):
    """fmpy's schema-validated reading, its failures told as what is wrong with which file."""
    check_input_file(path, "SSP file")
    if not zipfile.is_zipfile(path):
        raise ValueError(f"{str(path)!r} is not an SSP archive (not a zip file)")
    with zipfile.ZipFile(path) as z:
        names = set(z.namelist())
        if "SystemStructure.ssd" not in names:
            raise ValueError(f"{str(path)!r} has no SystemStructure.ssd at its root")
        try:
            root = etree.fromstring(z.read("SystemStructure.ssd"))
        except etree.XMLSyntaxError as exc:
            raise ValueError(f"{str(path)!r}: SystemStructure.ssd is not well-formed XML: {exc}") from None
    for binding in root.iterfind(".//ssd:ParameterBinding", NS):
        source = binding.get("source")
        if source and source not in names:
            raise ValueError(f"{str(path)!r}: SystemStructure.ssd binds {source!r}, which is missing "
                             "from the archive")
    try:
        return read_ssd(str(path))
    except Exception as exc:
        raise ValueError(f"{str(path)!r}: {_which_file_is_invalid(path, exc)}") from None


def _check_inputs_fed_once(path, connections) -> None:
    """ValueError where two connections feed one input (SSP 1.0: one connection per input), or
    one connection is given twice."""
    fed: dict = {}
    for start, start_connector, end, end_connector in connections:
        source, first = f"{start}.{start_connector}", fed.get((end, end_connector))
        if first == source:
            raise ValueError(f"{str(path)!r}: the connection {source} -> {end}.{end_connector} is given twice")
        if first is not None:
            raise ValueError(f"{str(path)!r}: input {end}.{end_connector} is fed by two connections, from "
                             f"{first} and from {source}: an input takes one connection")
        fed[(end, end_connector)] = source


def _connector_types(root) -> dict:
    """{(component, connector): (type, unit)} of the system's connectors that declare a type
    (ssc:Real, ssc:Integer, ssc:Boolean, ssc:String, ssc:Enumeration)."""
    out = {}
    for comp in root.iterfind("ssd:System/ssd:Elements/ssd:Component", NS):
        for connector in comp.iterfind("ssd:Connectors/ssd:Connector", NS):
            typed = next((child for child in connector if isinstance(child.tag, str)
                          and child.tag.startswith(f"{{{NS['ssc']}}}")), None)
            if typed is not None:
                out[(comp.get("name"), connector.get("name"))] = (etree.QName(typed).localname, typed.get("unit"))
    return out


def _check_connectors(system: SystemInfo, variables: dict) -> None:
    """ValueError where a connector's declared type or unit is not its FMU variable's, a set's
    value is given in another unit than its variable's, or a connection joins two types (this
    master converts no unit: it refuses what would need one)."""
    for (comp, name), (kind, unit) in system.connector_types.items():
        var = variables.get(comp, {}).get(name)
        if var is None:
            raise ValueError(f"{str(system.path)!r}: connector {comp}.{name} names no variable of its FMU")
        if var.type != kind:              # _read_variables names the types as FMI 2.0 and SSP 1.0 do
            raise ValueError(f"{str(system.path)!r}: connector {comp}.{name} is declared {kind}, its FMU "
                             f"variable is {var.type}")
        if unit is not None and var.unit is not None and unit != var.unit:
            raise ValueError(f"{str(system.path)!r}: connector {comp}.{name} is declared in {unit!r}, its "
                             f"FMU variable in {var.unit!r}: give the FMU's unit (this master converts none)")
    for comp, info in system.components.items():
        for (set_name, name), unit in info.parameter_units.items():
            var = variables.get(comp, {}).get(name)
            if var is not None and var.unit is not None and unit != var.unit:
                raise ValueError(f"{str(system.path)!r}: the set {set_name!r} gives {comp}.{name} in {unit!r}, "
                                 f"its FMU variable is in {var.unit!r}: give the FMU's unit (this master "
                                 "converts none)")
    for start, start_connector, end, end_connector in system.connections:
        a, b = variables.get(start, {}).get(start_connector), variables.get(end, {}).get(end_connector)
        if a is not None and b is not None and a.type != b.type:
            raise ValueError(f"{str(system.path)!r}: the connection {start}.{start_connector} -> {end}."
                             f"{end_connector} joins a {a.type} to a {b.type}")


def _checked_connection(c, components) -> tuple:
    """(start element, start connector, end element, end connector), both ends declared."""
    for elem, conn, kind in ((c.startElement, c.startConnector, "output"),
                             (c.endElement, c.endConnector, "input")):
        where = f"connection {c.startElement}.{c.startConnector} -> {c.endElement}.{c.endConnector}"
        if elem not in components:
            raise ValueError(f"{where}: no component {elem!r}")
        if (conn, kind) not in components[elem].connectors:
            raise ValueError(f"{where}: {elem!r} declares no {kind} connector {conn!r}")
    return c.startElement, c.startConnector, c.endElement, c.endConnector


def _experiment(root, path) -> Experiment:
    """The SSD's DefaultExperiment and the OSP FixedStepAlgorithm step (default: 1/100 of it)."""
    exp = root.find("ssd:DefaultExperiment", NS)
    exp = exp if exp is not None else etree.Element("none")
    start = _number(path, "DefaultExperiment", "startTime", exp.get("startTime", "0.0"))
    stop = _number(path, "DefaultExperiment", "stopTime", exp.get("stopTime", repr(start + 1.0)))
    step_el = root.find(".//osp:FixedStepAlgorithm", NS)
    if step_el is None:
        return Experiment(start, stop, (stop - start) / 100)
    step = _number(path, "FixedStepAlgorithm", "baseStepSize", step_el.get("baseStepSize"))
    return Experiment(start, stop, step)


def _number(path, element, attribute, text) -> float:
    """``text`` as a number by the one grammar (fmu_framework.numbers), or ValueError naming
    the archive, the element's attribute and the text."""
    try:
        return read_number(text.strip() if isinstance(text, str) else text)    # xs:double collapses blanks
    except ValueError:
        raise ValueError(f"{str(path)!r}: SystemStructure.ssd {element} {attribute}={text!r} is "
                         "not a number") from None


def _which_file_is_invalid(path, exc) -> str:
    """fmpy reports every schema failure as one of SystemStructure.ssd; name the real file."""
    from fmpy.ssp.ssd import read_ssv, validate_tree
    detail = " ".join(line.strip() for line in str(exc).splitlines()[1:]) or str(exc)
    with zipfile.ZipFile(path) as z:
        try:
            validate_tree(etree.fromstring(z.read("SystemStructure.ssd")),
                          "SystemStructureDescription.xsd")
        except Exception as ssd_exc:
            lines = [line.strip() for line in str(ssd_exc).splitlines()[1:]]
            more = f" (and {len(lines) - 1} more)" if len(lines) > 1 else ""
            return "SystemStructure.ssd is not valid SSP 1.0: " + (lines[0] if lines else str(ssd_exc)) + more
        for name in z.namelist():
            if name.endswith(".ssv"):
                try:
                    read_ssv(str(path), resource=name)
                except Exception:
                    return f"{name} is not a valid SSP parameter set: {detail}"
    return detail
