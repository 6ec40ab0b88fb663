"""A C host for the native FMUs: ``c_host/fmi2_host.c``, a minimal FMI 2.0 master with no
Python in its process, run on an SSP archive as the project master runs it.

:func:`plan_lines` turns an archive and a parameter set into the host's plan (the FMUs'
binaries, the set's values, the connections in the master's Gauss-Seidel exchange order, the
watched outputs); :func:`run_c_host` compiles the host once per process (the system C compiler),
runs it and returns its CSV as columns with the stepping time it measured. It is the ``c-host``
runner (cosim.runners), the host of the sanitizer build (scripts/sanitize_native.py) and the
benchmark's "C master" route.
"""
from __future__ import annotations

import functools
import os
import subprocess
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy import read_model_description

from .compiled import compile_helper
from .plan import exchange_order
from .system import SystemInfo, as_system

SOURCE = Path(__file__).with_name("c_host") / "fmi2_host.c"
TYPE_CODES = {"Real": "R", "Integer": "I", "Boolean": "B", "Enumeration": "I"}


@dataclass
class _Described:
    """What exchange_order reads of an instance: its model description and variables."""
    md: object
    variables: dict


def compile_host(cflags: tuple[str, ...] = ()) -> Path:
    """fmi2_host.c compiled (an executable, in the compile cache) with the system C compiler
    and the FMI headers of the installed fmpy; ``cflags`` e.g. sanitizer flags."""
    return compile_helper(SOURCE, "fmi2_host", "program", cflags, ["-ldl"])


@functools.lru_cache(maxsize=1)
def default_host() -> Path:
    """The host, compiled once per content (fmu_framework.compiler)."""
    return compile_host()


def _binary(fmu_folder: Path, md) -> Path:
    if md.fmiVersion.startswith("3"):
        raise RuntimeError(f"{md.modelName} is an FMI {md.fmiVersion} FMU: the C host is an FMI 2.0 "
                           "host (fmi2_host.c); run FMI 3.0 archives with the project master, fmpy "
                           "or ecos")
    path = fmu_folder / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    if not path.exists():
        raise RuntimeError(f"{md.modelName} has no linux64 binary: the C host runs native FMUs")
    return path


def plan_lines(system: SystemInfo | str | os.PathLike, parameter_set: str | None, step_size: float,
               stop_time: float, workdir: str | os.PathLike, watch: dict[str, str] | None = None) -> list[str]:
    """The host's plan for ``system`` (FMUs unpacked into ``workdir``); ``watch``: {column: 
    "component.output"} (default: every Real output connector)."""
    system = as_system(system)
    parameter_set = parameter_set or system.default_set
    described, index, lines = {}, {}, []
    with zipfile.ZipFile(system.path) as z:
        for k, (comp, info) in enumerate(system.components.items()):
            folder = Path(workdir) / comp
            with zipfile.ZipFile(z.open(info.source)) as fmu:
                fmu.extractall(folder)
            md = read_model_description(str(folder / "modelDescription.xml"))
            described[comp] = _Described(md, {v.name: v for v in md.modelVariables})
            index[comp] = k
            lines.append(f"fmu {_binary(folder, md)} {md.guid} {comp} {(folder / 'resources').as_uri()}")
    for comp, info in system.components.items():
        for name, _typ, value in info.parameter_sets.get(parameter_set, []):
            var = described[comp].variables[name]
            lines.append(f"start {index[comp]} {TYPE_CODES[var.type]} {var.valueReference} {value}")
    source = {(ee, ec): (se, sc) for (se, sc, ee, ec) in system.connections}
    vr = lambda comp, name: described[comp].variables[name].valueReference
    for kind, comp, names in exchange_order(system, described):
        if kind == "set":
            lines += [f"connect {index[source[comp, n][0]]} {vr(*source[comp, n])} {index[comp]} "
                      f"{vr(comp, n)}" for n in names]
    if watch is None:
        watch = {f"{c}.{n}": f"{c}.{n}" for c, info in system.components.items()
                 for n, kind in info.connectors
                 if kind == "output" and described[c].variables[n].type == "Real"}
    for column, where in watch.items():
        comp, name = where.split(".", 1)
        lines.append(f"watch {index[comp]} {vr(comp, name)} {column}")
    lines.append(f"run {step_size!r} {int(round(stop_time / step_size))}")
    return lines


def run_c_host(system: SystemInfo | str | os.PathLike, parameter_set: str | None, step_size: float,
               stop_time: float, watch: dict[str, str] | None = None, host: str | os.PathLike | None = None,
               env: dict | None = None) -> tuple[dict, float]:
    """({column: values} incl. "time", the stepping time the host measured [s]) of one run in
    the C host (``host``: default :func:`default_host`), in a clean environment (no
    LD_PRELOAD, no PYTHONPATH) unless ``env`` is given."""
    host = Path(host) if host is not None else default_host()
    with tempfile.TemporaryDirectory(prefix="snake_c_host_run_") as tmp:
        plan = Path(tmp) / "plan.txt"
        plan.write_text("\n".join(plan_lines(system, parameter_set, step_size, stop_time, tmp, watch)) + "\n")
        if env is None:
            env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONPATH", "PYTHONHOME")}
        proc = subprocess.run([str(host), str(plan)], capture_output=True, text=True, env=env, cwd=tmp)
    if proc.returncode != 0:
        raise RuntimeError(f"C host failed ({proc.returncode}): {proc.stderr.strip()[-600:]}")
    lines = proc.stdout.splitlines()
    names = lines[0].split(",")
    data = np.array([[float(x) for x in line.split(",")] for line in lines[1:]])
    seconds = float(proc.stderr.strip().splitlines()[-1].split()[1])
    return {name: data[:, k] for k, name in enumerate(names)}, seconds
