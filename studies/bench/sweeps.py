"""Sweeps: variants per minute with local workers, the per-variant overhead outside stepping, the
rates per build and output format.
"""
from __future__ import annotations

import statistics
import tempfile
import time

from .common import stats


def sweep_throughput(ssp, n_variants=40, workers=(1, 2)):
    """Variants per minute of the 20 s closed loop (distinct v_ref, so nothing is resumed),
    through studies.sweep with local worker processes (pool start-up included)."""
    from ..sweep import run_sweep
    rates = {}
    for w in workers:
        with tempfile.TemporaryDirectory() as tmp:
            variants = [{"v_ref": 0.6 + 0.01 * k + 0.001 * w} for k in range(n_variants)]
            t0 = time.perf_counter()
            run_sweep(ssp, variants, tmp, workers=w, progress=False)
            rates[w] = n_variants / (time.perf_counter() - t0) * 60.0
    return rates


def sweep_overhead(ssp, n_variants=8):
    """Per-variant overhead outside stepping in one worker: a sweep variant's wall time
    (studies.sweep.run_variant: set-up, run, metrics) against the stepping time of the same
    run (the master's step loop: doSteps, exchanges and its checks at each step)."""
    from cosim.master import simulate
    from cosim.system import cached_system

    from ..sweep import run_variant
    system = cached_system(ssp)
    walls, stepping = [], []
    run_variant(ssp, "closed_loop", system.resolve({"v_ref": 0.55}))       # warm-up
    for k in range(n_variants):
        values = system.resolve({"v_ref": 0.6 + 0.03 * k})
        t0 = time.perf_counter()
        run_variant(ssp, "closed_loop", values)
        walls.append(time.perf_counter() - t0)
        timings = {}
        simulate(ssp, "closed_loop", start_values={"controller.v_ref": 0.6 + 0.03 * k}, timings=timings)
        stepping.append(timings["loop"])
    wall, step = statistics.median(walls), statistics.median(stepping)
    return {"variant_wall_s": stats(walls), "stepping_s": stats(stepping),
            "overhead": wall / step - 1.0}


def sweep_rates(ssps: dict, n_variants=12) -> dict:
    """Variants per minute with one worker (the pool's start-up included), per route:
    {name: (archive, result format)}."""
    from ..sweep import run_sweep
    rates = {}
    for k, (name, (ssp, fmt)) in enumerate(ssps.items()):
        with tempfile.TemporaryDirectory() as tmp:
            variants = [{"v_ref": 0.6 + 0.01 * j + 0.0001 * k} for j in range(n_variants)]
            t0 = time.perf_counter()
            run_sweep(ssp, variants, tmp, workers=1, progress=False, result_format=fmt)
            rates[name] = n_variants / (time.perf_counter() - t0) * 60.0
    return rates
