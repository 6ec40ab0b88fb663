"""Run system.ssp in every master (project, fmpy container, libcosim, ecos, ecos CLI, fmpy's
minimal runner) and print final centre of mass and mean speed side by side.

    .venv/bin/python scripts/cross_tool.py [build/system.ssp]
"""
import sys

from ssp.foreign import compare, format_table

if __name__ == "__main__":
    ssp = sys.argv[1] if len(sys.argv) > 1 else "build/system.ssp"
    print(format_table(compare(ssp)))
