"""The documentation: a short README with the two commands, the interface tables of a fresh
build, a site that mkdocs builds with --strict, and every command in it runs."""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from studies.docs import SETS, interface_table, page_section, project_tables, set_tables

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
PAGES = sorted((ROOT / "docs").glob("*.md"))


def test_interface_tables_match_the_built_fmus(built):
    """The page holds the tables generated from the variable tables, and each FMU's model
    description, written by the build from its table, gives the same table."""
    assert page_section(ROOT / "docs" / "interfaces.md") == project_tables(built)
    from ssp.wiring import SPECS
    for comp, identifier in (("plant", "SnakePlant"), ("controller", "SnakeController"),
                             ("guidance", "SnakeGuidance")):
        spec = SPECS[identifier]
        assert interface_table(built[comp], spec.table, spec.sizes(6)) == interface_table(built[comp])


def test_the_sets_table_is_the_archives_sets():
    """docs/running.md lists every set of every archive, from the system declarations."""
    section = page_section(ROOT / "docs" / "running.md", SETS)
    assert section == set_tables()
    from ssp.wiring import SYSTEMS
    assert all(f"| `{name}`" in section for system in SYSTEMS.values() for name in system.parameter_sets)


def test_readme_starts_with_the_two_commands_and_stays_short():
    lines = [ln for ln in README.read_text().splitlines() if ln.strip()]
    assert lines[1] == "```sh"
    assert lines[2].startswith("make run ") and lines[3].startswith("make test ") and lines[4] == "```"
    assert len(README.read_text().splitlines()) <= 250


def test_every_page_is_linked_and_every_link_resolves():
    text = README.read_text()
    linked = set(re.findall(r"\]\((docs/[^)#]+)\)", text))
    assert {f"docs/{p.name}" for p in PAGES} - {"docs/index.md"} <= linked
    assert all((ROOT / link).exists() for link in linked | set(re.findall(r"\]\((docs/images/[^)]+)\)", text)))


@pytest.mark.slow
def test_the_site_builds_strictly(tmp_path):
    mkdocs = Path(sys.executable).with_name("mkdocs")
    proc = subprocess.run([str(mkdocs), "build", "--strict", "--site-dir", str(tmp_path / "site")],
                          cwd=ROOT, capture_output=True, text=True, env={**os.environ, "NO_MKDOCS_2_WARNING": "1"})
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert (tmp_path / "site" / "interfaces" / "index.html").exists()


def shell_blocks():
    """(page, block) of every ```sh block of the README and the docs: what a reader runs."""
    for page in [README, *PAGES]:
        for block in re.findall(r"^```sh\n(.*?)^```", page.read_text(), re.S | re.M):
            yield page.relative_to(ROOT).as_posix(), block


#: commands a test cannot run: the test suite itself (it is what runs this test)
NOT_FROM_A_TEST = ("make test",)


#: what the test makes cheaper than a reader's run: the report's animation with 8 frames, not 100
#: (its frames are tested in tests/studies/test_report.py; the command line is the reader's)
QUICKER = {"REPORT_FRAMES": "8"}
#: make targets whose work the suite runs in tests of its own (the report: test_report.py,
#: test_beyond, test_paper_reports_every_file_it_built; the design: test_design.py; the obstacle
#: study: test_obstacle_evaluation.py): the docs'
#: command is run as make's dry run, and every command line of its recipe must parse as the CLI
#: takes it (options, choices, types) - a renamed option or command fails here
DRY_RUN = ("report", "design", "study-obstacles")

#: make in the test's folder takes the set-up as done (its stamps are the repository's .venv's:
#: a set-up run from the test's folder would install the project from it)
SET_UP = "make() { command make -o .venv/.run -o .venv/.dist -o .venv/.test \"$@\"; }\n"


def check_recipe(text: str) -> None:
    """Every ``python -m snake_cli ...`` line of a make recipe parses as the CLI takes it."""
    import shlex

    from snake_cli.main import build_parser
    lines = [shlex.split(line)[3:] for line in text.splitlines() if " -m snake_cli " in line]
    assert lines, f"no command line in the recipe:\n{text}"
    for argv in lines:
        build_parser([argv[0]]).parse_args(argv)        # argparse exits on what it refuses


