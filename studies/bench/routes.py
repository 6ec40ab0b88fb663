"""The routes a closed loop takes: through the project master (each build), fmpy's CLI, the
command line's start, the C host, the kernels alone in one C program (the limit), the per-
component costs, set-up, memory and accuracy.
"""
from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ssp import wiring

from .common import in_subprocess, per_call_us, repeat, stats
from .sweeps import sweep_rates


def master_run(ssp, repeats=5, warmup=1, parameter_set="closed_loop"):
    """Wall time and per-step split of a set (the closed loop) through the project master."""
    from cosim.master import simulate
    walls, splits = [], []
    for _ in range(warmup):
        simulate(ssp, parameter_set)
    for _ in range(repeats):
        timings = {}
        t0 = time.perf_counter()
        result = simulate(ssp, parameter_set, timings=timings)
        walls.append(time.perf_counter() - t0)
        splits.append(timings)
    return summarise_master(walls, splits, float(result["time"][-1] - result["time"][0]))


def summarise_master(walls, splits, run_time: float = wiring.STOP_TIME) -> dict:
    """Statistics of master runs (wall seconds, and the ``timings`` of each) of ``run_time``
    simulated seconds."""
    steps = splits[0]["steps"]
    per_step = {key: stats([1e6 * s[key] / steps for s in splits])
                for key in ("plant", "controller", "exchange")}
    per_step["total"] = stats([1e6 * w / steps for w in walls])
    per_step["checks"] = stats([1e6 * (s["loop"] - s["plant"] - s["controller"] - s["exchange"])
                                 / steps for s in splits])
    per_step["setup_and_teardown"] = stats([1e6 * (w - s["loop"]) / steps
                                             for w, s in zip(walls, splits)])
    return {"wall_s": stats(walls), "rtf": stats([run_time / w for w in walls]), "run_time": run_time,
            "steps": steps, "per_step_us": per_step, "walls": walls, "splits": splits}


def merged(runs: list) -> dict:
    """One summary of several master_run results (their samples pooled)."""
    return summarise_master([w for r in runs for w in r["walls"]],
                            [s for r in runs for s in r["splits"]], runs[0].get("run_time", wiring.STOP_TIME))


def fmpy_cli_run(ssp, repeats=7, warmup=1):
    """The whole ``fmpy simulate SSP`` command (the container FMU at the archive's root), its
    start-up (the same command for one step) and the same command with ``--output-file`` (fmpy
    then writes its CSV). The three run in turns, so that a slow spell of the machine hits all;
    the time without start-up is the median of the pairs' differences, and so is the CSV's."""
    fmpy_exe = str(Path(sys.executable).with_name("fmpy"))
    times = {"whole": [], "one": [], "csv": []}
    with tempfile.TemporaryDirectory() as tmp:
        whole = [fmpy_exe, "simulate", str(ssp)]
        commands = {"whole": whole, "one": whole + ["--stop-time", repr(wiring.STEP_SIZE)],
                    "csv": whole + ["--output-file", os.path.join(tmp, "out.csv")]}
        for _ in range(warmup):
            subprocess.run(whole, check=True, capture_output=True)
        for _ in range(repeats):
            for key, cmd in commands.items():
                t0 = time.perf_counter()
                subprocess.run(cmd, check=True, capture_output=True)
                times[key].append(time.perf_counter() - t0)
    walls, starts = times["whole"], times["one"]
    without = statistics.median(w - s for w, s in zip(walls, starts))
    return {"wall_s": stats(walls), "rtf": stats([wiring.STOP_TIME / w for w in walls]),
            "startup_s": stats(starts),
            "startup_share": statistics.median(starts) / statistics.median(walls),
            "rtf_without_startup": wiring.STOP_TIME / max(without, 1e-9),
            "csv_s": statistics.median(c - w for c, w in zip(times["csv"], walls))}


def cli_start(ssp, repeats=7, warmup=1):
    """Wall seconds of ``snake-cosim --help``, ``snake-cosim run SSP`` (the 20 s closed loop, no
    output file) and ``fmpy simulate SSP``, run in turns (a slow spell hits all three alike)."""
    exe = lambda name: str(Path(sys.executable).with_name(name))
    commands = {"help": [exe("snake-cosim"), "--help"], "run": [exe("snake-cosim"), "run", str(ssp)],
                "fmpy": [exe("fmpy"), "simulate", str(ssp)]}
    times = {key: [] for key in commands}
    for k in range(warmup + repeats):
        for key, cmd in commands.items():
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True)
            if k >= warmup:
                times[key].append(time.perf_counter() - t0)
    return {key: stats(samples) for key, samples in times.items()} | {
        "run_over_fmpy": statistics.median(r / f for r, f in zip(times["run"], times["fmpy"]))}


