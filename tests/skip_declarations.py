"""No silent skip: every skip and xfail ``make test`` reports is matched against
tests/expected_skips.toml (the test, the reason, the condition under which it is allowed).

The suite fails (exit 1) on a skip no entry declares, and on a declared one whose condition does
not hold on this machine; its last lines count the skips against the declaration. The hooks are
the controller's (pytest-xdist's workers only report)."""
from __future__ import annotations

import fnmatch
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pytest

from tests import skip_conditions

DECLARATIONS = Path(__file__).with_name("expected_skips.toml")


@dataclass(frozen=True)
class Declared:
    """One entry of tests/expected_skips.toml."""
    tests: tuple[str, ...]
    kind: str
    reason: str
    when: str

    def covers(self, nodeid: str, kind: str, message: str) -> bool:
        """Whether this entry declares a ``kind`` of ``nodeid`` with ``message``."""
        return kind == self.kind and any(fnmatch.fnmatchcase(nodeid, p) for p in self.tests) \
            and re.search(self.reason, message) is not None

    def allowed(self) -> bool:
        """Whether the entry's condition holds on this machine."""
        return bool(getattr(skip_conditions, self.when)())


def declarations(path: Path = DECLARATIONS) -> list[Declared]:
    """The entries of the declaration file; an entry naming an unknown condition or kind is
    refused, naming it."""
    out = []
    for k, entry in enumerate(tomllib.loads(path.read_text())["skip"]):
        d = Declared(tuple(entry["tests"]), entry["kind"], entry["reason"], entry["when"])
        if d.kind not in ("skip", "xfail") or not callable(getattr(skip_conditions, d.when, None)):
            raise ValueError(f"{path.name} entry {k + 1}: kind {d.kind!r} or condition {d.when!r} unknown")
        out.append(d)
    return out


def judge(nodeid: str, kind: str, message: str, entries: list[Declared]) -> str | None:
    """None where the skip is declared and allowed here; else what is wrong with it."""
    matching = [d for d in entries if d.covers(nodeid, kind, message)]
    if not matching:
        return f"undeclared {kind}: {nodeid}: {message}"
    if not any(d.allowed() for d in matching):
        return (f"{kind} not allowed here (condition {matching[0].when} does not hold): "
                f"{nodeid}: {message}")
    return None


def skip_message(report) -> tuple[str, str] | None:
    """(kind, message) of a skipped or xfailed report, or None."""
    if hasattr(report, "wasxfail") and report.skipped:
        return "xfail", report.wasxfail
    if report.skipped:
        longrepr = report.longrepr
        message = longrepr[2] if isinstance(longrepr, tuple) else str(longrepr)
        return "skip", message.removeprefix("Skipped: ")
    return None


class SkipLedger:
    """The plugin: collects the skips the run reports and judges them at its end."""

    def __init__(self):
        self.entries = declarations()
        self.seen: dict[str, tuple[str, str]] = {}
        self.problems: list[str] = []

    def pytest_runtest_logreport(self, report):
        """Note a skip or xfail, judged against the declaration."""
        found = skip_message(report)
        if found and report.nodeid not in self.seen:
            self.seen[report.nodeid] = found
            problem = judge(report.nodeid, *found, self.entries)
            if problem:
                self.problems.append(problem)

    @pytest.hookimpl(tryfirst=True)
    def pytest_sessionfinish(self, session):
        """Fail the run where a skip was not allowed."""
        if self.problems and session.exitstatus == 0:
            session.exitstatus = pytest.ExitCode.TESTS_FAILED

    def pytest_terminal_summary(self, terminalreporter):
        """The last lines: each skip not allowed, then the count against the declaration."""
        kinds = [k for k, _ in self.seen.values()]
        line = (f"skips against tests/expected_skips.toml: {kinds.count('skip')} skipped, "
                f"{kinds.count('xfail')} xfailed, {len(self.problems)} not allowed "
                f"({len(self.entries)} declarations)")
        for problem in self.problems:
            terminalreporter.write_line(f"SKIP NOT ALLOWED {problem}", red=True)
        terminalreporter.write_line(line, red=bool(self.problems), green=not self.problems)


def register(config) -> None:
    """Register the ledger in the controller (or a run without xdist), not in the workers."""
    if not hasattr(config, "workerinput"):
        config.pluginmanager.register(SkipLedger(), "skip-ledger")
