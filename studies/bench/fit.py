"""The bench row of the fit: plant.c_t, plant.c_n and plant.m (all links
tied) from a 20 s closed_loop record of the centre of mass and the joint angles, starting 30 %
off, on one core and with two workers; wall seconds, medians of ``repeats`` in turns."""
from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from .common import stats

TRUTH = {"plant.c_t": 0.13, "plant.c_n": 7.0, "plant.m": 1.2}
SPECS = ["plant.c_t=0.01:1:0.169", "plant.c_n=1:30:4.9", "plant.m=0.2:5:0.84"]
COLUMNS = ["plant.w_x", "plant.w_y"] + [f"plant.phi[{i}]" for i in range(1, 6)]


def fit_times(ssp, repeats=3) -> dict:
    """Wall seconds of the fit with 1 and 2 workers, its largest relative error and runs."""
    from studies.fit import fit, record_run
    walls: dict = {1: [], 2: []}
    with tempfile.TemporaryDirectory() as tmp:
        path = record_run(ssp, "closed_loop", TRUTH, COLUMNS, Path(tmp) / "record.csv")
        for _ in range(repeats):
            for workers in walls:
                t0 = time.perf_counter()
                result = fit(ssp, path, SPECS, "closed_loop", workers=workers)
                walls[workers].append(time.perf_counter() - t0)
    error = float(np.max(np.abs(result.estimates / np.array([TRUTH[n] for n in result.names]) - 1)))
    return {"one_core_s": stats(walls[1]), "two_workers_s": stats(walls[2]), "relative_error": error,
            "model_runs": result.evaluations}


def format_fit(r: dict) -> list[str]:
    """The rows, against the targets (60 s on one core, 30 s with two workers)."""
    one, two = r["one_core_s"]["median"], r["two_workers_s"]["median"]
    ok = lambda good: "met" if good else "not met"
    return ["| fit of c_t, c_n, m (20 s closed_loop record, start 30 % off) | value | target |", "|---|---|---|",
            f"| one core [s] | {one:.2f} | < 60: {ok(one < 60)} |",
            f"| two workers [s] | {two:.2f} | < 30: {ok(two < 30)} |",
            f"| largest relative error of the estimates; model runs | {r['relative_error']:.1e}; "
            f"{r['model_runs']} | |"]
