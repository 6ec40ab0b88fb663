"""The declaration of skips (tests/expected_skips.toml) covers every skip site of the suite,
names conditions that exist, and the judge refuses what it should."""
from __future__ import annotations

import ast
import fnmatch
from pathlib import Path

import pytest

from tests.skip_declarations import Declared, declarations, judge

TESTS = Path(__file__).parent
SKIPPERS = {"skip", "skipif", "importorskip", "xfail"}


def _is_skip(node: ast.AST) -> bool:
    """``pytest.skip(...)``, ``pytest.importorskip(...)``, ``pytest.xfail(...)`` or a
    ``pytest.mark.skip/skipif/xfail`` mark."""
    target = node.func if isinstance(node, ast.Call) else node
    return isinstance(target, ast.Attribute) and target.attr in SKIPPERS and \
        ast.unparse(target.value) in ("pytest", "pytest.mark")


def skip_sites() -> list[str]:
    """``file::function`` of every skip site under tests/ (``file::*`` for a module-level one)."""
    sites = []
    for path in sorted(TESTS.rglob("*.py")):
        rel = path.relative_to(TESTS.parent).as_posix()
        tree = ast.parse(path.read_text())
        for top in tree.body:
            name = top.name if isinstance(top, (ast.FunctionDef, ast.ClassDef)) else "*"
            if any(_is_skip(n) for n in ast.walk(top)):
                sites.append(f"{rel}::{name}")
    return sorted(set(sites))


def test_every_skip_site_of_the_suite_is_declared():
    sites = [s for s in skip_sites() if not s.startswith(("tests/test_skip_declarations.py",
                                                          "tests/skip_declarations.py"))]
    entries = declarations()
    undeclared = [s for s in sites if not any(fnmatch.fnmatchcase(s, p) or
                                              fnmatch.fnmatchcase(s.replace("::*", "::x"), p)
                                              for d in entries for p in d.tests)]
    assert len(sites) >= 30            # the walk finds the suite's sites (it found 39 when written)
    assert undeclared == []


def test_every_declaration_names_a_condition_and_a_reason_that_compiles():
    import re
    for d in declarations():
        assert d.allowed() in (True, False)
        re.compile(d.reason)


ENTRY = Declared(("tests/a.py::*",), "skip", "ziglang is not installed", "no_ziglang")


@pytest.mark.parametrize("nodeid,kind,message,allowed,expected", [
    ("tests/a.py::t", "skip", "ziglang is not installed", True, None),
    ("tests/b.py::t", "skip", "ziglang is not installed", True, "undeclared skip"),
    ("tests/a.py::t", "skip", "something else", True, "undeclared skip"),
    ("tests/a.py::t", "xfail", "ziglang is not installed", True, "undeclared xfail"),
    ("tests/a.py::t", "skip", "ziglang is not installed", False, "not allowed here"),
])
def test_the_judge_refuses_undeclared_skips_and_skips_whose_condition_fails(monkeypatch, nodeid, kind, message,
                                                                           allowed, expected):
    from tests import skip_conditions
    monkeypatch.setattr(skip_conditions, "no_ziglang", lambda: allowed)
    verdict = judge(nodeid, kind, message, [ENTRY])
    assert (verdict is None) if expected is None else (expected in verdict)


def test_an_undeclared_skip_fails_the_run(tmp_path):
    """A real pytest run, in a subprocess, of a test file with one undeclared skip: exit 1 and
    the ledger's line naming it."""
    import subprocess
    import sys
    (tmp_path / "conftest.py").write_text("from tests.skip_declarations import register\n"
                                          "def pytest_configure(config):\n    register(config)\n")
    (tmp_path / "test_x.py").write_text("import pytest\ndef test_skipped():\n    pytest.skip('for no reason')\n"
                                        "def test_passes():\n    pass\n")
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(tmp_path)],
                          capture_output=True, text=True, cwd=TESTS.parent,
                          env={**__import__("os").environ, "PYTHONPATH": str(TESTS.parent)})
    assert done.returncode == 1, done.stdout[-2000:]
    assert "SKIP NOT ALLOWED undeclared skip" in done.stdout and "for no reason" in done.stdout
    assert "1 skipped, 0 xfailed, 1 not allowed" in done.stdout
