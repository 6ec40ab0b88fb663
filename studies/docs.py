"""Interface tables for the docs (``docs/interfaces.md``), generated from each FMU's variable
table (the container's, which has none, from its model description); a test checks that the
built model descriptions give the same tables.

Indexed variables (``theta[1]`` ... ``theta[6]``) are folded into one row ``theta[1..6]``.
``python scripts/update_docs.py`` rewrites the page between the markers below; a test checks
that the page matches a fresh build.
"""
from __future__ import annotations

import re
from pathlib import Path

from fmpy import read_model_description

#: the generated sections: docs/interfaces.md's interface tables, docs/running.md's sets
INTERFACES, SETS = "interface-tables", "parameter-sets"
_INDEXED = re.compile(r"^(?P<base>[A-Za-z_]+)\[(?P<i>\d+)\]$")


def _rows(md):
    rows, seen = [], {}
    for v in md.modelVariables:
        if v.causality == "local":      # Model Exchange's rows: model_exchange_table
            continue
        m = _INDEXED.match(v.name)
        key = m.group("base") if m else v.name
        if key in seen:
            seen[key]["count"] += 1
            continue
        start = "" if v.start is None else str(v.start)
        if v.type == "Real" and start:
            start = f"{float(start):.6g}"
        text = v.description or ""
        if m:   # the first element's text, its index spelled generically
            text = re.sub(r"(?<![A-Za-z0-9.])1(?![0-9.])", "i", text)
            text = re.sub(r"(?<![A-Za-z0-9.])2(?![0-9.])", "i+1", text)
        row = {"name": key, "indexed": bool(m), "count": 1, "causality": v.causality,
               "variability": v.variability, "type": v.type, "unit": v.unit or "",
               "start": start, "min": "" if v.min is None else str(v.min), "text": text}
        seen[key] = row
        rows.append(row)
    return rows


def table_rows(table, sizes) -> list[dict]:
    """The rows of an FMU's variable table as the docs show them: indexed rows folded
    (``theta[1..6]``), their text with the index spelled generically."""
    from fmu_framework.table import DEFAULT_VARIABILITY
    rows = []
    for row in table:
        count = row.count(sizes)
        start = "" if row.causality in ("output", "calculatedParameter") or row.start is None \
            else _start_text(row.type, row.start_of(0))
        rows.append({"name": row.name, "indexed": row.size is not None, "count": count,
                     "causality": row.causality,
                     "variability": row.variability or DEFAULT_VARIABILITY[row.causality],
                     "type": row.type, "unit": row.unit or "", "start": start,
                     "min": "" if row.min is None else str(float(row.min) if row.type == "Real" else row.min),
                     "text": row.description.format(k="i", k1="i+1")})
    return rows


def _start_text(vtype, value) -> str:
    if vtype == "Boolean":
        return "true" if value else "false"
    return f"{float(value):.6g}" if vtype == "Real" else str(int(value))


def interface_table(fmu_path, table=None, sizes=None) -> str:
    """The interface of one FMU as a Markdown table: its rows from the FMU's variable table
    (``table`` and its ``sizes``), else from its model description (the container FMU, which
    has no table); the heading from its model description."""
    md = read_model_description(str(fmu_path))
    lines = [f"**{md.modelName}** ({md.coSimulation.modelIdentifier}.fmu, FMI {md.fmiVersion} "
             f"co-simulation) - {md.description}", "",
             "| variable | causality | variability | type | unit | start | min | description |",
             "|---|---|---|---|---|---|---|---|"]
    for r in (_rows(md) if table is None else table_rows(table, sizes)):
        name = f"{r['name']}[1..{r['count']}]" if r["indexed"] else r["name"]
        lines.append(f"| `{name}` | {r['causality']} | {r['variability']} | {r['type']} | "
                     f"{r['unit']} | {r['start']} | {r['min']} | {r['text']} |")
    return "\n".join(lines)


def interface_tables(*fmus) -> str:
    """The tables of several FMUs: each a path (rows from its model description) or (path,
    variable table, sizes)."""
    return "\n\n".join(interface_table(*f) if isinstance(f, tuple) else interface_table(f)
                         for f in fmus)


def project_tables(built: dict, n_links: int = 6) -> str:
    """The page's tables for a build (``built`` as ssp.build.build_all returns it): the plant,
    controller and guidance from their variable tables, the container from its description."""
    from ssp.wiring import SPECS
    specs = {"plant": SPECS["SnakePlant"], "controller": SPECS["SnakeController"],
             "guidance": SPECS["SnakeGuidance"]}
    return "\n\n".join([*(interface_table(built[c], s.table, s.sizes(n_links)) + "\n\n" + inert_table(s)
                            + input_use_table(s) + "\n\n" + model_exchange_table(built[c], s)
                            for c, s in specs.items()),
                          interface_table(built["container"])])


