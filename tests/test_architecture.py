"""No module imports itself around a circle, functions stay short and say what they do, and
the master's modules name no part of the snake.

The layers themselves (snake_cli <- studies <- snake_system <- cosim <- ssp <- experiments <- the
FMU packages <- fmu_framework) are import-linter contracts in pyproject.toml, checked by
``lint-imports`` in ``make test``; here they are read from there, not written again.
``ssp/__main__.py`` is only the launcher of ``python -m ssp`` (nothing imports it).
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

from studies.docs import layer_order

ROOT = Path(__file__).resolve().parents[1]
#: package -> its layer's height (0: the lowest), from the layers contract
ORDER = layer_order(ROOT)
LAYERS = {package: len(ORDER) - 1 - k for k, layer in enumerate(ORDER) for package in layer}
#: names the FMU code uses for its own packages inside an FMU (resources/ on sys.path)
INSIDE_FMU = {"snake_plant": "plant_fmu.snake_plant", "snake_controller": "controller_fmu.snake_controller",
              "snake_guidance": "guidance_fmu.snake_guidance"}
LAUNCHERS = {"ssp.__main__", "snake_cli.__main__"}


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def project_modules() -> dict[str, Path]:
    return {module_name(p): p for top in LAYERS for p in (ROOT / top).rglob("*.py")}


def imports_of(name: str, path: Path, known: set) -> set[str]:
    """Project modules imported by a module (absolute, relative and inside-FMU names)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[:len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            targets = [base] + [f"{base}.{a.name}" for a in node.names]
        else:
            continue
        for target in targets:
            top, _, rest = target.partition(".")
            if top in INSIDE_FMU:
                target = INSIDE_FMU[top] + (f".{rest}" if rest else "")
            while target and target not in known:
                target = target.rpartition(".")[0]
            if target and target != name:
                found.add(target)
    return found


def graph() -> dict[str, set]:
    modules = project_modules()
    return {name: imports_of(name, path, set(modules)) for name, path in modules.items()
            if name not in LAUNCHERS}


def test_the_layers_contract_holds_every_package_of_the_project():
    """A package outside the contract would be checked by nothing."""
    packages = {p.parent.name for p in ROOT.glob("*/__init__.py")} - {"tests"}
    assert packages == set(LAYERS)


def test_no_import_cycles():
    g = graph()
    state, cycles = {}, []

    def visit(node, stack):
        state[node] = "open"
        for dep in sorted(g.get(node, ())):
            if state.get(dep) == "open":
                cycles.append(stack[stack.index(dep):] + [dep])
            elif dep not in state:
                visit(dep, stack + [dep])
        state[node] = "done"

    for node in sorted(g):
        if node not in state:
            visit(node, [node])
    assert cycles == []


def test_the_graph_is_read_at_all():
    """The checks above see real edges (a parser that found nothing would pass them)."""
    g = graph()
    assert "fmu_framework.runtime" in g["plant_fmu.snake_plant.fmu_runtime"]
    assert "plant_fmu.snake_plant.model" in g["plant_fmu.SnakePlant"]
    assert "cosim.master" in g["studies.run"]
    assert "ssp.namespaces" in g["cosim.system"]
    assert len(g) > 40


def test_the_runtime_inside_every_fmu_compiles_nothing():
    """Build-time compilation is the build's (fmu_framework/build.py); the runtime each FMU
    carries only loads what the build made."""
    imported = imports_of("fmu_framework.runtime", ROOT / "fmu_framework" / "runtime.py", set())
    source = (ROOT / "fmu_framework" / "runtime.py").read_text()
    assert "subprocess" not in source and "compile_library" not in source and imported == set()


def _functions(packages):
    for package in packages:
        for path in sorted((ROOT / package).rglob("*.py")):
            tree = ast.parse(path.read_text())
            for node in ast.walk(tree):
                if isinstance(node, ast.FunctionDef):
                    yield path.relative_to(ROOT), node, tree


CODE = tuple(LAYERS)


def test_no_function_is_longer_than_sixty_lines():
    long = [f"{p}:{f.lineno} {f.name} ({f.end_lineno - f.lineno + 1} lines)"
            for p, f, _ in _functions(CODE) if f.end_lineno - f.lineno + 1 > 60]
    assert long == []


def test_every_public_function_says_what_it_does():
    """Module-level functions and methods of public classes, whose names are public, have a
    docstring (nested helpers and private ones may go without)."""
    missing = []
    for package in CODE:
        for path in sorted((ROOT / package).rglob("*.py")):
            tree = ast.parse(path.read_text())
            for node in tree.body:
                members = [node] if isinstance(node, ast.FunctionDef) else \
                    [m for m in node.body if isinstance(m, ast.FunctionDef)] \
                    if isinstance(node, ast.ClassDef) and not node.name.startswith("_") else []
                missing += [f"{path.relative_to(ROOT)}:{m.lineno} {m.name}" for m in members
                            if not m.name.startswith("_") and ast.get_docstring(m) is None]
    assert missing == []


#: the words of the snake model (its components and quantities)
SNAKE_WORDS = ("plant", "controller", "guidance", "snake", "theta", "joint")
#: the master's modules, which run any archive: they ask the system, never name the snake's parts
GENERIC = ("master", "system", "graph", "instance", "stepper", "run", "plan", "loop", "loaded", "pool", "outputs",
           "rules", "notices")


def code_words(path: Path) -> list[str]:
    """The identifiers and string constants of a module, its docstrings and comments left out."""
    tree = ast.parse(path.read_text())
    docstrings = {id(node.body[0].value) for node in ast.walk(tree)
                  if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef))
                  and node.body and isinstance(node.body[0], ast.Expr) and isinstance(node.body[0].value, ast.Constant)}
    words = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docstrings:
            words.append(node.value)
        elif isinstance(node, ast.Name):
            words.append(node.id)
        elif isinstance(node, ast.Attribute):
            words.append(node.attr)
        elif isinstance(node, (ast.FunctionDef, ast.ClassDef, ast.arg)):
            words.append(getattr(node, "name", None) or node.arg)
    return words


