"""Interface tables for the docs (``docs/interfaces.md``), generated from each FMU's variable
table (the container's, which has none, from its model description); a test checks that the
built model descriptions give the same tables.

Indexed variables (``theta[1]`` ... ``theta[6]``) are folded into one row ``theta[1..6]``.
``python scripts/update_docs.py`` rewrites the page between the markers below; a test checks
that the page matches a fresh build.
"""
from __future__ import annotations

import re
import tomllib
from pathlib import Path

from fmpy import read_model_description

from fmu_framework.numbers import exclusive_bound

#: the generated sections: docs/interfaces.md's interface tables, docs/running.md's sets,
#: docs/architecture.md's layers
INTERFACES, SETS, LAYERS = "interface-tables", "parameter-sets", "layers"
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
               "start": start, "min": "" if v.min is None else min_text(v.type, v.min), "text": text}
        seen[key] = row
        rows.append(row)
    return rows


def min_text(vtype: str, declared) -> str:
    """A declared min as the docs show it: a Real's that is the least double above a shorter
    number (an exclusive bound: FMI 2.0 declares 5e-324 for > 0) as ``> 0.0``."""
    if vtype != "Real":
        return str(declared)
    below = exclusive_bound(declared)
    return f"> {below!r}" if below is not None else repr(float(declared))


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
                     "min": "" if row.min is None else min_text(row.type, row.declared_min()),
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
    lines = [f"**{md.modelName}** ({Path(fmu_path).name}, FMI {md.fmiVersion} {interfaces_of(md)}) - "
             f"{md.description}", "",
             "| variable | causality | variability | type | unit | start | min | description |",
             "|---|---|---|---|---|---|---|---|"]
    for r in (_rows(md) if table is None else table_rows(table, sizes)):
        name = f"{r['name']}[1..{r['count']}]" if r["indexed"] else r["name"]
        lines.append(f"| `{name}` | {r['causality']} | {r['variability']} | {r['type']} | "
                     f"{r['unit']} | {r['start']} | {r['min']} | {r['text']} |")
    return "\n".join(lines)


def interfaces_of(md) -> str:
    """The interfaces a model description declares, as the docs name them."""
    named = [text for kind, text in (("coSimulation", "co-simulation"), ("modelExchange", "Model Exchange"))
             if getattr(md, kind, None) is not None]
    return " and ".join(named)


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


def import_contracts(root: Path) -> list[dict]:
    """The import-linter contracts of pyproject.toml (``[tool.importlinter]``)."""
    return tomllib.loads((root / "pyproject.toml").read_text())["tool"]["importlinter"]["contracts"]


def layer_order(root: Path) -> list[list[str]]:
    """The layers of the layers contract, top first, each as its packages."""
    layers = next(c for c in import_contracts(root) if c["type"] == "layers")["layers"]
    return [[name.strip() for name in re.split(r"[|:]", layer)] for layer in layers]


def layer_section(root: Path) -> str:
    """docs/architecture.md's layers, from the import contracts that ``make test`` checks
    (lint-imports), so that the page cannot drift from what is enforced."""
    lines = ["| layer, top first | packages | may import |", "|---|---|---|"]
    order = layer_order(root)
    for k, packages in enumerate(order):
        below = [p for layer in order[k + 1:] for p in layer]
        siblings = " (not each other)" if len(packages) > 1 else ""
        lines.append(f"| {k + 1} | {', '.join(f'`{p}`' for p in packages)} | "
                     f"{', '.join(f'`{p}`' for p in below) or 'nothing of the project'}{siblings} |")
    for contract in import_contracts(root):
        if contract["type"] == "forbidden":
            lines += ["", f"*{contract['name'][0].upper()}{contract['name'][1:]}*: "
                          f"{', '.join(f'`{m}`' for m in contract['source_modules'])} imports none of "
                          f"{', '.join(f'`{m}`' for m in contract['forbidden_modules'])}, not even through "
                          f"another module."]
    return "\n".join(lines)


# ----------------------------------------------------------------------------- the evidence
#: an inline figure, <!--ev:NAME-->text<!--/ev--> (NAME:range for "median (min–max)", NAME:FMT
#: for another format), and a table, <!--evidence-table:NAME-->rows<!--/evidence-table-->
INLINE = re.compile(r"<!--ev:(?P<name>[A-Za-z0-9_.]+)(?::(?P<how>[^>]*?))?-->(?P<body>.*?)<!--/ev-->", re.S)
TABLE = re.compile(r"<!--evidence-table:(?P<name>[A-Za-z0-9_.]+)-->\n(?P<body>.*?)<!--/evidence-table-->", re.S)
#: the make target that measures each tier
TIER_TARGETS = {"accuracies": "make evidence-accuracies", "timings": "make evidence-timings",
                "studies": "make evidence-studies"}


