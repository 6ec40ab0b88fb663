"""An archive is checked as SSP 1.0 says when it is loaded, for every command and simulate():
one connection per input, no connection twice, and each connector's declared type and unit
those of its FMU variable (this master converts no unit, so it refuses what would need one).
The cases are generated from the built archives' own connections and connectors."""
from __future__ import annotations

import re
import zipfile

import pytest
from lxml import etree

from cosim.system import read_system
from ssp.namespaces import NS


def _with_ssd(source, target, edit):
    """A copy of the archive ``source`` whose SystemStructure.ssd ``edit`` changed."""
    with zipfile.ZipFile(source) as z:
        entries = {i.filename: z.read(i.filename) for i in z.infolist()}
    root = etree.fromstring(entries["SystemStructure.ssd"])
    edit(root)
    entries["SystemStructure.ssd"] = etree.tostring(root, xml_declaration=True, encoding="UTF-8")
    with zipfile.ZipFile(target, "w") as z:
        for name, data in entries.items():
            z.writestr(name, data)
    return target


def _ssd(archive):
    with zipfile.ZipFile(archive) as z:
        return etree.fromstring(z.read("SystemStructure.ssd"))


def _connections(root):
    return root.findall("ssd:System/ssd:Connections/ssd:Connection", NS)


def _typed_connectors(root):
    """(component, connector, its ssc type element) of every connector that declares a type."""
    for comp in root.iterfind("ssd:System/ssd:Elements/ssd:Component", NS):
        for connector in comp.iterfind("ssd:Connectors/ssd:Connector", NS):
            typed = connector.find("ssc:*", NS)
            if typed is not None:
                yield comp.get("name"), connector.get("name"), typed


def test_the_built_archives_pass_the_checks(ssp_path, path_ssp, obstacle_ssp):
    for archive in (ssp_path, path_ssp, obstacle_ssp):
        system = read_system(archive)
        assert system.variables and len(system.connector_types) == len(list(_typed_connectors(_ssd(archive))))


def test_every_input_fed_by_a_second_connection_is_refused_naming_it(obstacle_ssp, tmp_path):
    ends = [(c.get("endElement"), c.get("endConnector")) for c in _connections(_ssd(obstacle_ssp))]
    sources = [(c.get("startElement"), c.get("startConnector")) for c in _connections(_ssd(obstacle_ssp))]
    assert len(ends) >= 20
    for k, (end, end_connector) in enumerate(ends):
        other = next(s for s in sources[k + 1:] + sources[:k] if s != sources[k])

        def feed_twice(root, k=k, other=other):
            extra = etree.fromstring(etree.tostring(_connections(root)[k]))
            extra.set("startElement", other[0])
            extra.set("startConnector", other[1])
            _connections(root)[k].getparent().append(extra)
        said = re.escape(f"input {end}.{end_connector} is fed by two connections, from "
                         f"{sources[k][0]}.{sources[k][1]} and from {other[0]}.{other[1]}")
        with pytest.raises(ValueError, match=said):
            read_system(_with_ssd(obstacle_ssp, tmp_path / f"twice{k}.ssp", feed_twice))


def test_a_connection_given_twice_is_refused(ssp_path, tmp_path):
    def repeat_first(root):
        first = _connections(root)[0]
        first.getparent().append(etree.fromstring(etree.tostring(first)))
    with pytest.raises(ValueError, match="is given twice"):
        read_system(_with_ssd(ssp_path, tmp_path / "repeat.ssp", repeat_first))


def _first_with_unit(root):
    """The first connector of each component that declares a unit: (component, connector)."""
    seen: dict = {}
    for comp, name, typed in _typed_connectors(root):
        if typed.get("unit") and comp not in seen:
            seen[comp] = name
    return list(seen.items())


def _edit_connector(comp, name, change):
    def edit(root):
        for c, n, typed in _typed_connectors(root):
            if (c, n) == (comp, name):
                change(typed)
    return edit


def test_a_connector_in_another_unit_than_its_fmus_is_refused_naming_both(path_ssp, tmp_path):
    cases = _first_with_unit(_ssd(path_ssp))
    assert len(cases) == 3                      # plant, guidance, controller
    for comp, name in cases:
        unit = read_system(path_ssp).connector_types[(comp, name)][1]
        in_mm = _edit_connector(comp, name, lambda t: t.set("unit", "mm"))
        copy = _with_ssd(path_ssp, tmp_path / f"unit_{comp}.ssp", in_mm)
        with pytest.raises(ValueError, match=re.escape(f"connector {comp}.{name} is declared in 'mm', its FMU "
                                                       f"variable in {unit!r}")):
            assert read_system(copy).variables is None


def test_a_connector_of_another_type_than_its_fmus_is_refused_naming_both(path_ssp, tmp_path):
    for comp, name in _first_with_unit(_ssd(path_ssp)):
        def to_integer(typed):
            typed.tag = f"{{{NS['ssc']}}}Integer"
            typed.attrib.pop("unit", None)
        copy = _with_ssd(path_ssp, tmp_path / f"type_{comp}.ssp", _edit_connector(comp, name, to_integer))
        with pytest.raises(ValueError, match=re.escape(f"connector {comp}.{name} is declared Integer, its FMU "
                                                       "variable is Real")):
            assert read_system(copy).variables is None


def test_a_sets_value_in_another_unit_than_its_fmus_is_refused_naming_both(ssp_path, tmp_path):
    """An .ssv value that declares a unit (SSP 1.0's ssv:Real unit) other than its FMU
    variable's is refused when the archive is loaded; one in the FMU's unit is taken."""
    with zipfile.ZipFile(ssp_path) as z:
        entries = {i.filename: z.read(i.filename) for i in z.infolist()}
    name = "resources/closed_loop_plant.ssv"
    for unit, refused in (("mm", True), ("m", False)):
        root = etree.fromstring(entries[name])
        real = next(p for p in root.iterfind("ssv:Parameters/ssv:Parameter", NS)
                    if p.get("name") == "l[1]").find("ssv:Real", NS)
        real.set("unit", unit)
        copy = tmp_path / f"ssv_{unit}.ssp"
        changed = etree.tostring(root, xml_declaration=True, encoding="UTF-8")
        with zipfile.ZipFile(copy, "w") as z:
            for entry, data in entries.items():
                z.writestr(entry, changed if entry == name else data)
        if refused:
            with pytest.raises(ValueError, match=re.escape("the set 'closed_loop' gives plant.l[1] in 'mm', its FMU "
                                                           "variable is in 'm'")):
                assert read_system(copy).variables is None
        else:
            assert read_system(copy).variables["plant"]["l[1]"].unit == "m"
