"""Thin shell over studies.docs: regenerate the interface tables of docs/interfaces.md from
built FMUs (default: build/*.fmu)."""
import argparse
import sys

from studies.docs import update_page

if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--plant", default="build/SnakePlant.fmu")
    p.add_argument("--controller", default="build/SnakeController.fmu")
    p.add_argument("--guidance", default="build/SnakeGuidance.fmu")
    p.add_argument("--container", default="build/SnakeRobot.fmu")
    p.add_argument("--page", default="docs/interfaces.md")
    a = p.parse_args()
    changed = update_page(a.page, a.plant, a.controller, a.guidance, a.container)
    print(f"{a.page}: {'updated' if changed else 'already up to date'}")
    sys.exit(0)
