"""What every measurement of the benchmark shares: statistics, repeats, a fresh interpreter per
measurement, the light builds it compares, the machine it ran on.
"""
from __future__ import annotations

import json
import os
import platform
import statistics
import subprocess
import sys
import time
import timeit
from pathlib import Path

import numpy as np

from ssp import wiring


def stats(samples):
    """median, min, max and count of ``samples``."""
    return {"median": statistics.median(samples), "min": min(samples), "max": max(samples),
            "n": len(samples)}


def cpu_ticks() -> tuple[int, int] | None:
    """(all, stolen) clock ticks of the machine's CPUs so far (Linux /proc/stat: ``steal`` is
    the time a hypervisor gave this virtual machine's CPUs to others); None elsewhere."""
    try:
        with open("/proc/stat") as f:
            fields = [int(x) for x in f.readline().split()[1:]]
    except (OSError, ValueError):
        return None
    return sum(fields[:8]), (fields[7] if len(fields) > 7 else 0)


def stolen_share(before: tuple[int, int] | None, after: tuple[int, int] | None) -> float | None:
    """The share of CPU time stolen by the hypervisor between two :func:`cpu_ticks` (None where
    unknown): a row measured at 30 % stolen says the machine was shared, not the code slow."""
    if before is None or after is None or after[0] <= before[0]:
        return None
    return (after[1] - before[1]) / (after[0] - before[0])


def repeat(fn, repeats, warmup):
    """Wall seconds of ``repeats`` calls of ``fn`` after ``warmup`` unmeasured ones."""
    for _ in range(warmup):
        fn()
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def per_call_us(fn, repeats, number=500):
    """µs per call of ``fn`` (``repeats`` samples of ``number`` calls): stats and the samples."""
    samples = [1e6 * t / number for t in timeit.repeat(fn, number=number, repeat=repeats)]
    return {**stats(samples), "samples": samples}


def in_subprocess(function, *args, env: dict | None = None, **kwargs):
    """``function(*args, **kwargs)`` (a function of this package) run in a fresh interpreter
    (with ``env`` added to its environment); its JSON result."""
    code = (f"import json, sys; from {function.__module__} import {function.__name__} as f; "
            "print(json.dumps(f(*json.loads(sys.argv[1]), **json.loads(sys.argv[2])), default=float))")
    out = subprocess.run([sys.executable, "-c", code, json.dumps(args), json.dumps(kwargs)],
                         check=True, capture_output=True, text=True,
                         cwd=Path(__file__).resolve().parents[2], env={**os.environ, **(env or {})})
    return json.loads(out.stdout.strip().splitlines()[-1])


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


def write_json(result, path):
    """Write the benchmark's result as JSON (atomically)."""
    from fmu_framework.atomic import write_text
    return write_text(path, lambda f: json.dump(result, f, indent=1, default=float))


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
