"""What the evidence command measures: probes, each measuring a few records, in three tiers.

A :class:`Probe` names the records it measures (their unit, what each is, how the docs print
it), the files it reads (its inputs: a record is stale once they change), the tier it belongs
to and the function that measures it. The docs cite records by their names
(``<!--ev:NAME-->``); a table of the docs is a :class:`Table` of records.

Tiers (each a make target): ``accuracies`` (minutes), ``timings`` (the routes, sweeps, fits,
and ``make run`` / ``make test`` on a fresh clone), ``studies`` (the obstacle study).
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

TIERS = ("accuracies", "timings", "studies")

#: the sources a run of the system reads: the FMUs' models and tables, the framework, the
#: archives, the catalogue of sets and the master
MODEL = ("plant_fmu/**/*.py", "plant_fmu/**/*.c", "plant_fmu/**/*.h", "controller_fmu/**/*.py",
         "controller_fmu/**/*.c", "controller_fmu/**/*.h", "guidance_fmu/**/*.py", "guidance_fmu/**/*.c",
         "guidance_fmu/**/*.h", "fmu_framework/**/*.py", "fmu_framework/**/*.c", "fmu_framework/**/*.h",
         "fmu_framework/**/*.cpp", "ssp/**/*.py", "experiments/**/*.py", "experiments/*.json")
MASTER = ("cosim/**/*.py", "cosim/**/*.c", "cosim/**/*.h")
STUDIES = ("studies/**/*.py", "studies/**/*.json")
#: what make test reads besides the code (not the docs: they are rendered from the evidence)
SUITE = ("tests/**/*.py", "tests/**/*.toml", "tests/data/*", "Makefile", "pyproject.toml", "requirements.lock",
         "scripts/*", "mkdocs.yml")


@dataclass(frozen=True)
class Spec:
    """One record: its unit, what it is (a phrase), how the docs print its value."""
    unit: str
    text: str
    fmt: str = ".3g"


def grouped_specs(prefix: str, label: str, fields: dict[str, tuple[str, str, str]]) -> dict[str, Spec]:
    """The records ``prefix.FIELD`` of one row (a tool, a gait on a ground): for each field its
    unit, what it is (after ``label``) and its format."""
    return {f"{prefix}.{name}": Spec(unit, f"{label}: {text}", fmt) for name, (unit, text, fmt) in fields.items()}


@dataclass(frozen=True)
class Probe:
    """A measurement run: ``measure(context)`` returns {record name: value, or a dict with
    ``value`` and the spread (median, min, max, n)} for the names of ``records``."""
    name: str
    tier: str
    records: dict[str, Spec]
    inputs: tuple[str, ...]
    measure: Callable[[Any], dict]
    #: what it runs, in the words of the docs (the record's ``command`` is the evidence command)
    what: str = ""

    @property
    def command(self) -> str:
        """The command that measures this probe's records again."""
        return f"snake-cosim evidence --only {self.name}"


@dataclass(frozen=True)
class Column:
    """A column of a :class:`Table`: its heading and the record field under it."""
    heading: str
    suffix: str                     # the record name is the row's prefix + suffix
    fmt: str | None = None          # None: the record's own format
    spread: bool = False            # print "median (min–max)"


@dataclass(frozen=True)
class Table:
    """A table of the docs: one row per (label, record prefix), one column per :class:`Column`."""
    name: str
    first: str
    columns: tuple[Column, ...]
    rows: tuple[tuple[str, str], ...]
    tier: str
    note: str = ""


@dataclass
class Catalogue:
    probes: dict[str, Probe] = field(default_factory=dict)
    tables: dict[str, Table] = field(default_factory=dict)

    def add(self, probe: Probe) -> Probe:
        """Register ``probe``; a tier unknown, or a name or record another probe has, is refused."""
        if probe.tier not in TIERS:
            raise ValueError(f"probe {probe.name!r}: tier {probe.tier!r} is none of {', '.join(TIERS)}")
        clash = set(probe.records) & set(self.specs())
        if probe.name in self.probes or clash:
            raise ValueError(f"probe {probe.name!r} declared twice, or its records {sorted(clash)} are another's")
        self.probes[probe.name] = probe
        return probe

    def specs(self) -> dict[str, Spec]:
        """Every record of every probe: {name: its Spec}."""
        return {name: spec for p in self.probes.values() for name, spec in p.records.items()}

    def select(self, tiers=(), only=()) -> list[Probe]:
        """The probes of ``tiers`` (all without), or those named in ``only``; an unknown name is
        refused, naming the known ones."""
        unknown = [n for n in only if n not in self.probes]
        if unknown:
            raise ValueError(f"--only {unknown[0]!r}: no such probe; known: {', '.join(self.probes)}")
        bad = [t for t in tiers if t not in TIERS]
        if bad:
            raise ValueError(f"--tier {bad[0]!r}: no such tier; known: {', '.join(TIERS)}")
        if only:
            return [self.probes[n] for n in only]
        return [p for p in self.probes.values() if not tiers or p.tier in tiers]


CATALOGUE = Catalogue()

