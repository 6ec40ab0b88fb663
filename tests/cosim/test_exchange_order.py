"""The exchange order comes from the port graph: an SSD listing its
components and connections in any order gives the same values per column, and an algebraic
loop over ports is refused with its ports named."""
from __future__ import annotations

import random
import zipfile

import numpy as np
import pytest
from lxml import etree

from cosim.graph import AlgebraicLoop, exchange_stages, find_cycle, port_graph
from cosim.master import simulate
from ssp.package import NS

from ..snake_cli.test_hostile_input import cli, one_error_line


def rewritten(archive, dest, change):
    """A copy of ``archive`` whose SystemStructure.ssd is ``change(root)``-ed."""
    with zipfile.ZipFile(archive) as z, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as out:
        for item in z.infolist():
            data = z.read(item.filename)
            if item.filename == "SystemStructure.ssd":
                root = etree.fromstring(data)
                change(root)
                data = etree.tostring(root, xml_declaration=True, encoding="UTF-8")
            out.writestr(item, data)
    return dest


def shuffle_listing(seed):
    def change(root):
        rng = random.Random(seed)
        for parent in (root.find(".//ssd:Elements", NS), root.find(".//ssd:Connections", NS)):
            children = list(parent)
            rng.shuffle(children)
            if parent.tag.endswith("Elements"):
                children.sort(key=lambda c: c.get("name"))     # controller first, plant last
            for child in children:
                parent.remove(child)
            parent.extend(children)
    return change


@pytest.mark.slow
@pytest.mark.parametrize("archive,stop", [("ssp_path", 5.0), ("path_ssp", 10.0)])
def test_any_listing_order_gives_the_same_values(request, tmp_path, archive, stop):
    original = request.getfixturevalue(archive)
    reference = simulate(original, stop_time=stop, reuse=False)
    for seed in (1, 2):
        shuffled = rewritten(original, tmp_path / f"s{seed}.ssp", shuffle_listing(seed))
        names = [c.get("name") for c in etree.fromstring(zipfile.ZipFile(shuffled).read(
            "SystemStructure.ssd")).iterfind(".//ssd:Component", NS)]
        assert names == sorted(names)                          # e.g. controller before guidance
        result = simulate(shuffled, stop_time=stop, reuse=False)
        assert sorted(result.dtype.names) == sorted(reference.dtype.names)
        for name in reference.dtype.names:
            np.testing.assert_array_equal(result[name], reference[name], err_msg=name)


def loop_through_the_power(root):
    """Feed the plant's power (which depends on u) to the controller's speed input: u -> power
    -> v -> u is an algebraic loop."""
    for c in root.iterfind(".//ssd:Connection", NS):
        if (c.get("startElement"), c.get("startConnector")) == ("plant", "v"):
            c.set("startConnector", "power")


@pytest.mark.slow
def test_an_algebraic_loop_is_refused_naming_its_ports(ssp_path, tmp_path):
    looped = rewritten(ssp_path, tmp_path / "loop.ssp", loop_through_the_power)
    with pytest.raises(AlgebraicLoop) as info:
        simulate(looped, stop_time=0.1)
    message = str(info.value)
    assert message.startswith("algebraic loop over ports: ")
    cycle = message.split(": ", 1)[1].split(" (")[0].split(" -> ")
    assert cycle[0] == cycle[-1] and "plant.power" in cycle and "controller.v" in cycle
    assert any(p.startswith("controller.u[") for p in cycle) and any(p.startswith("plant.u[") for p in cycle)
    line = one_error_line(cli("run", looped, "--stop", "0.1"))
    assert line.startswith("error: algebraic loop over ports: ") and "plant.power" in line


def test_stages_do_not_depend_on_insertion_order():
    """A -> B (feed-through) -> C, with A also feeding C directly: the same stages whatever
    order the graph's ports and edges were given in."""
    edges = [(("a", "y"), ("b", "u")), (("b", "u"), ("b", "y")), (("b", "y"), ("c", "u1")),
             (("a", "y"), ("c", "u2")), (("c", "u1"), ("c", "z")), (("c", "u2"), ("c", "z"))]
    inputs = {("b", "u"), ("c", "u1"), ("c", "u2")}
    seen = set()
    for seed in range(5):
        rng = random.Random(seed)
        ports = sorted({p for e in edges for p in e})
        rng.shuffle(ports)
        shuffled = edges[:]
        rng.shuffle(shuffled)
        graph = {p: [] for p in ports}
        for a, b in shuffled:
            graph[a].append(b)
        stages = exchange_stages(graph, lambda p: p in inputs, lambda p: p[1] == "y")
        seen.add(repr(stages))
    assert seen == {repr([("get", "a", ["y"]), ("set", "b", ["u"]), ("get", "b", ["y"]),
                          ("set", "c", ["u1", "u2"]), ("get", "c", ["z"])])}


def test_port_graph_reads_feed_through_from_the_dependencies():
    graph = port_graph([("p", "y", "c", "u")], {"p": ["y", "w"], "c": ["o"]}, {"p": ["k"], "c": ["u"]},
                       lambda comp, name: {"y": [], "w": None, "o": ["u"]}[name])
    assert graph[("p", "k")] == [("p", "w")]              # no dependencies declared: all inputs
    assert graph[("c", "u")] == [("c", "o")] and graph[("p", "y")] == [("c", "u")]


def test_a_cycle_is_found_among_what_a_sort_leaves():
    graph = {1: [2], 2: [3], 3: [1, 4], 4: []}
    assert find_cycle(graph, [1, 2, 3, 4]) in ([1, 2, 3, 1], [2, 3, 1, 2], [3, 1, 2, 3])
