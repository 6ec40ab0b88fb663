"""The one compile path (fmu_framework.compiler): every C artefact goes
through compile_c, cached by the hash of its sources, headers, flags and compiler. A rebuild
with nothing changed compiles nothing; any change of those compiles anew; an interrupted
compile leaves nothing a later build takes as complete."""
from __future__ import annotations

import ast
import os
import stat
import subprocess
from pathlib import Path

import pytest

from fmu_framework import compiler
from fmu_framework.compiler import COUNTS, NativeBuildError, cache_root, compile_c

ROOT = Path(__file__).resolve().parents[2]
PROGRAM = b'#include <stdio.h>\n#include "value.h"\nint main(void) { printf("%d\\n", VALUE); return 0; }\n'


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """An empty cache of this test's own."""
    monkeypatch.setenv("SNAKE_COSIM_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


def build(files=None, **kwargs) -> tuple[Path, int]:
    """(the artefact, how many compiles that took)."""
    before = COUNTS["compiled"]
    files = files or {"main.c": PROGRAM, "value.h": b"#define VALUE 7\n"}
    path = compile_c(files, ["main.c"], "prog", "program", **kwargs)
    return path, COUNTS["compiled"] - before


def output(path: Path) -> str:
    return subprocess.run([str(path)], capture_output=True, text=True, check=True).stdout.strip()


def test_a_rebuild_with_nothing_changed_compiles_nothing(cache):
    first, compiled = build()
    assert compiled == 1 and output(first) == "7" and cache in first.parents
    again, compiled = build()
    assert compiled == 0 and again == first


def fake_compiler(folder: Path) -> str:
    """Another compiler: a script of its own path that runs the system one."""
    real = compiler.host_compiler()
    script = folder / "othercc"
    script.write_text(f'#!/bin/sh\nexec "{real}" "$@"\n')
    script.chmod(script.stat().st_mode | stat.S_IEXEC)
    return str(script)


CHANGES = {
    "a source byte": lambda tmp: {"files": {"main.c": PROGRAM.replace(b"%d", b"%d "),
                                            "value.h": b"#define VALUE 7\n"}},
    "a header": lambda tmp: {"files": {"main.c": PROGRAM, "value.h": b"#define VALUE 8\n"}},
    "a flag": lambda tmp: {"flags": ["-DUNUSED=1"]},
    "a library": lambda tmp: {"libraries": ["-ldl"]},
    "the compiler": lambda tmp: {"cc": fake_compiler(tmp)},
}


@pytest.mark.parametrize("change", CHANGES)
def test_a_stale_entry_is_never_reused(cache, tmp_path, change):
    first, _ = build()
    changed, compiled = build(**CHANGES[change](tmp_path))
    assert compiled == 1 and changed != first
    assert output(changed) == ("8" if change == "a header" else "7")
    assert build()[1] == 0          # the first entry is still there, and still right


def test_the_target_is_part_of_the_key(cache):
    """Two cross-compiles of the same files for two targets are two artefacts (the darwin
    binaries of x86_64 and aarch64 share a name)."""
    from fmu_framework.native_build import cross_compiler_available
    if not cross_compiler_available():
        pytest.skip("ziglang is not installed")
    files = {"lib.c": b"__attribute__((visibility(\"default\"))) int answer(void) { return 42; }\n"}
    paths = {t: compile_c(files, ["lib.c"], "lib.dylib", "fmu", t) for t in ("x86_64-macos", "aarch64-macos")}
    assert len(set(paths.values())) == 2
    assert paths["x86_64-macos"].read_bytes() != paths["aarch64-macos"].read_bytes()


def test_a_header_in_an_include_folder_is_part_of_the_key(cache, tmp_path):
    include = tmp_path / "include"
    include.mkdir()
    (include / "value.h").write_text("#define VALUE 1\n")
    files = {"main.c": PROGRAM}
    first, _ = build(files, include_dirs=[include])
    (include / "value.h").write_text("#define VALUE 2\n")
    second, compiled = build(files, include_dirs=[include])
    assert compiled == 1 and (output(first), output(second)) == ("1", "2")


def test_an_interrupted_compile_leaves_no_entry(cache, monkeypatch):
    real_run = subprocess.run

    def interrupted(cmd, **kwargs):          # the compiler writes half an artefact, then ^C
        Path(cmd[cmd.index("-o") + 1]).write_bytes(b"\x7fELF half")
        raise KeyboardInterrupt
    monkeypatch.setattr(compiler.subprocess, "run", interrupted)
    with pytest.raises(KeyboardInterrupt):
        build()
    assert [p.name for p in (cache / "c").iterdir()] == []
    monkeypatch.setattr(compiler.subprocess, "run", real_run)
    path, compiled = build()
    assert compiled == 1 and output(path) == "7"


def test_a_killed_compile_s_folder_is_not_an_entry(cache):
    """A process killed mid-compile leaves its .tmp- folder (with a partial artefact): the next
    build does not take it, and clears it once it is old."""
    build()                                        # find the entry's key
    (entry,) = [p for p in (cache / "c").iterdir()]
    leftover = cache / "c" / ".tmp-killed"
    (leftover / "out").mkdir(parents=True)
    (leftover / "out" / "prog").write_bytes(b"half")
    os.utime(leftover, (0, 0))
    for p in entry.iterdir():
        p.unlink()
    entry.rmdir()
    path, compiled = build()
    assert compiled == 1 and output(path) == "7" and not leftover.exists()


def test_a_failed_compile_names_the_artefact_and_leaves_no_entry(cache):
    said = r"(?s)compiling prog \(system cc\) failed \(1\): main.c: In function .*undeclared"
    with pytest.raises(NativeBuildError, match=said):
        build({"main.c": b"int main(void) { return missing; }\n"})
    assert [p.name for p in (cache / "c").iterdir()] == []


def test_an_unwritable_cache_falls_back_to_a_folder_of_the_user(monkeypatch, tmp_path):
    blocked = tmp_path / "file"
    blocked.write_text("not a folder")
    monkeypatch.delenv("SNAKE_COSIM_CACHE", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocked))
    assert cache_root().name == f"snake-cosim-{os.getuid()}"


