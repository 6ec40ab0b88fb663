"""Build ``SnakePlant.fmu``: ``python -m plant_fmu.build [--n-links N] [--out PATH]``."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from plant_fmu.snake_plant.model import ModelInputError, check_link_count
from ssp.fmu_build import build_fmu
from ssp.wiring import DEFAULT_EXPERIMENT

HERE = Path(__file__).resolve().parent


def build_plant_fmu(dest="build/SnakePlant.fmu", n_links: int = 6) -> Path:
    """Build the plant FMU with ``n_links`` links (2..64); raises ModelInputError otherwise."""
    n = check_link_count(n_links)
    return build_fmu(HERE / "SnakePlant.py", HERE / "snake_plant", Path(dest),
                     config_name="snake_plant_build.json", config={"n_links": n},
                     default_experiment=DEFAULT_EXPERIMENT,
                     canGetAndSetFMUstate=True, canSerializeFMUstate=True)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--n-links", type=int, default=6, help="number of links n (2..64)")
    parser.add_argument("--out", default="build/SnakePlant.fmu")
    args = parser.parse_args(argv)
    try:
        print(build_plant_fmu(args.out, args.n_links))
    except ModelInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
