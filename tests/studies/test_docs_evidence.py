"""The README and docs state no figure typed by hand: every measurement is rendered from
docs/evidence.json between evidence markers (studies.docs), the rendered pages are the committed
ones, and the measurement rule (tests/docs/measurement_patterns.toml, stated in
docs/development.md) finds no measurement outside the markers. The rule itself is tested on a
fixture of the measured sentences the docs held before the evidence command."""
from __future__ import annotations

from pathlib import Path

import pytest

from studies.docs import INLINE, TABLE, Evidence, MeasurementRule, doc_pages, render_evidence, render_pages
from studies.evidence.probes import catalogue

ROOT = Path(__file__).resolve().parents[2]
RULE = MeasurementRule(ROOT / "tests" / "docs" / "measurement_patterns.toml")
FIXTURE = ROOT / "tests" / "docs" / "measured_sentences.txt"

#: lines the rule must let through: parameter values, physical constants, bounds and targets
NOT_MEASUREMENTS = [
    "The paper's ground: c_t = 1 N·s/m and c_n = 10 N·s/m per link, link length 2 l = 0.14 m.",
    "`snake-cosim run build/system.ssp --stop 60 -v plant.m=2`",
    "A start value outside its declared range is refused (min 0, max 1e6).",
    "Every column agrees to within 1e-9 of its largest magnitude.",
    "The target is a mean speed ≥ 0.2 m/s on every field.",
    "The gait's frequency omega = 2.99 rad/s and its amplitude alpha = 0.5 rad.",
    "The fit reports 95 % intervals from a start 30 % off.",
]


def _lines(fixture: Path) -> list[tuple[str, str]]:
    rows = [line.split("\t", 1) for line in fixture.read_text().splitlines() if line and not line.startswith("#")]
    return [(page, text) for page, text in rows]


def test_the_rule_flags_every_measured_sentence_of_the_fixture():
    rows = _lines(FIXTURE)
    assert len(rows) >= 40
    missed = [f"{page}: {text}" for page, text in rows if RULE.flagged(text) is None]
    assert missed == []


@pytest.mark.parametrize("line", NOT_MEASUREMENTS)
def test_parameter_values_constants_and_bounds_are_not_measurements(line):
    assert RULE.flagged(line) is None


def test_no_page_states_a_measurement_outside_the_evidence_markers():
    typed = [f"{page.relative_to(ROOT)}:{k}: {line.strip()}  [{pattern}]"
             for page in doc_pages(ROOT) for k, line, pattern in RULE.typed_measurements(page.read_text())]
    assert typed == [], "\n".join(typed)


def test_the_rendered_docs_are_the_committed_ones():
    """scripts/update_docs.py renders them (make evidence does): a figure of another value, a
    stale record (marked so) or a failed one (marked so) differs from what is committed."""
    differ = [str(page.relative_to(ROOT)) for page, text in render_pages(ROOT).items() if page.read_text() != text]
    assert differ == [], f"run `python scripts/update_docs.py` (or make evidence): {differ}"


def test_every_measurement_of_the_docs_comes_from_the_evidence_file(capsys):
    """Counts the figures the README and docs cite from docs/evidence.json (inline, and the
    cells of their tables), and checks that each names a record the file has."""
    evidence = Evidence.load()
    cat = catalogue()
    inline = tables = 0
    for page in doc_pages(ROOT):
        text = page.read_text()
        for m in INLINE.finditer(text):
            evidence.record(m["name"])
            inline += 1
        for m in TABLE.finditer(text):
            table = cat.tables[m["name"]]
            for _, prefix in table.rows:
                for col in table.columns:
                    if prefix + col.suffix in cat.specs():
                        evidence.record(prefix + col.suffix)
                        tables += 1
    stale = sorted(n for n in evidence.cited if evidence.stale(n))
    failed = sorted(n for n in evidence.cited if evidence.records[n].get("status") != "ok")
    with capsys.disabled():
        print(f"\nthe README and docs state {inline + tables} measurements ({inline} inline, {tables} in tables), "
              f"all from docs/evidence.json; {len(stale)} stale, {len(failed)} failed")
    assert inline + tables > 0


def test_a_marker_naming_a_record_the_file_lacks_fails():
    evidence = Evidence({"records": {}}, {})
    with pytest.raises(KeyError, match="'no.such.record', which docs/evidence.json lacks"):
        render_evidence("a <!--ev:no.such.record-->1<!--/ev--> b", evidence)
    with pytest.raises(KeyError, match="the evidence table 'no_such_table'"):
        render_evidence("<!--evidence-table:no_such_table-->\n<!--/evidence-table-->", evidence)


def test_every_row_of_every_table_of_the_catalogue_names_records_of_its_probes():
    """A row's cell is a record of the catalogue, or empty where the row is not judged by that
    column (a zig-zag has no steady offset); every row has one record at least."""
    cat = catalogue()
    specs = cat.specs()
    for table in cat.tables.values():
        for label, prefix in table.rows:
            assert any(prefix + col.suffix in specs for col in table.columns), (table.name, label)


def test_a_stale_or_failed_record_is_rendered_as_such():
    record = {"status": "ok", "value": 1.5, "unit": "s", "probe": "p", "inputs_sha256": "old"}
    evidence = Evidence({"records": {"fit.one_core_s": record,
                                     "fit.two_workers_s": {"status": "failed", "error": "x", "probe": "p"}}},
                        {"p": "new"})
    assert "(stale: its inputs changed since)" in evidence.figure("fit.one_core_s")
    assert "**not measured**" in evidence.figure("fit.two_workers_s")
