"""The bench rows of the batch runner, in one run on the 20 s closed loop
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

from .common import cpu_ticks, stats, stolen_share

#: the targets: batch API <= 1.2 x the stepping, the sweep <= 1.5 x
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


def variant_profile(ssp, variants=30) -> dict:
    """Where one sweep variant's time goes, part by part, in this process (medians over
    ``variants``, ms): the stepping (the master's loop), the rest of run_variant (set-up,
    checks, metrics) and each file as studies.sweep.outputs.VariantFiles writes them (the SSV
    made, then written; the npz; the record: atomic, not fsync'd), and the sweep command's
    start-up and end (a sweep of one variant, less that variant's run)."""
    import json

    from cosim.master import simulate
    from cosim.results import write_result
    from cosim.system import as_system
    from fmu_framework.atomic import write_bytes, write_text
    from studies.sweep import run_variant, variant_ssv
    system = as_system(ssp)
    types, base = system.parameter_types(), system.set_values("closed_loop")
    parts: dict[str, list] = {k: [] for k in ("stepping", "run_rest", "ssv_made", "ssv_written", "npz", "record")}
    with tempfile.TemporaryDirectory(prefix="snake_bench_profile_") as tmp:
        for i in range(variants + 3):
            values = {"controller.v_ref": 0.5 + 0.01 * i}
            timings: dict = {}
            simulate(ssp, "closed_loop", start_values=values, timings=timings)
            t = [time.perf_counter()]
            record, result = run_variant(ssp, "closed_loop", values)
            t.append(time.perf_counter())
            ssv = variant_ssv(f"variant_{i}", base, record["values"], types)
            t.append(time.perf_counter())
            write_bytes(Path(tmp) / f"{i}.ssv", ssv, durable=False)       # as VariantFiles writes them
            t.append(time.perf_counter())
            write_result(result, Path(tmp) / f"{i}.npz", durable=False)
            t.append(time.perf_counter())
            write_text(Path(tmp) / f"{i}.meta.json", lambda f, r=record: json.dump(r, f, indent=1, default=float),
                       durable=False)
            t.append(time.perf_counter())
            if i >= 3:                                  # the first ones warm up
                d = [b - a for a, b in zip(t, t[1:])]
                for key, value in zip(("stepping", "run_rest", "ssv_made", "ssv_written", "npz", "record"),
                                      (timings["loop"], d[0] - timings["loop"], *d[1:])):
                    parts[key].append(value)
        one = []
        for _ in range(3):
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "snake_cli", "sweep", str(ssp), "--set", "closed_loop", "--grid",
                            "v_ref=0.5:0.5:1", "--workers", "1", "--format", "npz", "--out",
                            str(Path(tmp) / f"one{len(one)}"), "--no-progress"], check=True, capture_output=True)
            one.append(time.perf_counter() - t0)
    out = {key: 1e3 * stats(values)["median"] for key, values in parts.items()}
    out["result_shape"] = [len(result), len(result.dtype.names)]
    out["start_and_end"] = 1e3 * stats(one)["median"] - out["stepping"] - out["run_rest"]
    return out


def format_profile(p: dict) -> list[str]:
    """The parts of a variant's time as a table (one process, one after the other)."""
    rows_, columns = p["result_shape"]
    rows = [("stepping (the master's loop)", "stepping"),
            ("the rest of run_variant: set-up, checks, metrics", "run_rest"),
            ("the variant's SSV made", "ssv_made"),
            ("… written (atomic; a sweep's files are not fsync'd)", "ssv_written"),
            (f"its npz written ({rows_} rows x {columns} columns, {rows_ * columns * 8 / 1e6:.1f} MB)", "npz"),
            ("its record written", "record")]
    return (["| where a sweep variant's time goes (one after the other, in one process) | ms |", "|---|---|"]
            + [f"| {label} | {p[key]:.2f} |" for label, key in rows]
            + [f"| the sweep command's start-up and end, once a sweep (a one-variant sweep less its run) | "
               f"{p['start_and_end']:.0f} |"])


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
    sweeps, around, stolen = [], [], []
    for _ in range(rounds):
        before = stepping_s(ssp)
        ticks = cpu_ticks()
        sweeps.append(sweep_s(ssp))
        stolen.append(stolen_share(ticks, cpu_ticks()))
        around.append(stats(before + stepping_s(ssp))["median"])
    w, s_w = stats(sweeps)["median"], stats(around)["median"]
    return {"stepping_ms": 1e3 * s, "batch_ms": 1e3 * b, "sweep_ms": 1e3 * w, "sweep_stepping_ms": 1e3 * s_w,
            "batch_ratio": b / s, "sweep_ratio": w / s_w, "sweep_per_minute": 60.0 / w,
            "sweep_stolen": None if None in stolen else stats(stolen)["median"],
            "profile": variant_profile(ssp)}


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
            f"| … variants a minute | {r['sweep_per_minute']:.0f} | ≥ 2000: {ok(r['sweep_per_minute'] >= 2000)} |",
            f"| … CPU time the hypervisor took for other machines during that sweep | "
            f"{_share(r.get('sweep_stolen'))} | |", ""] + (format_profile(r["profile"]) if "profile" in r else [])


def _share(share: float | None) -> str:
    return "unknown (no /proc/stat)" if share is None else f"{100 * share:.0f} %"
