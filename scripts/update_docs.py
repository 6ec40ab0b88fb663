"""Thin shell over studies.docs: regenerate the interface tables of docs/interfaces.md from the
variable tables (and the container FMU of build/, whose table comes from its description), the
sets of docs/running.md, and every figure and table of the README and docs from
docs/evidence.json (their evidence markers)."""
import argparse
import sys

from studies.docs import SETS, project_tables, set_tables, update_page

if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--build", default="build", help="folder of a build (make build)")
    p.add_argument("--page", default="docs/interfaces.md")
    a = p.parse_args()
    built = {c: f"{a.build}/{name}.fmu" for c, name in (("plant", "SnakePlant"), ("controller",
             "SnakeController"), ("guidance", "SnakeGuidance"), ("container", "SnakeRobot"))}
    changed = update_page(a.page, project_tables(built))
    print(f"{a.page}: {'updated' if changed else 'already up to date'}")
    changed = update_page("docs/running.md", set_tables(), SETS)
    print(f"docs/running.md: {'updated' if changed else 'already up to date'}")
    from pathlib import Path

    from fmu_framework.atomic import write_text
    from studies.docs import render_pages
    for page, text in render_pages(Path(".")).items():
        if page.read_text() != text:
            write_text(page, lambda f, text=text: f.write(text))
            print(f"{page}: evidence rendered")
    sys.exit(0)
