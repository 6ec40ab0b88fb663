"""Interface tables for the docs (``docs/interfaces.md``), generated from the FMUs' model
descriptions (themselves written from each FMU's variable table).

Indexed variables (``theta[1]`` ... ``theta[6]``) are folded into one row ``theta[1..6]``.
``python scripts/update_docs.py`` rewrites the page between the markers below; a test checks
that the page matches a fresh build.
"""
from __future__ import annotations

import re
from pathlib import Path

from fmpy import read_model_description

BEGIN, END = "<!-- interface-tables:begin -->", "<!-- interface-tables:end -->"
_INDEXED = re.compile(r"^(?P<base>[A-Za-z_]+)\[(?P<i>\d+)\]$")


def _rows(md):
    rows, seen = [], {}
    for v in md.modelVariables:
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


def interface_table(fmu_path) -> str:
    """The interface of one FMU as a Markdown table."""
    md = read_model_description(str(fmu_path))
    lines = [f"**{md.modelName}** ({md.coSimulation.modelIdentifier}.fmu, FMI {md.fmiVersion} "
             f"co-simulation) - {md.description}", "",
             "| variable | causality | variability | type | unit | start | min | description |",
             "|---|---|---|---|---|---|---|---|"]
    for r in _rows(md):
        name = f"{r['name']}[1..{r['count']}]" if r["indexed"] else r["name"]
        lines.append(f"| `{name}` | {r['causality']} | {r['variability']} | {r['type']} | "
                     f"{r['unit']} | {r['start']} | {r['min']} | {r['text']} |")
    return "\n".join(lines)


def interface_tables(*fmus) -> str:
    """The tables of several FMUs."""
    return "\n\n".join(interface_table(f) for f in fmus)


def update_page(page, *fmus) -> bool:
    """Replace the generated section of ``page``; return True if it changed."""
    path = Path(page)
    text = path.read_text()
    head, _, rest = text.partition(BEGIN)
    _, _, tail = rest.partition(END)
    new = f"{head}{BEGIN}\n{interface_tables(*fmus)}\n{END}{tail}"
    if new != text:
        path.write_text(new)
    return new != text


def page_section(page) -> str:
    """The generated section of ``page``."""
    text = Path(page).read_text()
    return text.partition(BEGIN)[2].partition(END)[0].strip("\n")