def model_exchange_table(fmu_path, spec) -> str:
    """An FMU's Model Exchange interface as Markdown, from its model description: the
    continuous states (folded as the interface table folds them) with their derivatives and
    units, the number of event indicators and what each stands for (the spec's
    ``model_exchange.indicator_layout``); a line saying so where it has none."""
    md = read_model_description(str(fmu_path))
    if md.modelExchange is None or spec.model_exchange is None:
        return f"{spec.identifier}.fmu offers co-simulation only."
    lines = [f"Model Exchange of {spec.identifier}.fmu (the native flavour; the same binary): "
             f"{md.numberOfContinuousStates} continuous states, {md.numberOfEventIndicators} event "
             "indicators.", "", "| state | unit | derivative | derivative unit |", "|---|---|---|---|"]
    seen: dict = {}
    for d in md.derivatives:
        state, der = d.variable.derivative, d.variable
        m = _INDEXED.match(state.name)
        key = m.group("base") if m else state.name
        if key in seen:
            seen[key][1] += 1
            continue
        der_name = re.sub(r"\[\d+\]", "[i]", der.name) if m else der.name
        seen[key] = [key + ("[1..{}]" if m else ""), 1, state.unit or "", der_name, der.unit or ""]
    for name, count, unit, der_name, der_unit in seen.values():
        lines.append(f"| `{name.format(count)}` | {unit} | `{der_name}` | {der_unit} |")
    lines += ["", "Event indicators (`event_indicator[1..]`; the offsets below count from 0): "
              + spec.model_exchange.indicator_layout]
    return "\n".join(lines)


def inert_table(spec) -> str:
    """An FMU's inert-parameter table (FmuSpec.inert) as Markdown: which parameters have no
    effect under which settings (``run`` and ``sweep`` refuse a value given to one of them)."""
    lines = [f"Inert parameters of {spec.identifier}.fmu: a value given to one of these while its "
             "condition holds has no effect on any output (`run` and `sweep` refuse it; the sets' "
             "own values are kept).", "", "| parameters | no effect while |", "|---|---|"]
    for rule in spec.inert:
        lines.append(f"| {', '.join(f'`{p}`' for p in rule.parameters)} | {rule.condition} |")
    return "\n".join(lines)


def input_use_table(spec) -> str:
    """An FMU's input-use table (FmuSpec.input_uses) as Markdown, after a blank line: which
    inputs it reads only under some settings (a run that leaves one unconnected warns); "" for
    an FMU without one."""
    if not spec.input_uses:
        return ""
    lines = ["", "", f"Inputs {spec.identifier}.fmu reads only under some settings: a run under the "
             "setting that leaves one of them unconnected warns (`run`, `sweep`, `simulate()`), and "
             "the FMU runs from the input's start value.", "",
             "| inputs | read while | left unconnected |", "|---|---|---|"]
    for rule in spec.input_uses:
        lines.append(f"| {', '.join(f'`{p}`' for p in rule.inputs)} | {rule.condition} | {rule.otherwise} |")
    return "\n".join(lines)


def _markers(section: str) -> tuple[str, str]:
    return f"<!-- {section}:begin -->", f"<!-- {section}:end -->"


def update_page(page, tables: str, section: str = INTERFACES) -> bool:
    """Replace the generated ``section`` of ``page`` with ``tables``; return True if it changed."""
    begin, end = _markers(section)
    path = Path(page)
    text = path.read_text()
    head, _, rest = text.partition(begin)
    _, _, tail = rest.partition(end)
    new = f"{head}{begin}\n{tables}\n{end}{tail}"
    if new != text:
        path.write_text(new)
    return new != text


def page_section(page, section: str = INTERFACES) -> str:
    """The generated ``section`` of ``page``."""
    begin, end = _markers(section)
    text = Path(page).read_text()
    return text.partition(begin)[2].partition(end)[0].strip("\n")


def set_tables() -> str:
    """Each archive's parameter sets and what each runs (the catalogue, experiments/, as
    ssp.wiring binds it), the
    default first: docs/running.md's section, so that a new set needs no hand-written list."""
    from ssp.wiring import SYSTEMS
    out = []
    for stem, system in SYSTEMS.items():
        out += [f"**{stem}.ssp**", "", "| set | what it runs |", "|---|---|"]
        for k, name in enumerate(system.parameter_sets):
            out.append(f"| `{name}`{' (default)' if k == 0 else ''} | {system.descriptions.get(name, '')} |")
        out.append("")
    return "\n".join(out).rstrip("\n")