class Evidence:
    """The evidence file as the docs read it: each record's figure, whether it is stale (its
    inputs changed since it was measured), where and when it was measured."""

    def __init__(self, data: dict, current_hashes: dict[str, str]):
        self.records = data["records"]
        self.current = current_hashes          # probe name -> the hash of its inputs now
        self.cited: set[str] = set()

    @classmethod
    def load(cls, path=None) -> Evidence:
        """The evidence file at ``path`` (default docs/evidence.json), with the hashes of its probes' inputs now."""
        from studies.evidence.probes import catalogue
        from studies.evidence.store import EVIDENCE, inputs_hash, load
        cat = catalogue()
        return cls(load(Path(path) if path else EVIDENCE),
                   {p.name: inputs_hash(p.inputs) for p in cat.probes.values()})

    def record(self, name: str) -> dict:
        """The record ``name``; KeyError naming it where the file lacks it (and it is counted as cited)."""
        if name not in self.records:
            raise KeyError(f"the docs cite the record {name!r}, which docs/evidence.json lacks")
        self.cited.add(name)
        return self.records[name]

    def stale(self, name: str) -> bool:
        """Whether the inputs of the record's probe changed since it was measured."""
        from studies.evidence.store import is_stale
        r = self.record(name)
        return is_stale(r, self.current.get(r.get("probe", ""), ""))

    def figure(self, name: str, how: str | None = None, unit: bool = True) -> str:
        """The record's value as the docs print it (its unit after it unless ``unit`` is
        False); a failed one as such; a stale one marked."""
        r = self.record(name)
        if r.get("status") != "ok":
            return "**not measured** (the measurement failed: see docs/evidence.json)"
        if r.get("value") is None:
            return str(r.get("shown", "—")) + (" (stale: its inputs changed since)" if self.stale(name) else "")
        fmt = _spec_format(name) if how in (None, "", "range") else how
        text = format(r["value"], fmt)
        if how == "range" and "min" in r:
            text += f" ({format(r['min'], fmt)}–{format(r['max'], fmt)})"
        if unit and r.get("unit"):
            text += r["unit"] if r["unit"] in ("×", "%") else f" {r['unit']}"
        return text + (" (stale: its inputs changed since)" if self.stale(name) else "")

    def provenance(self, names: list[str], tier: str) -> str:
        """Where and when ``names`` were measured, and how to measure them again."""
        seen = []
        for name in names:
            m = self.record(name).get("measured", {})
            mach = m.get("machine", {})
            where = (f"{m.get('date', '?')} at {m.get('commit', '?')}{' (work tree dirty)' if m.get('dirty') else ''}"
                     f", {mach.get('cpu', '?')}, {mach.get('cores', '?')} cores, Python {mach.get('python', '?')}, "
                     f"numpy {mach.get('numpy', '?')}, fmpy {mach.get('fmpy', '?')}")
            if where not in seen:
                seen.append(where)
        return f"*Measured {'; '.join(seen)}. Regenerate: `{TIER_TARGETS[tier]}`.*"


def _spec_format(name: str) -> str:
    from studies.evidence.probes import catalogue
    spec = catalogue().specs().get(name)
    return spec.fmt if spec else ".3g"


def evidence_table(evidence: Evidence, name: str) -> str:
    """A table of the catalogue (studies.evidence.catalogue.Table) as Markdown, its provenance
    below it."""
    from studies.evidence.probes import catalogue
    table = catalogue().tables.get(name)
    if table is None:
        raise KeyError(f"the docs name the evidence table {name!r}, which the catalogue lacks")
    specs = catalogue().specs()
    lines = ["| " + " | ".join([table.first, *(c.heading for c in table.columns)]) + " |",
             "|" + "---|" * (1 + len(table.columns))]
    names = []
    for label, prefix in table.rows:
        cells = []
        for col in table.columns:
            record = prefix + col.suffix
            if record not in specs:             # a figure this row is not judged by
                cells.append("")
                continue
            names.append(record)
            cells.append(evidence.figure(record, "range" if col.spread else col.fmt, unit=False))
        lines.append("| " + " | ".join([label, *cells]) + " |")
    return "\n".join([*lines, "", evidence.provenance(names, table.tier)])