def test_the_masters_modules_name_no_part_of_the_snake():
    """cosim's master, system, graph, instance, stepper (and the modules the master is made of)
    run any archive: no identifier or string names the snake's components or quantities (the
    run's metadata asks the rules the FMU packages register: cosim.rules)."""
    found = {f"{name}.py: {word!r}" for name in GENERIC for word in code_words(ROOT / "cosim" / f"{name}.py")
             if any(w in word.lower() for w in SNAKE_WORDS)}
    assert found == set()


def test_only_the_adapter_touches_fmpys_private_attributes():
    """fmpy's private attributes (``slave._functions``) are read in cosim/fmpy_adapter.py alone."""
    private = ("_functions", "_fmi2Function", "_fmi3Function", "_library", "dll")
    found = []
    for path in sorted(p for top in LAYERS for p in (ROOT / top).rglob("*.py")):
        if path.relative_to(ROOT).as_posix() == "cosim/fmpy_adapter.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Attribute) and node.attr in private and not (
                    isinstance(node.value, ast.Name) and node.value.id == "self"):
                found.append(f"{path.relative_to(ROOT)}:{node.lineno} .{node.attr}")
    assert found == []


def test_the_master_is_made_of_modules_with_one_job_each():
    """The output policy, the instance pool, the plan, the loop and the checked run are modules
    of their own; the master's own module only puts them together (simulate and its metadata)."""
    master = {node.name for node in ast.parse((ROOT / "cosim" / "master.py").read_text()).body
              if isinstance(node, (ast.FunctionDef, ast.ClassDef))}
    assert master == {"simulate", "_meta"}
    homes = {"outputs": "check_output_paths", "pool": "take_loaded", "loaded": "LoadedSystem", "plan": "Stage",
             "loop": "step_loop", "run": "resolve_run"}
    for module, name in homes.items():
        assert f"def {name}(" in (ROOT / "cosim" / f"{module}.py").read_text() or \
            f"class {name}" in (ROOT / "cosim" / f"{module}.py").read_text()


NO_PYTHONFMU = '''
import sys, importlib.abc
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name.split(".")[0] == "pythonfmu":
            raise ImportError(f"{name} is blocked: native-only code must not import it")
sys.meta_path.insert(0, Block())
from snake_cli.main import main
from fmu_framework.native_build import build_native_fmu
from guidance_fmu.spec import SPEC
from ssp.wiring import DEFAULT_EXPERIMENT
build_native_fmu(SPEC, sys.argv[2] + "/G.fmu", 6, DEFAULT_EXPERIMENT, platforms=("linux64",))
code = main(["run", sys.argv[1], "--set", "closed_loop", "--stop", "0.5", "--out", sys.argv[2] + "/r.csv"])
print(code, sorted(m for m in sys.modules if m.startswith("pythonfmu")))
'''


@pytest.mark.slow
def test_native_only_code_imports_no_pythonfmu(built, tmp_path):
    """The table, the loader and the pythonfmu runtime are three modules (fmu_framework/table.py,
    loader.py, runtime.py): building a native FMU and running native FMUs from the command line
    work with pythonfmu made unimportable."""
    import subprocess
    import sys
    if built["flavour"] != "native":
        pytest.skip("no native build here")
    proc = subprocess.run([sys.executable, "-c", NO_PYTHONFMU, str(built["ssp"]), str(tmp_path)],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.split("\n")[-2] == "0 []"
    assert (tmp_path / "r.csv").exists() and (tmp_path / "G.fmu").exists()


def test_the_three_fmus_share_one_layout():
    """Each FMU: its shell <Identifier>.py and spec.py (whose kernel_headers generates its C
    header) beside one model package holding the variable table, the message catalogue, the
    C equations (kernel.c, kernel.h) and the native model side (fmu_model.c); C helpers of the
    native side between them (the plant's field.c)."""
    import importlib
    for folder, package, identifier in (("plant_fmu", "snake_plant", "SnakePlant"),
                                        ("controller_fmu", "snake_controller", "SnakeController"),
                                        ("guidance_fmu", "snake_guidance", "SnakeGuidance")):
        files = {p.name for p in (ROOT / folder / package).iterdir()}
        assert {"variables.py", "messages.py", "kernel.c", "kernel.h", "fmu_model.c"} <= files, folder
        assert (ROOT / folder / f"{identifier}.py").exists() and (ROOT / folder / "spec.py").exists()
        spec = importlib.import_module(f"{folder}.spec")
        assert "kernel_layout.h" in spec.kernel_headers(None)
        names = [p.name for p in spec.SPEC.c_sources]
        assert names[0] == "kernel.c" and names[-1] == "fmu_model.c", names
