"""The exchange order of a co-simulation, from the graph of its ports (as OMSimulator's
``DirectedGraph`` does): never from the order in which an SSD lists components or connections.

Nodes are the ports (component, connector). Edges:

* a connection: the output port -> the input port it feeds;
* direct feed-through inside a component: an input port -> each output port that depends on it
  (FMI 2.0 ModelStructure/Outputs ``dependencies``; an output that declares none depends on
  every input, ``dependencies=""`` on none).

A topological order of that graph is an order of exchanges in which every input is set after
the output that feeds it was read, and every output is read after the inputs it depends on
were set: at a communication point the values then travel the whole signal flow (plant outputs
-> guidance -> controller -> plant inputs) in one sweep. Over components the graph of system.ssp
has a loop (plant -> controller -> plant); over ports it has none, because the plant's connected
outputs do not depend on its inputs. A loop over ports is an algebraic loop: no order exists,
and :class:`AlgebraicLoop` names the ports on it.

:func:`exchange_stages` groups the order into stages - one block get or set per stage, all the
ports of one component that are ready at once - so that a communication point makes as few FMI
calls as the graph allows. Ties are broken by component and connector name, not by listing.
"""
from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable, Iterable
from typing import Any

#: a port: (component, connector)
Port = tuple[str, str]


class AlgebraicLoop(ValueError):
    """The connections and the components' direct feed-through form a loop over ports."""


def port_graph(connections: Iterable[tuple[str, str, str, str]], outputs: dict, inputs: dict,
               depends_on: Callable[[str, str], list[str] | None]) -> dict:
    """{port: [successor ports]} over ports ``(component, connector)``.

    ``connections``: (start component, output, end component, input) tuples; ``outputs``,
    ``inputs``: {component: [connector, ...]} (the ports exchanged); ``depends_on(component,
    output)``: the names of the inputs it depends on, or None for all of them."""
    graph: dict[Port, list[Port]] = {(c, name): [] for ports in (outputs, inputs) for c, names in ports.items()
             for name in names}
    for se, sc, ee, ec in connections:
        if (se, sc) in graph and (ee, ec) in graph:
            graph[se, sc].append((ee, ec))
    for comp, names in outputs.items():
        own = set(inputs.get(comp, ()))
        for name in names:
            deps = depends_on(comp, name)
            for dep in (own if deps is None else own & set(deps)):
                graph[comp, dep].append((comp, name))
    return graph


def exchange_stages(graph: dict, is_input: Callable[[Port], bool], feeds: Callable[[Port], bool],
                    key: Callable[[Port], Any] | None = None) -> list[tuple[str, str, list[str]]]:
    """The ports in topological order, grouped: [("set" | "get", component, [connectors])].

    Each stage takes every ready port of one component and kind (``is_input(port)``). A group
    that holds all the ports of its component and kind still to come goes first (one block
    instead of two), inputs before outputs; else the group that feeds a connection
    (``feeds(port)``), the larger first; ties by component name. Within a stage the ports are
    sorted by ``key`` (e.g. the value reference: contiguous blocks). Raises AlgebraicLoop where
    ports remain on a cycle."""
    indegree: dict[Port, int] = defaultdict(int)
    for successors in graph.values():
        for port in successors:
            indegree[port] += 1
    pending: dict[tuple[str, bool], int] = defaultdict(int)
    for port in graph:
        pending[port[0], is_input(port)] += 1
    ready = {port for port in graph if indegree[port] == 0}
    stages = []
    while ready:
        groups = defaultdict(list)
        for port in ready:
            groups[port[0], is_input(port)].append(port)
        comp, as_input = min(groups, key=lambda g: (
            len(groups[g]) < pending[g], not g[1], not any(feeds(p) for p in groups[g]),
            -len(groups[g]), g[0]))
        taken = sorted(groups[comp, as_input], key=key)
        pending[comp, as_input] -= len(taken)
        stages.append(("set" if as_input else "get", comp, [name for _, name in taken]))
        for port in taken:
            ready.discard(port)
            for successor in graph[port]:
                indegree[successor] -= 1
                if indegree[successor] == 0:
                    ready.add(successor)
    done = {(c, n) for _, c, names in stages for n in names}
    if len(done) < len(graph):
        cycle = find_cycle(graph, [p for p in graph if p not in done])
        raise AlgebraicLoop("algebraic loop over ports: " + " -> ".join(f"{c}.{n}" for c, n in cycle)
                            + " (connections and direct feed-through; no exchange order exists)")
    return stages


def find_cycle(graph: dict, remaining: Iterable[Port]) -> list:
    """A cycle among the ``remaining`` ports of ``graph`` (those a topological sort could not
    place: each has a predecessor among them), first port repeated at the end."""
    remaining = set(remaining)
    predecessors = defaultdict(list)
    for port in remaining:
        for successor in graph[port]:
            if successor in remaining:
                predecessors[successor].append(port)
    path, seen = [min(remaining)], {}
    while path[-1] not in seen:
        seen[path[-1]] = len(path) - 1
        path.append(min(predecessors[path[-1]]))
    cycle = path[seen[path[-1]]:]
    return cycle[::-1]