def in_process_baseline(n_links=6, repeats=5, warmup=1):
    """Same model and controller, same method and step, no FMUs and no master."""
    from controller_fmu.snake_controller import ControllerSettings, HierarchicalController
    from fmu_framework.table import layout
    from plant_fmu.snake_plant import SnakeModel, SnakeParameters, variables
    from plant_fmu.snake_plant.model import OutputMap

    def run():
        model = SnakeModel(SnakeParameters.uniform(n_links))
        ctrl = HierarchicalController(n_links - 1, ControllerSettings())
        lay = layout(variables.TABLE, variables.sizes(n_links), "output")
        outputs = OutputMap(model, lay)
        y = np.zeros(max(s.stop for s in lay.values()))
        u = np.zeros(n_links - 1)
        q = model.initial_state()
        h, n = wiring.STEP_SIZE, int(round(wiring.STOP_TIME / wiring.STEP_SIZE))
        phi, phi_dot, xi, v = y[lay["phi"]], y[lay["phi_dot"]], lay["xi"].start, lay["v"].start
        for _ in range(n):
            outputs.fill(y, q, u)
            u = ctrl.evaluate(phi, phi_dot, y[xi], y[v])[0].copy()
            ctrl.advance(phi, phi_dot, y[xi], y[v], h)
            q = model.step(q, u, h)
        return q

    walls = repeat(run, repeats, warmup)
    return {"wall_s": stats(walls), "rtf": stats([wiring.STOP_TIME / w for w in walls]),
            "walls": walls}


def peak_rss_mb(ssp):
    """Peak resident memory of a fresh process that runs the closed loop once."""
    # VmHWM, not ru_maxrss: ru_maxrss survives exec, so it would count the (large) benchmark
    # process the child was forked from
    code = ("from cosim.master import simulate; "
            f"simulate({str(ssp)!r}, 'closed_loop'); "
            "print(next(l.split()[1] for l in open('/proc/self/status') if l.startswith('VmHWM')))")
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    return int(out.stdout.strip().splitlines()[-1]) / 1024.0


def component_costs(ssp, repeats=5, number=2000):
    """Per component, in steady state: its doStep plus the get/set the master makes on it in
    one step (controller: set inputs, get outputs, which evaluates the feedthrough, doStep)."""
    from cosim.loaded import LoadedSystem
    from cosim.plan import exchange, plan_exchange
    from cosim.run import resolve_run
    run = resolve_run(ssp, "closed_loop", None, None, None, 1.0, "gauss-seidel")
    loaded = LoadedSystem(run.system)
    loaded.run(run)
    plan = plan_exchange(run.system, loaded.instances, "gauss-seidel")
    row = np.zeros(1 + len(plan.columns))
    exchange(plan, row, 0.0)
    out = {}
    try:
        for comp in loaded.order:
            inst = loaded.instances[comp]
            sets = [s for s in plan.stages if s.kind == "set" and s.instance is inst]
            reads = [s for s in plan.stages if s.kind == "get" and s.instance is inst]

            def once(inst=inst, sets=sets, reads=reads):
                for stage in sets + reads:
                    stage.run(row, 0.5)
                inst.do_step_raw(inst.fmu.component, 0.5, 0.01, 1)
            out[comp] = per_call_us(once, repeats, number)
    finally:
        loaded.close()
    return out


def setup_times(ssp, repeats=7):
    """Set-up of a one-step run in a fresh process: the first run there (extraction,
    instantiation, SSD validation) and the median of later ones (FMUs kept loaded, reset)."""
    code = (
        "import time, json, sys; from cosim.master import simulate; t = []\n"
        f"for _ in range({repeats + 1}):\n"
        "    t0 = time.perf_counter(); simulate(sys.argv[1], 'closed_loop', stop_time=0.01); "
        "t.append(time.perf_counter() - t0)\n"
        "print(json.dumps(t))")
    out = subprocess.run([sys.executable, "-c", code, str(ssp)], check=True, capture_output=True,
                         text=True)
    t = json.loads(out.stdout.strip().splitlines()[-1])
    return {"first_ms": 1e3 * t[0], "later_ms": stats([1e3 * x for x in t[1:]])}


def c_host_run(ssp, repeats=5) -> dict:
    """The closed loop in the C host (cosim.c_host, no Python in the process): µs per step of
    its stepping (exchanges and doSteps; writing its CSV excluded), the final centre of mass."""
    from cosim.c_host import run_c_host
    samples, final = [], None
    for _ in range(repeats):
        cols, seconds = run_c_host(ssp, "closed_loop", wiring.STEP_SIZE, wiring.STOP_TIME,
                                   watch={"x": "plant.w_x", "y": "plant.w_y"})
        samples.append(1e6 * seconds / (len(cols["time"]) - 1))
        final = [float(cols["x"][-1]), float(cols["y"][-1])]
    return {"per_step_us": stats(samples), "samples": samples, "final_com": final}


