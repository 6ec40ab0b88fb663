"""Build ``SnakeController.fmu``: ``python -m controller_fmu.build [--n-links N] [--out PATH]``."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from plant_fmu.snake_plant.model import ModelInputError, check_link_count
from ssp.fmu_build import build_fmu
from ssp.wiring import DEFAULT_EXPERIMENT

HERE = Path(__file__).resolve().parent


def build_controller_fmu(dest="build/SnakeController.fmu", n_links: int = 6) -> Path:
    """Build the controller FMU for a snake of ``n_links`` links (n-1 joints)."""
    n = check_link_count(n_links)
    return build_fmu(HERE / "SnakeController.py", HERE / "snake_controller", Path(dest),
                     config_name="snake_controller_build.json", config={"n_joints": n - 1},
                     default_experiment=DEFAULT_EXPERIMENT,
                     canGetAndSetFMUstate=True, canSerializeFMUstate=True)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--n-links", type=int, default=6, help="number of links n (2..64)")
    parser.add_argument("--out", default="build/SnakeController.fmu")
    args = parser.parse_args(argv)
    try:
        print(build_controller_fmu(args.out, args.n_links))
    except ModelInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
