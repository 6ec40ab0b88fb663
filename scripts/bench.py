"""Benchmark: prints a table (Markdown) and writes JSON.

    .venv/bin/python scripts/bench.py [--ssp build/system.ssp] [--json build/bench.json] [--quick]

Thin shell over :mod:`ssp.benchmark` (builds build/system.ssp first if it is missing).
"""
import argparse
from pathlib import Path

from ssp.benchmark import format_report, run_all, write_json

if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--ssp", default="build/system.ssp")
    p.add_argument("--json", default="build/bench.json")
    p.add_argument("--quick", action="store_true", help="fewer repeats, n = 6 and 12 only")
    a = p.parse_args()
    if not Path(a.ssp).exists():
        from ssp.package import build_all
        build_all(Path(a.ssp).parent)
    result = run_all(a.ssp, quick=a.quick)
    print(format_report(result))
    print(f"\nJSON: {write_json(result, a.json)}")
