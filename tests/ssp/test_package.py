"""system.ssp: SSP 1.0 structure generated from ssp/wiring.py."""
from __future__ import annotations

import math
import zipfile

import pytest
from fmpy.ssp.ssd import read_ssd
from lxml import etree

from cosim.system import read_system
from experiments.paths import PATH_SETS
from experiments.sets import PAPER_SETS, PARAMETER_SETS
from ssp import wiring
from ssp.package import NS


def test_ssd_passes_schema_validation_and_has_fig11_wiring(ssp_path):
    ssd = read_ssd(str(ssp_path))            # raises on schema violations
    assert ssd.version == "1.0"
    names = {e.name: e for e in ssd.system.elements}
    assert set(names) == {"plant", "controller"}
    got = {(c.startElement, c.startConnector, c.endElement, c.endConnector) for c in ssd.system.connections}
    want = {("controller", f"u[{i}]", "plant", f"u[{i}]") for i in range(1, 6)}
    want |= {("plant", f"{k}[{i}]", "controller", f"{k}[{i}]") for k in ("phi", "phi_dot") for i in range(1, 6)}
    want |= {("plant", "xi", "controller", "xi"), ("plant", "v", "controller", "v")}
    assert got == want and len(ssd.system.connections) == 17
    for comp in names.values():           # every connector of a connection is declared
        declared = {c.name for c in comp.connectors}
        assert {c.endConnector for c in ssd.system.connections if c.endElement == comp.name} <= declared
        assert {c.startConnector for c in ssd.system.connections if c.startElement == comp.name} <= declared


def test_archive_layout_experiment_and_step(ssp_path):
    with zipfile.ZipFile(ssp_path) as z:
        entries = set(z.namelist())
        root = etree.fromstring(z.read("SystemStructure.ssd"))
    assert {"SystemStructure.ssd", "resources/SnakePlant.fmu", "resources/SnakeController.fmu"} <= entries
    # SSP content (the default SSD, its variants), plus the container FMU's two root entries
    # (ignored by SSP tools)
    assert all(e in ("SystemStructure.ssd", "modelDescription.xml") or e.startswith(("resources/", "binaries/"))
               or (e.endswith(".ssd") and "/" not in e) for e in entries)
    exp = root.find("ssd:DefaultExperiment", NS)
    assert (float(exp.get("startTime")), float(exp.get("stopTime"))) == (0.0, 20.0)
    step = root.find("ssd:DefaultExperiment/ssd:Annotations/ssc:Annotation/osp:Algorithm/osp:FixedStepAlgorithm", NS)
    assert float(step.get("baseStepSize")) == wiring.STEP_SIZE


def test_every_parameter_set_is_bound_the_papers_first(ssp_path):
    system = read_system(ssp_path)
    assert system.parameter_set_names == list(PARAMETER_SETS)           # the catalogue's, in order
    assert system.parameter_set_names[:3] == ["closed_loop", "straight_gait", "turning_gait"]
    ctrl = {name: {p: v for p, _, v in values}
            for name, values in system.components["controller"].parameter_sets.items()}
    assert ctrl["straight_gait"]["outer_loop"] == "false" and float(ctrl["straight_gait"]["gamma0"]) == 0.0
    assert ctrl["turning_gait"]["outer_loop"] == "false"
    assert float(ctrl["turning_gait"]["gamma0"]) == pytest.approx(math.radians(10), rel=1e-15)
    assert ctrl["closed_loop"]["outer_loop"] == "true"
    assert float(ctrl["closed_loop"]["v_ref"]) == 1.0
    assert float(ctrl["closed_loop"]["xi_ref"]) == pytest.approx(math.pi / 4, rel=1e-15)
    plant = {p: float(v) for p, _, v in system.components["plant"].parameter_sets["closed_loop"]}
    assert plant["m[6]"] == 1.0 and plant["l[1]"] == 1.0 and plant["c_t[2]"] == 0.1 and plant["c_n[4]"] == 10.0
    pegs = {p: v for p, _, v in system.components["plant"].parameter_sets["peg_field"]}
    assert pegs["friction_law"] == "0" and pegs["c_t[3]"] == pegs["c_n[3]"] == "1.0"   # bound: the start
    assert float(pegs["lattice_spacing"]) == 2.0
    coulomb = {p: v for p, t, v in system.components["plant"].parameter_sets["coulomb_gait"]}
    assert coulomb["friction_law"] == "1"
    stick = {p: v for p, t, v in system.components["plant"].parameter_sets["stick_slip_gait"]}
    assert stick["friction_law"] == "3"
    # every set names the plant's integrator: the paper's three RK4, the others dopri5
    integrators = {name: {p: v for p, _, v in values}["integrator"]
                   for name, values in system.components["plant"].parameter_sets.items()}
    assert integrators == {name: "0" if name in PAPER_SETS else "1" for name in system.parameter_set_names}


