"""The hash of every column of every set of both archives (the native FMUs, n = 6): recorded
once on main before a restructuring (commit b043681) into tests/data/set_hashes.json,
held bit for bit by tests/test_set_hashes.py from then on.

Re-record (only where an issue changes a set's results on purpose):
``python -m tests.set_hashes build tests/data/set_hashes.json``."""
from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np


def column_hashes(result) -> dict[str, str]:
    """{column: SHA-256 of its float64 bytes} of a run's result."""
    return {name: hashlib.sha256(np.ascontiguousarray(result[name], dtype="<f8").tobytes()).hexdigest()
            for name in result.dtype.names}


def archive_hashes(ssp: Path) -> dict[str, dict[str, str]]:
    """{set: column hashes} of every parameter set of the archive ``ssp``, each run with the
    project master at the archive's own experiment."""
    from cosim.master import simulate
    from cosim.system import cached_system
    return {name: column_hashes(simulate(ssp, name)) for name in cached_system(ssp).parameter_set_names}


def main(build_dir: str, out: str) -> None:
    """Build the native FMUs (n = 6) into ``build_dir`` and write the hashes of both archives."""
    from ssp.build import build_all
    built = build_all(build_dir, n_links=6, flavour="native", fmi3=False)
    hashes = {Path(built[key]).name: archive_hashes(Path(built[key])) for key in ("ssp", "path_following_ssp")}
    Path(out).write_text(json.dumps(hashes, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main(*sys.argv[1:3])
