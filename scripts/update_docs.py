"""Thin shell over studies.docs: regenerate the interface tables of docs/interfaces.md from the
variable tables (and the container FMU of build/, whose table comes from its description), the
sets of docs/running.md, the layers of docs/architecture.md (from the import contracts), and
every figure and table of the README and docs from docs/evidence.json (their evidence markers)."""
import argparse
import sys
from pathlib import Path

from fmu_framework.atomic import write_text
from studies.docs import LAYERS, SETS, layer_section, project_tables, render_pages, set_tables, update_page

if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--build", default="build", help="folder of a build (make build)")
    p.add_argument("--page", default="docs/interfaces.md")
    a = p.parse_args()
    built = {c: f"{a.build}/{name}.fmu" for c, name in (("plant", "SnakePlant"), ("controller",
             "SnakeController"), ("guidance", "SnakeGuidance"), ("container", "SnakeRobot"))}
    for page, section, text in ((a.page, None, project_tables(built)), ("docs/running.md", SETS, set_tables()),
                                ("docs/architecture.md", LAYERS, layer_section(Path(".")))):
        changed = update_page(page, text, *(() if section is None else (section,)))
        print(f"{page}: {'updated' if changed else 'already up to date'}")
    for page, text in render_pages(Path(".")).items():
        if page.read_text() != text:
            write_text(page, lambda f, text=text: f.write(text))
            print(f"{page}: evidence rendered")
    sys.exit(0)
