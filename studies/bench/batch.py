"""The bench rows of the batch runner (issue #34, point 1), in one run on the 20 s closed loop
at n = 6: the median stepping time of one variant (the master's step loop alone), the batch API
(cosim.batch.run_batch, in-memory results of the centre of mass and the joint angles) per
variant, and ``snake-cosim sweep build/system.ssp`` over 500 variants with ``--workers 1
--format npz``, its whole wall time per variant (pool start-up and writing included); each
against the stepping."""
from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

from .common import stats

#: the issue's targets: batch API <= 1.2 x the stepping, the sweep <= 1.5 x
BATCH_TARGET, SWEEP_TARGET = 1.2, 1.5
SIGNALS = ["plant.w_x", "plant.w_y"] + [f"plant.phi[{i}]" for i in range(1, 6)]


def stepping_s(ssp, repeats=10) -> list[float]:
    """The closed loop's step loop (``timings["loop"]``) of ``repeats`` runs, seconds each."""
    from cosim.master import simulate
    loops = []
    for i in range(repeats):
        timings: dict = {}
        simulate(ssp, "closed_loop", start_values={"controller.v_ref": 0.5 + 0.01 * i}, timings=timings)
        loops.append(timings["loop"])
    return loops


def batch_s(ssp, variants=10) -> float:
    """run_batch's wall seconds per variant (in-memory results of SIGNALS)."""
    from cosim.batch import run_batch
    t0 = time.perf_counter()
    runs = run_batch(ssp, [{"controller.v_ref": 0.5 + 0.01 * i} for i in range(variants)], "closed_loop", SIGNALS)
    assert all(r.status == "ok" for r in runs)
    return (time.perf_counter() - t0) / variants


def sweep_s(ssp, variants=500) -> float:
    """The whole sweep command's wall seconds per variant (one worker, npz)."""
    with tempfile.TemporaryDirectory(prefix="snake_bench_sweep_") as tmp:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "snake_cli", "sweep", str(ssp), "--set", "closed_loop", "--grid",
                        f"v_ref=0.5:1.5:{variants}", "--workers", "1", "--format", "npz", "--out",
                        str(Path(tmp) / "sweep"), "--no-progress"], check=True, capture_output=True)
        return (time.perf_counter() - t0) / variants


def batch_rows(ssp, rounds=2, turns=10) -> dict:
    """Stepping and batch in ``turns`` alternating chunks of 10 runs (a slow spell of the shared
    machine hits both alike), then per round a 500-variant sweep between two stepping chunks;
    medians, and the ratios of the medians measured alongside."""
    from cosim.master import simulate
    simulate(ssp, "closed_loop")
    step, batch = [], []
    for _ in range(turns):
        step += stepping_s(ssp)
        batch.append(batch_s(ssp))
    s, b = stats(step)["median"], stats(batch)["median"]
    sweeps, around = [], []
    for _ in range(rounds):
        before = stepping_s(ssp)
        sweeps.append(sweep_s(ssp))
        around.append(stats(before + stepping_s(ssp))["median"])
    w, s_w = stats(sweeps)["median"], stats(around)["median"]
    return {"stepping_ms": 1e3 * s, "batch_ms": 1e3 * b, "sweep_ms": 1e3 * w, "sweep_stepping_ms": 1e3 * s_w,
            "batch_ratio": b / s, "sweep_ratio": w / s_w, "sweep_per_minute": 60.0 / w}


def format_batch(r: dict) -> list[str]:
    """The rows against the targets."""
    ok = lambda good: "met" if good else "not met"
    return ["| batch runner (20 s closed loop, n = 6) | value | target |", "|---|---|---|",
            f"| stepping of one variant (the master's step loop) [ms] | {r['stepping_ms']:.2f} | |",
            f"| batch API (run_batch, in memory) per variant [ms], / stepping | {r['batch_ms']:.2f}, "
            f"{r['batch_ratio']:.2f} | ≤ {BATCH_TARGET:g}: {ok(r['batch_ratio'] <= BATCH_TARGET)} |",
            f"| `sweep` 500 variants, --workers 1 --format npz, per variant [ms], / stepping around it "
            f"({r['sweep_stepping_ms']:.2f} ms) | {r['sweep_ms']:.2f}, {r['sweep_ratio']:.2f} | "
            f"≤ {SWEEP_TARGET:g}: {ok(r['sweep_ratio'] <= SWEEP_TARGET)} |",
            f"| … variants a minute | {r['sweep_per_minute']:.0f} | ≥ 2000: {ok(r['sweep_per_minute'] >= 2000)} |"]
