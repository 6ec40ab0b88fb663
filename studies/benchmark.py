"""Benchmark of the co-simulation: warm-up, repeats, medians; printed as tables and as JSON.

What is measured, in one run (closed loop, 20 s, default step unless said):

* the same system three ways through the project master: the shipped build (plant and
  controller steps by their compiled kernels), the numpy fallback build (``kernel="numpy"``),
  and the do-nothing twins (fmu_framework.null: same variables, no model), the floor of
  pythonfmu FMUs under this master;
* per communication step: plant doStep, controller doStep, the exchanges, set-up share; the
  controller's doStep plus its get/set against its twin's;
* the in-process numpy model and controller without FMUs (same RK4, same step, same sampling);
* set-up of a run: the first in a process, and later ones (the FMUs kept loaded, reset);
* the whole ``fmpy simulate build/system.ssp`` command, and its start-up (a one-step run);
* sweeps: variants per minute with 1 and 2 workers, and the per-variant overhead outside
  stepping;
* scaling with the number of links n; the ground laws' costs in numpy and in the kernel;
* peak resident memory of one run (a fresh process), accuracy against a 1 ms step.

No timing is asserted anywhere in the tests: machines here are shared and noisy, so this
script reports medians and min/max, and ratios measured in the same session.
"""
from __future__ import annotations

import atexit
import functools
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np

from experiments.sets import COULOMB_MAX_STEP, PEG_LATTICE, PEG_MAX_STEP
from ssp import wiring

#: issue #14's targets: master step <= 3x the do-nothing pair; simulate() >= 1.5x the in-process
#: numpy model; controller doStep + get/set <= 2x its twin; set-up <= 30 ms; fmpy simulate
#: without start-up >= the numpy model; sweep overhead <= 20 %; n = 48 >= 100x; RSS <= 250 MB
#: issue #20's: ``snake-cosim --help`` <= 0.3 s; ``snake-cosim run`` <= 2x ``fmpy simulate``
TARGETS = {"step_over_null": 3.0, "speedup_over_numpy": 1.5, "controller_over_null": 2.0,
           "setup_ms": 30.0, "fmpy_over_numpy": 1.0, "sweep_overhead": 0.20, "rtf_n48": 100.0,
           "rss_mb": 250.0, "help_s": 0.3, "run_over_fmpy": 2.0}


def _stats(samples):
    return {"median": statistics.median(samples), "min": min(samples), "max": max(samples),
            "n": len(samples)}


def _repeat(fn, repeats, warmup):
    for _ in range(warmup):
        fn()
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def master_run(ssp, repeats=5, warmup=1):
    """Wall time and per-step split of the closed loop through the project master."""
    from cosim.master import simulate
    walls, splits = [], []
    for _ in range(warmup):
        simulate(ssp, "closed_loop")
    for _ in range(repeats):
        timings = {}
        t0 = time.perf_counter()
        simulate(ssp, "closed_loop", timings=timings)
        walls.append(time.perf_counter() - t0)
        splits.append(timings)
    return summarise_master(walls, splits)


def summarise_master(walls, splits) -> dict:
    """Statistics of master runs (wall seconds, and the ``timings`` of each)."""
    steps = splits[0]["steps"]
    per_step = {key: _stats([1e6 * s[key] / steps for s in splits])
                for key in ("plant", "controller", "exchange")}
    per_step["total"] = _stats([1e6 * w / steps for w in walls])
    per_step["checks"] = _stats([1e6 * (s["loop"] - s["plant"] - s["controller"] - s["exchange"])
                                 / steps for s in splits])
    per_step["setup_and_teardown"] = _stats([1e6 * (w - s["loop"]) / steps
                                             for w, s in zip(walls, splits)])
    return {"wall_s": _stats(walls), "rtf": _stats([wiring.STOP_TIME / w for w in walls]),
            "steps": steps, "per_step_us": per_step, "walls": walls, "splits": splits}