#: the options by which a command names what it makes
MAKES = ("--out", "--output-file", "--plot", "--json", "--out-dir", "--resultFile", "--output")


def named_outputs(script: str) -> list[str]:
    """The files and folders the script's commands say they make (``--out X``, ``--plot X``,
    ``--resultFile=X``, ...), as paths relative to the folder it runs in."""
    import shlex
    out = []
    for line in script.replace("\\\n", " ").splitlines():
        try:
            words = shlex.split(line, comments=True)
        except ValueError:                  # a quoted Python snippet: its own outputs are its business
            continue
        for k, word in enumerate(words):
            option, _, value = word.partition("=")
            if option in MAKES:
                value = value or (words[k + 1] if k + 1 < len(words) else "")
                if value and value != "-" and not value.startswith("$"):
                    out.append(value)
    return out


def test_the_named_outputs_of_a_command_are_read_from_its_options():
    script = ("snake-cosim run a.ssp --out r.csv --plot r.png  # a comment --out x\n"
              "fmpy simulate p.fmu --output-file=f.csv\nOMSimulator s.ssp --resultFile=oms.csv\nrun --out -")
    assert named_outputs(script) == ["r.csv", "r.png", "f.csv", "oms.csv"]


@pytest.mark.slow
@pytest.mark.parametrize("page,block", list(shell_blocks()),
                         ids=[f"{p}:{k}" for k, (p, _) in enumerate(shell_blocks())])
def test_every_command_in_the_docs_runs(page, block, tmp_path, built):
    """Each block runs as one bash script (set -e) from a folder of its own that sees the
    repository's .venv, .tools, Makefile, pyproject.toml and scripts, and a copy of the
    session's build as build/ (what the commands write stays out of the work tree and out of
    the repository's build/); every file or folder a command says it makes (its ``--out``,
    ``--plot``, ``--output-file``, ``--resultFile`` ...) is there afterwards, not empty."""
    script = "\n".join(ln for ln in block.splitlines()
                       if not ln.strip().startswith(NOT_FROM_A_TEST))
    if ".tools/omsimulator" in script and not (ROOT / ".tools" / "omsimulator").is_dir():
        pytest.skip("OMSimulator is not unpacked here (make test does where the machine has it)")
    shutil.copytree(Path(built["ssp"]).parent, tmp_path / "build")
    for name in (".venv", ".tools", "Makefile", "pyproject.toml", "scripts"):
        if (ROOT / name).exists():
            (tmp_path / name).symlink_to(ROOT / name)
    for target in DRY_RUN:
        script = re.sub(rf"^make {target}\b", f"make -n {target} > .recipe_{target}", script, flags=re.M)
    script = SET_UP + script
    proc = subprocess.run(["bash", "-e", "-c", script], cwd=tmp_path, capture_output=True, text=True,
                          timeout=900, env={**os.environ, "NO_MKDOCS_2_WARNING": "1", **QUICKER})
    assert proc.returncode == 0, f"{page}:\n{script}\n{proc.stderr[-1500:]}"
    for made in named_outputs(script):
        path = tmp_path / made
        assert path.exists() and (path.is_dir() or path.stat().st_size > 0), f"{page}: {made} not made"
    for recipe in tmp_path.glob(".recipe_*"):
        check_recipe(recipe.read_text())
    shutil.rmtree(tmp_path, ignore_errors=True)


def test_the_architecture_pages_layers_are_the_import_contracts():
    """docs/architecture.md's layer table is generated from pyproject.toml's import-linter
    contracts (make test checks them with lint-imports): the page says what is enforced."""
    from studies.docs import LAYERS, layer_section
    assert page_section(ROOT / "docs" / "architecture.md", LAYERS) == layer_section(ROOT)
    assert "`cosim` imports none of `plant_fmu`" in layer_section(ROOT)