def render_evidence(text: str, evidence: Evidence) -> str:
    """``text`` with every evidence marker's content rendered from the evidence."""
    text = TABLE.sub(lambda m: f"<!--evidence-table:{m['name']}-->\n{evidence_table(evidence, m['name'])}\n"
                               "<!--/evidence-table-->", text)
    return INLINE.sub(lambda m: f"<!--ev:{m['name']}{':' + m['how'] if m['how'] else ''}-->"
                                f"{evidence.figure(m['name'], m['how'])}<!--/ev-->", text)


def without_evidence(text: str) -> str:
    """``text`` less what its evidence markers hold (what the measurement rule reads)."""
    return INLINE.sub("", TABLE.sub("", text))


def doc_pages(root: Path) -> list[Path]:
    """The README and every page of the docs."""
    return [root / "README.md", *sorted((root / "docs").rglob("*.md"))]


def render_pages(root: Path, evidence: Evidence | None = None) -> dict[Path, str]:
    """{page: its text rendered from the evidence} for the README and the docs."""
    evidence = evidence or Evidence.load()
    return {page: render_evidence(page.read_text(), evidence) for page in doc_pages(root)}


# ----------------------------------------------------------------------------- the measurement rule
#: generated sections: their figures come from the variable tables and the catalogue of sets
GENERATED = re.compile(r"<!-- (?P<s>[a-z-]+):begin -->.*?<!-- (?P=s):end -->", re.S)


class MeasurementRule:
    """The rule of the pattern file (tests/docs/measurement_patterns.toml): which lines, outside
    the evidence markers and generated sections, state a typed measurement."""

    def __init__(self, path: Path):
        import tomllib
        rules = tomllib.loads(Path(path).read_text())
        self.exempt = [re.compile(p, re.I) for p in rules["not_a_measurement"]]
        self.patterns = [re.compile(p, re.I) for p in rules["measurement"]]

    def flagged(self, line: str) -> str | None:
        """The first measurement pattern ``line`` matches once its exempt spans are out, or None."""
        for exempt in self.exempt:
            line = exempt.sub(" ", line)
        return next((p.pattern for p in self.patterns if p.search(line)), None)

    def typed_measurements(self, text: str) -> list[tuple[int, str, str]]:
        """(line number, line, pattern) of each line of ``text`` that states a typed measurement."""
        kept = GENERATED.sub(lambda m: "\n" * m.group(0).count("\n"), text)
        kept = TABLE.sub(lambda m: "\n" * m.group(0).count("\n"), kept)
        kept = INLINE.sub(lambda m: "\n" * m.group(0).count("\n"), kept)
        kept = re.sub(r"^```.*?^```", lambda m: "\n" * m.group(0).count("\n"), kept, flags=re.S | re.M)
        out = []
        for k, line in enumerate(kept.splitlines(), 1):
            pattern = self.flagged(line)
            if pattern:
                out.append((k, line, pattern))
        return out


#: the README's picture of the viewer (made by scripts/update_docs.py --screenshot)
VIEWER_SCREENSHOT = Path("docs/images/viewer.png")


def viewer_screenshot(obstacle_ssp, png=VIEWER_SCREENSHOT, at: float = 12.0) -> Path | None:
    """The README's screenshot of the viewer: both gaits of obstacle_aided.ssp in one field,
    20 s, the cursor at ``at`` s, in headless Chromium (None where no browser is installed)."""
    import tempfile

    from cosim.master import simulate
    from fmu_framework.atomic import write_bytes
    from studies.bench.viewer import browser_available, headless_chromium, open_page
    from studies.view import write_view
    if not browser_available():
        return None
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for name, gait in (("contact_gait", 1), ("paper_gait", 0)):
            simulate(obstacle_ssp, "obstacle_aided", {"controller.gait_mode": gait}, stop_time=20.0,
                     output=folder / f"{name}.csv")
        page, _notes = write_view(folder / "contact_gait.csv", folder / "paper_gait.csv", folder / "viewer.html")
        driver = headless_chromium(folder / "profile")
        try:
            open_page(driver, page)
            driver.execute_script(f"window.snakeViewer.setTime({at!r})")
            shot = driver.get_screenshot_as_png()
        finally:
            driver.quit()
    return write_bytes(png, shot)