def merged(runs: list) -> dict:
    """One summary of several master_run results (their samples pooled)."""
    return summarise_master([w for r in runs for w in r["walls"]],
                            [s for r in runs for s in r["splits"]])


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
    return {"wall_s": _stats(walls), "rtf": _stats([wiring.STOP_TIME / w for w in walls]),
            "startup_s": _stats(starts),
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
    return {key: _stats(samples) for key, samples in times.items()} | {
        "run_over_fmpy": statistics.median(r / f for r, f in zip(times["run"], times["fmpy"]))}


def model_costs(n_links=6, repeats=5):
    """Right-hand side [us per evaluation] and one RK4 step [us], mid-gait state."""
    from plant_fmu.snake_plant import SnakeModel, SnakeParameters
    model = SnakeModel(SnakeParameters.uniform(n_links))
    rng = np.random.default_rng(1)
    q = model.initial_state(theta=0.4 * np.sin(np.arange(n_links)), theta_dot=rng.normal(size=n_links),
                            w_dot=(0.8, 0.3))
    u = rng.normal(size=n_links - 1)
    number = 2000
    rhs = [1e6 * t / number for t in timeit.repeat(lambda: model.rhs(q, u), number=number, repeat=repeats)]
    step = [1e6 * t / number for t in timeit.repeat(lambda: model.step(q, u, wiring.STEP_SIZE),
                                                    number=number, repeat=repeats)]
    return {"rhs_us": _stats(rhs), "rk4_step_us": _stats(step)}


#: the "before" of the default right-hand side: the numpy model of commit 907302e (before the
#: ground laws, issue #12), measured once and recorded with its machine and date
BEFORE_GROUND = Path(__file__).with_name("data") / "rhs_before_ground.json"


def ground_costs(links=(6, 24), repeats=5):
    """Plant right-hand side and one RK4 step [us] for each ground feature, and per
    communication step with the sub-steps each scenario's max_step needs; plus the paper's
    default against the recorded model before the ground laws (BEFORE_GROUND)."""
    from plant_fmu.snake_plant import SnakeModel, SnakeParameters
    from plant_fmu.snake_plant.ground import GroundContact, GroundSettings, Patch, lattice
    pegs = lattice(*(PEG_LATTICE[f"plant.lattice_{k}"]
                     for k in ("spacing", "x_min", "x_max", "y_min", "y_max", "r")))
    patches = tuple(Patch(4.0 * k, 4.0 * k + 3, -5, 5, 0.3, 5.0, 0.1, 0.5) for k in range(4))
    features = {  # name -> (ground law, sub-steps per 10 ms communication step)
        "paper: viscous (default)": (None, 1),
        "viscous through the general law": (lambda p: GroundContact(p, GroundSettings()), 1),
        "coulomb": (GroundSettings(law="coulomb", mu_t=0.1, mu_n=0.5).law_class(),
                    round(wiring.STEP_SIZE / COULOMB_MAX_STEP)),
        "viscous+coulomb": (GroundSettings(law="viscous+coulomb", mu_t=0.1, mu_n=0.5).law_class(),
                            round(wiring.STEP_SIZE / COULOMB_MAX_STEP)),
        "4 patches": (GroundSettings(patches=patches).law_class(), 1),
        f"peg field ({len(pegs)} pegs)": (GroundSettings(pegs=tuple(pegs)).law_class(),
                                          round(wiring.STEP_SIZE / PEG_MAX_STEP)),
    }
    from fmu_framework.table import layout
    from plant_fmu.snake_plant import kernel, variables
    lib = kernel_library()
    rows = {}
    for n in links:
        params = SnakeParameters.uniform(n)
        rng = np.random.default_rng(1)
        q0 = SnakeModel(params).initial_state(theta=0.4 * np.sin(np.arange(n)),
                                              theta_dot=rng.normal(size=n), w_dot=(0.8, 0.3))
        u = rng.normal(size=n - 1)
        for name, (ground, substeps) in features.items():
            model = SnakeModel(params) if ground is None else SnakeModel(params, ground=ground)
            rhs = _per_call_us(lambda m=model, q=q0, u=u: m.rhs(q, u), repeats)
            step = _per_call_us(lambda m=model, q=q0, u=u: m.step(q, u, 1e-3), repeats)
            row = {"rhs_us": rhs, "rk4_step_us": step, "substeps": substeps,
                   "per_comm_step_us": step["median"] * substeps}
            if lib is not None:
                out_layout = layout(variables.TABLE, variables.sizes(n), "output")
                plant = kernel.CompiledPlant(lib, model, out_layout, u)
                row["kernel_step_us"] = _per_call_us(lambda p=plant, q=q0, u=u: p.step(q, u, 1e-3),
                                                     repeats, 5000)
                row["kernel_per_comm_step_us"] = row["kernel_step_us"]["median"] * substeps
            rows[f"{name}, n = {n}"] = row
    return {"features": rows, "before": _before_after(repeats)}


def _per_call_us(fn, repeats, number=500):
    samples = [1e6 * t / number for t in timeit.repeat(fn, number=number, repeat=repeats)]
    return {**_stats(samples), "samples": samples}


def _before_after(repeats):
    """RHS of the default model now (n = 6, the recorded state) against the recorded figure of
    the model before the ground laws (BEFORE_GROUND: another run, on the machine it names)."""
    from plant_fmu.snake_plant import SnakeModel, SnakeParameters
    recorded = json.loads(BEFORE_GROUND.read_text())
    rng = np.random.default_rng(2)
    q = SnakeModel(SnakeParameters.uniform(6)).initial_state(theta=rng.normal(size=6),
                                                             theta_dot=rng.normal(size=6))
    u = rng.normal(size=5)
    model = SnakeModel(SnakeParameters.uniform(6))
    now = _stats([1e6 * timeit.timeit(lambda: model.rhs(q, u), number=500) / 500
                  for _ in range(3 * repeats)])
    before = recorded["rhs_before_us"]
    return {"commit": recorded["commit"], "recorded": recorded["recorded"]["date"],
            "rhs_now_us": now, "rhs_before_us": before, "ratio": now["median"] / before["median"]}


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

    walls = _repeat(run, repeats, warmup)
    return {"wall_s": _stats(walls), "rtf": _stats([wiring.STOP_TIME / w for w in walls]),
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


def light_build(out_dir, n_links=6, kernel="auto", null=False, native=False) -> Path:
    """The plant and controller FMUs (pythonfmu; their do-nothing twins with ``null``; native
    C FMUs, linux64 only, with ``native``) and system.ssp, without the container; returns the
    SSP's path."""
    from fmu_framework.build import build_fmu
    from fmu_framework.native_build import build_native_fmu
    from fmu_framework.null import build_null_fmu
    from ssp.package import build_system_ssp
    out = Path(out_dir)
    system = wiring.SNAKE_ROBOT
    fmus = {}
    for comp, spec in system.components.items():
        dest = out / f"{spec.identifier}.fmu"
        if null:
            fmus[comp] = build_null_fmu(spec, dest, n_links, wiring.DEFAULT_EXPERIMENT)
        elif native:
            fmus[comp] = build_native_fmu(spec, dest, n_links, wiring.DEFAULT_EXPERIMENT,
                                          platforms=("linux64",))
        else:
            fmus[comp] = build_fmu(spec, dest, n_links, wiring.DEFAULT_EXPERIMENT, kernel=kernel)
    return build_system_ssp(fmus, out / "system.ssp", system)


def in_subprocess(function: str, *args, env: dict | None = None, **kwargs):
    """``function(*args, **kwargs)`` of this module run in a fresh interpreter (with ``env``
    added to its environment); its JSON result."""
    code = ("import json, sys; from studies import benchmark; "
            f"print(json.dumps(benchmark.{function}(*json.loads(sys.argv[1]), **json.loads(sys.argv[2])), "
            "default=float))")
    out = subprocess.run([sys.executable, "-c", code, json.dumps(args), json.dumps(kwargs)],
                         check=True, capture_output=True, text=True,
                         cwd=Path(__file__).resolve().parents[1], env={**os.environ, **(env or {})})
    return json.loads(out.stdout.strip().splitlines()[-1])


def shipped_kernels(ssp) -> dict:
    """{"plant": "c" or "numpy", "controller": ...}: the steps the FMUs inside ``ssp`` were built
    with."""
    import zipfile
    kernels = {}
    with zipfile.ZipFile(ssp) as z:
        for comp, identifier in (("plant", "SnakePlant"), ("controller", "SnakeController")):
            with zipfile.ZipFile(z.open(f"resources/{identifier}.fmu")) as fmu:
                if "resources/fmu_build.json" not in fmu.namelist():
                    kernels[comp] = "native C FMU"
                    continue
                config = json.loads(fmu.read("resources/fmu_build.json"))
            kernels[comp] = config.get("native", {}).get("kernel", "numpy")
    return kernels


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
            out[comp] = _per_call_us(once, repeats, number)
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
    return {"first_ms": 1e3 * t[0], "later_ms": _stats([1e3 * x for x in t[1:]])}


def kernel_model_costs(n_links, repeats=3, substeps=10):
    """One RK4 step [us] of the compiled kernel (called in-process), from ``substeps`` steps per
    call as the FMU's doStep makes them, so that the cost of the ctypes call is spread; and per
    right-hand side, a quarter of that."""
    from fmu_framework.table import layout
    from plant_fmu.snake_plant import SnakeModel, SnakeParameters, kernel, variables
    lib = kernel_library()
    if lib is None:
        return None
    model = SnakeModel(SnakeParameters.uniform(n_links))
    rng = np.random.default_rng(1)
    q = model.initial_state(theta=0.4 * np.sin(np.arange(n_links)),
                            theta_dot=rng.normal(size=n_links), w_dot=(0.8, 0.3))
    u = rng.normal(size=n_links - 1)
    plant = kernel.CompiledPlant(lib, model, layout(variables.TABLE, variables.sizes(n_links),
                                                    "output"), u)
    calls = _per_call_us(lambda: plant.step(q, u, wiring.STEP_SIZE, substeps), repeats, 1000)
    return {"rk4_step_us": _stats([x / substeps for x in calls["samples"]]),
            "rhs_us": _stats([x / (4 * substeps) for x in calls["samples"]])}


@functools.lru_cache(maxsize=1)
def kernel_library():
    """The plant's kernel compiled once for this process (None without a C compiler), for the
    in-process kernel costs; its folder goes at exit."""
    from fmu_framework.compiler import NativeBuildError
    from plant_fmu import spec
    from plant_fmu.snake_plant import kernel
    folder = tempfile.mkdtemp(prefix="snake_bench_kernel_")
    atexit.register(shutil.rmtree, folder, ignore_errors=True)
    try:
        spec.compile_kernel(folder)
    except NativeBuildError:
        return None
    return kernel.load_kernel(folder)[0]


def scaling(links=(6, 12, 24, 48), repeats=3):
    """Real-time factor and cost per step through the master (the native pair, as the archives
    carry it), and the plant's right-hand side in numpy and in the kernel, for each n."""
    rows = {}
    for n in links:
        with tempfile.TemporaryDirectory() as tmp:
            r = master_run(light_build(tmp, n_links=n, native=True), repeats=repeats, warmup=1)
            rows[n] = {"rtf": r["rtf"], "per_step_us": r["per_step_us"]["total"],
                       "rhs_us": model_costs(n, repeats=3)["rhs_us"],
                       "kernel": kernel_model_costs(n)}
    return rows


def sweep_throughput(ssp, n_variants=40, workers=(1, 2)):
    """Variants per minute of the 20 s closed loop (distinct v_ref, so nothing is resumed),
    through studies.sweep with local worker processes (pool start-up included)."""
    from .sweep import run_sweep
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

    from .sweep import run_variant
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
    return {"variant_wall_s": _stats(walls), "stepping_s": _stats(stepping),
            "overhead": wall / step - 1.0}


# ------------------------------------------------------------------------ the native routes
def _compile_limit() -> Path:
    """cosim/c_host/limit.c with both kernels, each with its generated layout header, by the
    one compile path (fmu_framework.compiler: the kernels as objects, then the program)."""
    from controller_fmu.snake_controller import kernel as ckernel
    from controller_fmu.spec import kernel_headers
    from fmu_framework.compiler import compile_c, source_files
    from plant_fmu.snake_plant import kernel as pkernel
    from plant_fmu.spec import kernel_headers as plant_headers
    root = Path(__file__).resolve().parents[1]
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
    return {"per_step_us": _stats([1e6 * float(r[0]) for r in runs]),
            "final_com": [float(runs[0][1]), float(runs[0][2])]}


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
    return {"per_step_us": _stats(samples), "final_com": final}


def sweep_rates(ssps: dict, n_variants=12) -> dict:
    """Variants per minute with one worker (the pool's start-up included), per route:
    {name: (archive, result format)}."""
    from .sweep import run_sweep
    rates = {}
    for k, (name, (ssp, fmt)) in enumerate(ssps.items()):
        with tempfile.TemporaryDirectory() as tmp:
            variants = [{"v_ref": 0.6 + 0.01 * j + 0.0001 * k} for j in range(n_variants)]
            t0 = time.perf_counter()
            run_sweep(ssp, variants, tmp, workers=1, progress=False, result_format=fmt)
            rates[name] = n_variants / (time.perf_counter() - t0) * 60.0
    return rates


#: the grounds of integrator_costs: parameter set and what it exercises
#: label -> (parameter set, start values): the grounds whose integration costs are compared
GROUND_SETS = {"viscous (the paper's)": ("closed_loop", {}), "Coulomb": ("coulomb_gait", {}),
               "Coulomb, 8 points along each link": ("coulomb_gait", {"plant.coulomb_points": 8}),
               "viscous, a patch": ("friction_patch", {}), "pegs": ("peg_field", {}),
               "5 deg slope": ("slope_traverse", {}), "stick-slip": ("stick_slip_gait", {})}


def integrator_costs(ssp, repeats=3) -> dict:
    """Per ground (GROUND_SETS) and integrator (rk4 at the set's max_step; dopri5 at the
    defaults, max_step 10 ms unless the set bounds it): wall ms per simulated second through
    the master (native FMUs), the plant's steps and rejections per second, and the final
    centre of mass's distance to a run at rtol 1e-11 (the accuracy bought)."""
    from cosim import metrics
    from cosim.master import simulate
    rows = {}
    for label, (pset, ground) in GROUND_SETS.items():
        ref = simulate(ssp, pset, start_values={**ground, "plant.integrator": 1, "plant.rtol": 1e-11,
                                                "plant.atol": 1e-13})
        end = np.array([ref["plant.w_x"][-1], ref["plant.w_y"][-1]])
        for name, code in (("rk4", 0), ("dopri5", 1)):
            start = {**ground, "plant.integrator": code}
            walls = _repeat(lambda start=start, pset=pset: simulate(ssp, pset, start_values=start), repeats, 1)
            r = simulate(ssp, pset, start_values=start)
            seconds = r["time"][-1] - r["time"][0]
            taken, rejected = metrics.plant_steps_per_second(r["time"], r["plant.steps_taken"],
                                                             r["plant.steps_rejected"])
            rows[f"{label} / {name}"] = {
                "ms_per_simulated_s": _stats([1e3 * w / seconds for w in walls]),
                "steps_per_s": taken, "rejected_per_s": rejected,
                "error_m": float(np.linalg.norm(np.array([r["plant.w_x"][-1], r["plant.w_y"][-1]]) - end))}
    return rows


def format_integrators(rows: dict) -> list[str]:
    """The table of :func:`integrator_costs`."""
    lines = ["| ground / integrator (20 s, master, native FMUs) | wall ms per simulated s | plant steps per s "
             "| rejected per s | final CoM vs rtol 1e-11 [m] |", "|---|---|---|---|---|"]
    for key, row in rows.items():
        lines.append(f"| {key} | {_st(row['ms_per_simulated_s'], '{:.2f}')} | {row['steps_per_s']:.0f} | "
                     f"{row['rejected_per_s']:.1f} | {row['error_m']:.1e} |")
    return lines


def native_routes(native_ssp, python_ssp, rounds=3, repeats=3, quick=False) -> dict:
    """Issue #24's comparison, measured in one run: the closed loop through the project master
    with the native pair (its C stepping loop, and its Python loop), with the pythonfmu pair
    (kernel build, patched wrapper); ``fmpy simulate`` of the native archive; the C host; the
    kernels in one C program (the limit); sweeps per worker (pythonfmu + CSV, native + CSV,
    native + npz)."""
    runs = {"native pair": [], "native pair, Python loop": [], "pythonfmu pair": []}
    for _ in range(rounds):          # interleaved: a slow spell of the machine hits all alike
        runs["native pair"].append(in_subprocess("master_run", str(native_ssp), repeats=repeats))
        runs["native pair, Python loop"].append(in_subprocess("master_run", str(native_ssp), repeats=repeats,
                                                              env={"COSIM_PYTHON_LOOP": "1"}))
        runs["pythonfmu pair"].append(in_subprocess("master_run", str(python_ssp), repeats=repeats))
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


def machine():
    """The machine and the package versions a benchmark ran with."""
    cpu = platform.processor()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next((ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")), cpu)
    except OSError:
        pass
    import fmpy
    import pythonfmu
    return {"platform": platform.platform(), "cpu": cpu, "cores": os.cpu_count(),
            "python": platform.python_version(), "numpy": np.__version__,
            "fmpy": fmpy.__version__, "pythonfmu": pythonfmu.__version__,
            "date": time.strftime("%Y-%m-%d %H:%M:%S")}


def accuracy(ssp):
    """Final centre of mass at the default step against a run at a 1 ms step."""
    from cosim.master import simulate
    ref = simulate(ssp, "closed_loop", step_size=0.001)
    run = simulate(ssp, "closed_loop")
    a = np.array([run["plant.w_x"][-1], run["plant.w_y"][-1]])
    b = np.array([ref["plant.w_x"][-1], ref["plant.w_y"][-1]])
    return {"final_com_rel_error_vs_1ms": float(np.linalg.norm(a - b) / np.linalg.norm(b))}


def run_all(ssp, quick=False, python_ssp=None):
    """Every measurement of ``make bench`` on the archive ``ssp`` (``quick``: fewer repeats);
    with ``python_ssp`` (the pythonfmu flavour's archive, build/pythonfmu/system.ssp) the
    native routes against it too (:func:`native_routes`). The "kernel build" of the first
    tables is ``ssp``'s FMUs, whichever flavour it carries."""
    repeats, rounds = (2, 2) if quick else (3, 3)
    result = {"machine": machine(), "step_size": wiring.STEP_SIZE, "stop_time": wiring.STOP_TIME,
              "kernels": shipped_kernels(ssp)}
    with tempfile.TemporaryDirectory() as tmp:
        numpy_ssp = light_build(Path(tmp) / "numpy", kernel="numpy")
        null_ssp = light_build(Path(tmp) / "null", null=True)
        builds = {"null pair": null_ssp, "numpy build": numpy_ssp, "kernel build": ssp}
        # one fresh process per build: FMUs of one identifier share their Python module names
        # in a process (pythonfmu imports the slave script by name), so the do-nothing twins
        # and the real FMUs must not meet
        # and rounds interleaved, so that a slow spell of the shared machine hits all alike
        runs = {name: [] for name in [*builds, "baseline"]}
        parts = {name: [] for name in builds}
        for _ in range(rounds):
            for name, path in builds.items():
                runs[name].append(in_subprocess("master_run", str(path), repeats=repeats))
                parts[name].append(in_subprocess("component_costs", str(path), repeats=repeats))
            runs["baseline"].append(in_subprocess("in_process_baseline", repeats=repeats))
        result["builds"] = {name: merged(runs[name]) for name in builds}
        walls = [w for r in runs["baseline"] for w in r["walls"]]
        result["baseline"] = {"wall_s": _stats(walls),
                              "rtf": _stats([wiring.STOP_TIME / w for w in walls])}
        result["components"] = {name: {comp: _stats([x for r in parts[name] for x in r[comp]["samples"]])
                                       for comp in parts[name][0]} for name in builds}
    result["setup"] = setup_times(ssp)
    result["fmpy_simulate"] = fmpy_cli_run(ssp, repeats=3 if quick else 7)
    result["cli"] = cli_start(ssp, repeats=3 if quick else 7)
    result["model"] = model_costs()
    result["accuracy"] = accuracy(ssp)
    result["peak_rss_mb"] = peak_rss_mb(ssp)
    result["sweep_variants_per_minute"] = sweep_throughput(ssp, n_variants=6 if quick else 12)
    result["sweep_overhead"] = sweep_overhead(ssp, n_variants=4 if quick else 8)
    result["scaling"] = scaling(links=(6, 12) if quick else (6, 12, 24, 48),
                                repeats=2 if quick else 3)
    result["ground"] = ground_costs(repeats=3)
    if python_ssp is not None:
        result["native"] = native_routes(ssp, python_ssp, rounds=2 if quick else 3, quick=quick)
    result["integrators"] = integrator_costs(ssp, repeats=2 if quick else 3)
    result["derived"] = derived(result)
    return result


def derived(r) -> dict:
    """The ratios the targets are stated in, from medians of this one run."""
    out = _derived_builds(r)
    if "native" in r:
        nat = r["native"]
        m = nat["master"]
        out["native_over_pythonfmu"] = m["pythonfmu pair"]["per_step_us"]["total"]["median"] \
            / m["native pair"]["per_step_us"]["total"]["median"]
        out["native_fmpy_over_numpy"] = nat["fmpy_simulate"]["rtf_without_startup"] / r["baseline"]["rtf"]["median"]
        out["sweep_over_today"] = nat["sweep"]["native pair, npz"] / nat["sweep"]["pythonfmu pair, CSV"]
    return out


def _derived_builds(r) -> dict:
    b = r["builds"]
    total = {name: x["per_step_us"]["total"]["median"] for name, x in b.items()}
    walls = {name: x["wall_s"]["median"] for name, x in b.items()}
    base_wall = r["baseline"]["wall_s"]["median"]
    comp = r["components"]
    return {
        "step_over_null": total["kernel build"] / total["null pair"],
        "numpy_step_over_null": total["numpy build"] / total["null pair"],
        "speedup_over_numpy": base_wall / walls["kernel build"],
        "numpy_build_speedup_over_numpy": base_wall / walls["numpy build"],
        "controller_over_null": comp["kernel build"]["controller"]["median"]
        / comp["null pair"]["controller"]["median"],
        "plant_over_null": comp["kernel build"]["plant"]["median"] / comp["null pair"]["plant"]["median"],
        "fmpy_over_numpy": r["fmpy_simulate"]["rtf_without_startup"] / r["baseline"]["rtf"]["median"],
        "kernel_step_speedup": r["model"]["rk4_step_us"]["median"]
        / r["scaling"][6]["kernel"]["rk4_step_us"]["median"] if r["scaling"][6]["kernel"] else None,
    }


def _st(x, fmt="{:.1f}"):
    """median (min–max) of a statistic."""
    return f"{fmt.format(x['median'])} ({fmt.format(x['min'])}–{fmt.format(x['max'])})"


def _ok(good) -> str:
    return "met" if good else "**not met**"


def format_report(r) -> str:
    """The benchmark's tables (Markdown) from one run's result: per-step costs of the builds,
    the targets, the scaling in n, the ground features and the native routes."""
    lines = _step_table(r) + _targets_table(r) + _scaling_table(r)
    lines += [""] + format_ground(r["ground"])
    if "native" in r:
        lines += [""] + _native_table(r)
    if "integrators" in r:
        lines += [""] + format_integrators(r["integrators"])
    return "\n".join(lines)


#: issue #24's targets: native pair >= 3x the pythonfmu pair under the master; fmpy simulate
#: of the native archive, start-up subtracted, >= 10x the in-process numpy model; a sweep
#: worker with npz >= 3x today's (pythonfmu pair, CSV)
NATIVE_TARGETS = {"native_over_pythonfmu": 3.0, "fmpy_over_numpy": 10.0, "sweep_over_today": 3.0}


def _native_table(r) -> list[str]:
    nat, st, ok = r["native"], _st, _ok
    m = nat["master"]
    limit = nat["limit"]["per_step_us"]["median"] if nat["limit"] else None
    base_us = 1e6 * r["baseline"]["wall_s"]["median"] / (wiring.STOP_TIME / wiring.STEP_SIZE)
    fmpy_us = 1e6 * wiring.STEP_SIZE / nat["fmpy_simulate"]["rtf_without_startup"] \
        if nat["fmpy_simulate"]["rtf_without_startup"] else float("nan")
    rows = [("in-process numpy model + controller, no FMUs", base_us, None),
            ("project master, pythonfmu pair (kernel build, patched wrapper)",
             m["pythonfmu pair"]["per_step_us"]["total"]["median"], m["pythonfmu pair"]),
            ("project master, native pair, its Python stepping loop",
             m["native pair, Python loop"]["per_step_us"]["total"]["median"], m["native pair, Python loop"]),
            ("project master, native pair (its C stepping loop)", m["native pair"]["per_step_us"]["total"]["median"],
             m["native pair"]),
            ("`fmpy simulate build/system.ssp`, start-up subtracted", fmpy_us, None),
            ("C host (cosim/c_host/fmi2_host.c), stepping", nat["c_host"]["per_step_us"]["median"], None)]
    if limit:
        rows.append(("the limit: both kernels in one C program (cosim/c_host/limit.c)", limit, None))
    lines = ["| route (closed loop, 20 s, n = 6) | µs per step, median | / the limit | real-time factor |",
             "|---|---|---|---|"]
    for label, us, run in rows:
        ratio = f"{us / limit:.1f}" if limit else "–"
        rtf = st(run["rtf"], "{:.0f}") if run else f"{1e6 * wiring.STEP_SIZE / us:.0f}"
        lines.append(f"| {label} | {us:.2f} | {ratio} | {rtf} |")
    d = r["derived"]
    sweep = nat["sweep"]
    lines += ["", "| target (issue #24) | measured | target |", "|---|---|---|",
              f"| native pair / pythonfmu pair under the project master (speed-up) | "
              f"{d['native_over_pythonfmu']:.1f} | ≥ {NATIVE_TARGETS['native_over_pythonfmu']:g}: "
              f"{ok(d['native_over_pythonfmu'] >= NATIVE_TARGETS['native_over_pythonfmu'])} |",
              f"| `fmpy simulate` of the native archive without start-up / the in-process numpy model | "
              f"{d['native_fmpy_over_numpy']:.1f} | ≥ {NATIVE_TARGETS['fmpy_over_numpy']:g}: "
              f"{ok(d['native_fmpy_over_numpy'] >= NATIVE_TARGETS['fmpy_over_numpy'])} |",
              *[f"| sweep, one worker, {name}: variants per minute | {rate:.0f} | |" for name, rate in sweep.items()],
              f"| sweep worker, native + npz / today's (pythonfmu + CSV) | {d['sweep_over_today']:.1f} | ≥ "
              f"{NATIVE_TARGETS['sweep_over_today']:g}: "
              f"{ok(d['sweep_over_today'] >= NATIVE_TARGETS['sweep_over_today'])} |"]
    if nat["limit"]:
        lines.append(f"| the C host and the limit land at the same final centre of mass | "
                     f"{nat['c_host']['final_com']} / {nat['limit']['final_com']} | equal |")
    return lines


def _step_table(r) -> list[str]:
    b, c, st = r["builds"], r["components"], _st
    m = r["machine"]
    names = ("null pair", "numpy build", "kernel build")
    lines = [
        f"machine: {m['cpu']}, {m['cores']} cores, {m['platform']}; Python {m['python']}, numpy "
        f"{m['numpy']}, fmpy {m['fmpy']}, pythonfmu {m['pythonfmu']}; {m['date']}",
        f"closed loop, {r['stop_time']:g} s, step {r['step_size']:g} s "
        f"({b['kernel build']['steps']} steps), n = 6; median (min–max) of repeats after a warm-up; "
        "the shipped build's steps: " + ", ".join(f"{c} {k}" for c, k in r["kernels"].items()),
        "",
        "| per communication step [µs] | do-nothing pair (pythonfmu) | numpy build (pythonfmu) | shipped build |",
        "|---|---|---|---|",
    ]
    for key, label in (("plant", "plant doStep"), ("controller", "controller doStep"),
                       ("exchange", "exchanges (get/set, controller feedthrough, master)"),
                       ("checks", "master's checks (finite values, signals, deadline)"),
                       ("setup_and_teardown", "set-up and teardown, per step"),
                       ("total", "total")):
        lines.append(f"| {label} | " + " | ".join(st(b[n]["per_step_us"][key]) for n in names) + " |")
    lines.append("| real-time factor | " + " | ".join(st(b[n]["rtf"]) for n in names) + " |")
    lines.append("| plant: doStep + its get/set | " + " | ".join(st(c[n]["plant"]) for n in names) + " |")
    lines.append("| controller: doStep + its get/set | " + " | ".join(st(c[n]["controller"]) for n in names) + " |")
    return lines


def _targets_table(r) -> list[str]:
    d, st, ok = r["derived"], _st, _ok
    base = r["baseline"]
    fm = r["fmpy_simulate"]
    so = r["sweep_overhead"]
    lines = [
        "",
        "| quantity | value | target |",
        "|---|---|---|",
        f"| in-process numpy model + controller, no FMUs: real-time factor | {st(base['rtf'])} | |",
        f"| master step, shipped build / do-nothing pair | {d['step_over_null']:.2f} | ≤ "
        f"{TARGETS['step_over_null']:g}: {ok(d['step_over_null'] <= TARGETS['step_over_null'])} |",
        f"| master step, numpy build / do-nothing pair | {d['numpy_step_over_null']:.2f} | |",
        f"| whole 20 s simulate(), speed-up over the in-process numpy model (shipped build) | "
        f"{d['speedup_over_numpy']:.2f} | ≥ {TARGETS['speedup_over_numpy']:g}: "
        f"{ok(d['speedup_over_numpy'] >= TARGETS['speedup_over_numpy'])} |",
        f"| the same, numpy build | {d['numpy_build_speedup_over_numpy']:.2f} | |",
        f"| controller doStep + get/set / its do-nothing twin | {d['controller_over_null']:.2f} | ≤ "
        f"{TARGETS['controller_over_null']:g}: {ok(d['controller_over_null'] <= TARGETS['controller_over_null'])} |",
        f"| plant doStep + get/set / its do-nothing twin | {d['plant_over_null']:.2f} | |",
        f"| set-up of a run, first in a process [ms] | {r['setup']['first_ms']:.0f} | |",
        f"| set-up of a run, later runs (FMUs kept loaded) [ms] | {st(r['setup']['later_ms'])} | ≤ "
        f"{TARGETS['setup_ms']:g}: {ok(r['setup']['later_ms']['median'] <= TARGETS['setup_ms'])} |",
        f"| `fmpy simulate build/system.ssp`: whole command, real-time factor | {st(fm['rtf'])} | |",
        f"| … its start-up (one-step run) [s], share of the whole command | "
        f"{fm['startup_s']['median']:.2f}, {100 * fm['startup_share']:.0f} % | |",
        f"| … without start-up, real-time factor / in-process numpy model | "
        f"{fm['rtf_without_startup']:.0f}, {d['fmpy_over_numpy']:.2f} | ≥ {TARGETS['fmpy_over_numpy']:g}: "
        f"{ok(d['fmpy_over_numpy'] >= TARGETS['fmpy_over_numpy'])} |",
        f"| … with `--output-file`: fmpy's CSV writer adds [s] | {fm['csv_s']:.2f} | |",
        f"| `snake-cosim --help` [s] | {st(r['cli']['help'], '{:.3f}')} | ≤ {TARGETS['help_s']:g}: "
        f"{ok(r['cli']['help']['median'] <= TARGETS['help_s'])} |",
        f"| `snake-cosim run build/system.ssp` [s], / `fmpy simulate build/system.ssp` in the same "
        f"turns | {st(r['cli']['run'], '{:.2f}')}, {r['cli']['run_over_fmpy']:.2f} | ≤ "
        f"{TARGETS['run_over_fmpy']:g}: {ok(r['cli']['run_over_fmpy'] <= TARGETS['run_over_fmpy'])} |",
        f"| one RK4 step of the plant: numpy / kernel (10 per call) [µs] | {r['model']['rk4_step_us']['median']:.1f} / "
        f"{r['scaling'][6]['kernel']['rk4_step_us']['median']:.2f} | |" if r["scaling"][6]["kernel"] else
        "| kernel | not built (no C compiler) | |",
        f"| final centre of mass vs a 1 ms step run | {100 * r['accuracy']['final_com_rel_error_vs_1ms']:.3f} % "
        f"| ≤ 0.5 %: {ok(r['accuracy']['final_com_rel_error_vs_1ms'] <= 0.005)} |",
        f"| peak RSS of one run (VmHWM of a fresh process) [MB] | {r['peak_rss_mb']:.0f} | ≤ "
        f"{TARGETS['rss_mb']:g}: {ok(r['peak_rss_mb'] <= TARGETS['rss_mb'])} |",
        *[f"| sweep, {w} worker{'s' if int(w) > 1 else ''}: variants per minute (20 s runs, pool "
          f"start-up included) | {rate:.0f} | |" for w, rate in r["sweep_variants_per_minute"].items()],
        f"| sweep: per-variant overhead outside stepping (one worker) | {100 * so['overhead']:.0f} % | ≤ "
        f"{100 * TARGETS['sweep_overhead']:.0f} %: {ok(so['overhead'] <= TARGETS['sweep_overhead'])} |",
        "",
        "| links n | real-time factor (master, native pair) | per step [µs] | plant rhs, numpy [µs] "
        "| plant rhs, kernel (a quarter of an RK4 step) [µs] | target |",
        "|---|---|---|---|---|---|",
    ]
    return lines


def _scaling_table(r) -> list[str]:
    st, ok, lines = _st, _ok, []
    for n, row in r["scaling"].items():
        target = ""
        if int(n) == 48:
            target = f"≥ {TARGETS['rtf_n48']:g}: {ok(row['rtf']['median'] >= TARGETS['rtf_n48'])}"
        kern = f"{row['kernel']['rhs_us']['median']:.2f}" if row["kernel"] else "–"
        lines.append(f"| {n} | {st(row['rtf'])} | {st(row['per_step_us'])} | "
                     f"{row['rhs_us']['median']:.1f} | {kern} | {target} |")
    return lines


def format_ground(g) -> list[str]:
    """The ground features' cost table (and the default against the model before them)."""
    def st(x):
        return f"{x['median']:.1f} ({x['min']:.1f}–{x['max']:.1f})"
    lines = ["| plant ground | rhs, numpy [µs] | one RK4 step, numpy [µs] | one RK4 step, kernel (one call) [µs] "
             "| sub-steps per 10 ms | plant per 10 ms step, numpy / kernel [µs] |",
             "|---|---|---|---|---|---|"]
    for name, row in g["features"].items():
        k_step = st(row["kernel_step_us"]) if "kernel_step_us" in row else "–"
        k_comm = f"{row['kernel_per_comm_step_us']:.1f}" if "kernel_step_us" in row else "–"
        lines.append(f"| {name} | {st(row['rhs_us'])} | {st(row['rk4_step_us'])} | {k_step} | "
                     f"{row['substeps']} | {row['per_comm_step_us']:.0f} / {k_comm} |")
    b = g["before"]
    if b:
        lines += ["", f"default (viscous) right-hand side now {st(b['rhs_now_us'])} us against "
                      f"{st(b['rhs_before_us'])} us at {b['commit']} (recorded {b['recorded']}, "
                      f"another run; same numbers bit for bit then): ratio {b['ratio']:.2f}"]
    return lines


def write_json(result, path):
    """Write the benchmark's result as JSON (atomically)."""
    from fmu_framework.atomic import write_text
    return write_text(path, lambda f: json.dump(result, f, indent=1, default=float))


def create_command_parser(parser):
    """``bench``: the benchmark table (Markdown) on stdout, the numbers as JSON."""
    from ssp.build import add_package_argument
    add_package_argument(parser)
    parser.add_argument("--json", default="build/bench.json",
                        help="where the JSON goes (default build/bench.json)")
    parser.add_argument("--pythonfmu-ssp", default="build/pythonfmu/system.ssp",
                        help="the pythonfmu flavour's archive the native routes are compared with "
                             "(default build/pythonfmu/system.ssp; skipped where it is missing)")
    parser.add_argument("--quick", action="store_true", help="fewer repeats, n = 6 and 12 only")
    parser.set_defaults(execute=_execute)


def _execute(args):
    from ssp.build import ensure_built
    ensure_built(args.ssp)
    python_ssp = args.pythonfmu_ssp if Path(args.pythonfmu_ssp).exists() else None
    result = run_all(args.ssp, quick=args.quick, python_ssp=python_ssp)
    print(format_report(result))
    print(f"\nJSON: {write_json(result, args.json)}")
