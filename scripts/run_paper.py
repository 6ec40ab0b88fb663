"""Main job: build the FMUs and system.ssp, run the paper's closed loop, write CSV and PNG.

Thin shell over :func:`ssp.cli.run_paper` (same as ``python -m ssp paper``).
"""
import argparse
import sys

from ssp.cli import main

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out-dir", default="build")
    args = parser.parse_args()
    sys.exit(main(["paper", "--out-dir", args.out_dir]))