@pytest.mark.slow
def test_a_native_fmu_rebuilt_unchanged_compiles_nothing(cache, tmp_path):
    from fmu_framework.native_build import build_native_fmu
    from guidance_fmu.spec import SPEC
    from ssp.wiring import DEFAULT_EXPERIMENT
    before = COUNTS["compiled"]
    first = build_native_fmu(SPEC, tmp_path / "a" / "G.fmu", 6, DEFAULT_EXPERIMENT, platforms=("linux64",))
    assert COUNTS["compiled"] - before == 1
    second = build_native_fmu(SPEC, tmp_path / "b" / "G.fmu", 6, DEFAULT_EXPERIMENT, platforms=("linux64",))
    assert COUNTS["compiled"] - before == 1
    import zipfile
    with zipfile.ZipFile(first) as a, zipfile.ZipFile(second) as b:
        assert {n: a.read(n) for n in a.namelist()} == {n: b.read(n) for n in b.namelist()}


def _calls_a_compiler(path: Path) -> bool:
    """Whether a module runs a C compiler itself: a subprocess whose command names cc/ziglang."""
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and node.value in ("cc", "ziglang", "gcc", "clang"):
            return True
    return False


def test_every_c_artefact_goes_through_the_one_compile_path():
    """No module but fmu_framework/compiler.py names a C compiler (the pythonfmu wrapper is
    C++: fmu_framework/wrapper.py has its own cache)."""
    allowed = {"fmu_framework/compiler.py", "fmu_framework/wrapper.py"}
    offenders = [p.relative_to(ROOT).as_posix() for package in ("fmu_framework", "plant_fmu", "controller_fmu",
                                                                "guidance_fmu", "ssp", "cosim", "studies",
                                                                "snake_cli", "scripts")
                 for p in sorted((ROOT / package).rglob("*.py")) if _calls_a_compiler(p)]
    assert set(offenders) <= allowed, offenders


def test_a_cross_compiles_key_does_not_depend_on_the_interpreters_path(monkeypatch):
    """``python -m ziglang`` runs from each clone's own virtual environment: the same inputs
    give the same key wherever the interpreter lives (a fresh clone finds what another built)."""
    import sys

    from fmu_framework import compiler
    keys = []
    for python in ("/one/clone/.venv/bin/python", "/another/.venv/bin/python"):
        monkeypatch.setattr(sys, "executable", python)
        command = [python, "-m", "ziglang", "cc", "-target", "x86_64-windows-gnu"]
        keys.append(compiler.cache_key(command, ["-O2"], [], ["a.c"], {"a.c": b"int x;"}, [], "a.dll"))
    assert keys[0] == keys[1]
    other = compiler.cache_key([sys.executable, "-m", "ziglang", "cc", "-target", "aarch64-linux-gnu"], ["-O2"],
                               [], ["a.c"], {"a.c": b"int x;"}, [], "a.dll")
    assert other != keys[1]