def _compile_limit() -> Path:
    """cosim/c_host/limit.c with both kernels, each with its generated layout header, by the
    one compile path (fmu_framework.compiler: the kernels as objects, then the program)."""
    from controller_fmu.snake_controller import kernel as ckernel
    from controller_fmu.spec import kernel_headers
    from fmu_framework.compiler import compile_c, source_files
    from plant_fmu.snake_plant import kernel as pkernel
    from plant_fmu.spec import kernel_headers as plant_headers
    root = Path(__file__).resolve().parents[2]
    kernels = (("plant", pkernel.SOURCE, plant_headers()),
               ("controller", ckernel.SOURCE, kernel_headers()))
    objects = {f"{name}.o": compile_c(source_files(source, **headers), [source.name], f"{name}.o",
                                      "object").read_bytes() for name, source, headers in kernels}
    limit = root / "cosim" / "c_host" / "limit.c"
    return compile_c({**source_files(limit), **objects}, [limit.name, *objects], "limit", "program",
                     include_dirs=[root / "plant_fmu", root / "controller_fmu"])


def kernel_limit(n_links=6, repeats=5) -> dict | None:
    """The closed loop (the paper's, 20 s) as one C program calling the kernels directly
    (cosim/c_host/limit.c): µs per step, and the final centre of mass (the routes through FMUs
    must land there too). None without a C compiler."""
    import struct

    from controller_fmu.snake_controller import kernel as ckernel
    from controller_fmu.snake_controller.controller import ControllerSettings
    from fmu_framework.compiler import NativeBuildError
    from fmu_framework.table import layout
    from plant_fmu.snake_plant import SnakeModel, SnakeParameters, kernel, variables
    try:
        exe = _compile_limit()
    except NativeBuildError:
        return None
    model = SnakeModel(SnakeParameters.uniform(n_links))
    params = kernel.pack(model)
    settings = ControllerSettings()
    values = [float(getattr(settings, name)) for name in ckernel.SETTINGS]
    out = layout(variables.TABLE, variables.sizes(n_links), "output")
    at = [out[k].start if k in out else -1 for k in kernel.OUTPUT_ORDER]
    steps = int(round(wiring.STOP_TIME / wiring.STEP_SIZE))
    with tempfile.TemporaryDirectory(prefix="snake_limit_") as tmp:
        data = (struct.pack("5i", n_links, len(params), len(values), steps, max(o.stop for o in out.values()))
                + struct.pack("d", wiring.STEP_SIZE) + np.asarray(params, float).tobytes()
                + np.asarray(values, float).tobytes() + model.initial_state().tobytes()
                + np.asarray(at, np.int32).tobytes())
        (Path(tmp) / "input").write_bytes(data)
        runs = [subprocess.run([str(exe), str(Path(tmp) / "input")], check=True, capture_output=True,
                               text=True).stdout.split() for _ in range(repeats)]
    return {"per_step_us": stats([1e6 * float(r[0]) for r in runs]),
            "final_com": [float(runs[0][1]), float(runs[0][2])]}


def native_routes(native_ssp, python_ssp, rounds=3, repeats=3, quick=False) -> dict:
    """The comparison, measured in one run: the closed loop through the project master
    with the native pair (its C stepping loop, and its Python loop), with the pythonfmu pair
    (kernel build, patched wrapper); ``fmpy simulate`` of the native archive; the C host; the
    kernels in one C program (the limit); sweeps per worker (pythonfmu + CSV, native + CSV,
    native + npz)."""
    runs = {"native pair": [], "native pair, Python loop": [], "pythonfmu pair": []}
    for _ in range(rounds):          # interleaved: a slow spell of the machine hits all alike
        runs["native pair"].append(in_subprocess(master_run, str(native_ssp), repeats=repeats))
        runs["native pair, Python loop"].append(in_subprocess(master_run, str(native_ssp), repeats=repeats,
                                                              env={"COSIM_PYTHON_LOOP": "1"}))
        runs["pythonfmu pair"].append(in_subprocess(master_run, str(python_ssp), repeats=repeats))
    master = {name: merged(r) for name, r in runs.items()}
    n = 4 if quick else 12
    return {"master": {k: {"per_step_us": v["per_step_us"], "wall_s": v["wall_s"], "rtf": v["rtf"]}
                       for k, v in master.items()},
            "fmpy_simulate": fmpy_cli_run(native_ssp, repeats=3 if quick else 7),
            "c_host": c_host_run(native_ssp, repeats=3 if quick else 5),
            "limit": kernel_limit(repeats=3 if quick else 5),
            "sweep": sweep_rates({"pythonfmu pair, CSV": (python_ssp, "csv"),
                                  "native pair, CSV": (native_ssp, "csv"),
                                  "native pair, npz": (native_ssp, "npz")}, n_variants=n)}


def accuracy(ssp):
    """Final centre of mass at the default step against a run at a 1 ms step."""
    from cosim.master import simulate
    ref = simulate(ssp, "closed_loop", step_size=0.001)
    run = simulate(ssp, "closed_loop")
    a = np.array([run["plant.w_x"][-1], run["plant.w_y"][-1]])
    b = np.array([ref["plant.w_x"][-1], ref["plant.w_y"][-1]])
    return {"final_com_rel_error_vs_1ms": float(np.linalg.norm(a - b) / np.linalg.norm(b))}
