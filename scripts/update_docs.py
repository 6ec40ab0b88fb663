"""Thin shell over studies.docs: regenerate the interface tables of docs/interfaces.md from the
variable tables (and the container FMU of build/, whose table comes from its description), the
sets of docs/running.md, the layers of docs/architecture.md (from the import contracts), and
every figure and table of the README and docs from docs/evidence.json (their evidence markers);
with --screenshot, the README's picture of the viewer (docs/images/viewer.png, headless Chromium)."""
import argparse
import sys
from pathlib import Path

from fmu_framework.atomic import write_text
from studies.docs import (
    LAYERS,
    SETS,
    layer_section,
    project_tables,
    render_pages,
    set_tables,
    update_page,
    viewer_screenshot,
)

if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--build", default="build", help="folder of a build (make build)")
    p.add_argument("--page", default="docs/interfaces.md")
    p.add_argument("--screenshot", action="store_true",
                   help="also make docs/images/viewer.png from the build's obstacle_aided.ssp (needs chromium)")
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
    if a.screenshot:
        shot = viewer_screenshot(Path(a.build) / "obstacle_aided.ssp")
        print(f"{shot}: the viewer's screenshot" if shot else "no chromium here: the viewer's screenshot not made")
    sys.exit(0)
