"""The public API of fmu_framework, cosim, snake_system and ssp is typed: every public
function and method has annotated parameters and return, and mypy is clean on those packages
(make test runs it; configuration in pyproject.toml)."""
from __future__ import annotations

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TYPED = ("fmu_framework", "cosim", "snake_system", "ssp")


def public_functions(tree):
    """Module-level functions and methods of module-level classes whose name is public."""
    for node in tree.body:
        if isinstance(node, ast.FunctionDef) and not node.name.startswith("_"):
            yield node
        if isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
            yield from (f for f in node.body if isinstance(f, ast.FunctionDef) and not f.name.startswith("_"))


def test_every_public_function_is_annotated():
    missing = []
    for package in TYPED:
        for path in sorted((ROOT / package).rglob("*.py")):
            for f in public_functions(ast.parse(path.read_text())):
                args = [a for a in f.args.args + f.args.kwonlyargs if a.arg not in ("self", "cls")]
                if f.returns is None or any(a.annotation is None for a in args):
                    missing.append(f"{path.relative_to(ROOT)}:{f.lineno} {f.name}")
    assert missing == []


def test_mypy_is_clean():
    mypy = shutil.which("mypy", path=str(Path(sys.executable).parent))
    if mypy is None:
        pytest.skip("mypy is not installed in this environment")
    proc = subprocess.run([mypy], cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout[-3000:]