def test_the_default_ssd_binds_one_set_and_each_other_set_is_a_variant(ssp_path, path_ssp):
    """SystemStructure.ssd binds exactly one set per component (the default): a tool applying
    every binding in order and one taking the first run the same thing. Every other set is a
    variant <set>.ssd binding that set alone; all validate against the SSP schema."""
    import zipfile

    from fmpy.ssp.ssd import validate_tree
    for package, sets in ((ssp_path, list(PARAMETER_SETS)), (path_ssp, list(PATH_SETS))):
        with zipfile.ZipFile(package) as z:
            ssds = {n: etree.fromstring(z.read(n)) for n in z.namelist() if n.endswith(".ssd")}
        assert set(ssds) == {"SystemStructure.ssd"} | {f"{s}.ssd" for s in sets[1:]}
        for name, root in ssds.items():
            validate_tree(root, "SystemStructureDescription.xsd")
            wanted = sets[0] if name == "SystemStructure.ssd" else name[:-4]
            for comp in root.iterfind(".//ssd:Component", NS):
                sources = [b.get("source") for b in comp.iterfind("ssd:ParameterBindings/ssd:ParameterBinding", NS)]
                assert sources == [f"resources/{wanted}_{comp.get('name')}.ssv"]
        assert len({root.get("name") for root in ssds.values()}) == len(ssds)   # variants named apart
        assert read_system(package).parameter_set_names == sets


@pytest.mark.parametrize("archive", ["ssp_path", "path_ssp", "obstacle_ssp"])
def test_every_set_of_an_archive_binds_the_same_variables(archive, request):
    """Each set is whole: a variable one set binds, every set binds (at the FMU's start where
    the set says nothing), so a tool that applies a set over the default set's values (fmpy's
    container) runs what a tool that applies it over the FMUs' starts runs."""
    system = read_system(request.getfixturevalue(archive))
    for comp, info in system.components.items():
        bound = {name: {p for p, _, _ in values} for name, values in info.parameter_sets.items()}
        first = next(iter(bound.values()))
        assert all(names == first for names in bound.values()), comp
    ctrl = {p: v for p, _, v in system.components["controller"].parameter_sets[system.parameter_set_names[-1]]}
    start = {v.name: v.start for v in system.variables["controller"].values()}
    unnamed = [p for p in ctrl if f"controller.{p}" not in _named(system, system.parameter_set_names[-1])]
    assert all(ctrl[p] in (str(start[p]), start[p]) or float(ctrl[p]) == float(start[p]) for p in unnamed
               if start[p] not in ("true", "false")), unnamed


def _named(system, name) -> set:
    """What the catalogue's set itself names (system.ssp's, path_following's or obstacle_aided's)."""
    stem = system.path.stem
    s = wiring.SYSTEMS[stem]
    return {f"{comp}.{var}" for comp, values in s._named_values(name, 6).items() for var in values}
