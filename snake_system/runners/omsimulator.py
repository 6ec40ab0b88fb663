"""OpenModelica's OMSimulator as runners: its Python API (in a child process) and its CLI."""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from .common import Package, ToolUnavailable, _plant_columns, _read_columns, chosen_set, host_env
from .registry import register


def omsimulator_home() -> Path:
    """OMSimulator's folder: $OMSIMULATOR_HOME, else .tools/omsimulator (make test and make
    cross-tool unpack it)."""
    home = Path(os.environ.get("OMSIMULATOR_HOME") or Path(__file__).resolve().parents[2] / ".tools" / "omsimulator")
    if not (home / "lib" / "x86_64-linux-gnu" / "OMSimulator").is_dir():
        raise ToolUnavailable(f"OMSimulator is not installed at {str(home)!r}: `make test` (or `make "
                              "cross-tool`) unpacks it where this project's machines provide a build; "
                              "elsewhere `pip install omsimulator` (needs internet) and set OMSIMULATOR_HOME")
    return home


_OMS_SCRIPT = """
import sys
from OMSimulator import SSP
archive, out, stop, step = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
inst = SSP(archive).instantiate()
inst.setResultFile(out); inst.setStopTime(stop); inst.setFixedStepSize(step)
inst.initialize(); inst.simulate(); inst.terminate(); inst.delete()
"""


#: OMSimulator's strongly coupled system (SC): the components of the archive as Model Exchange
#: FMUs in one system, integrated by OMSimulator's own solver ("euler" at a fixed step, or
#: "cvode" with a tolerance); docs/tools.md quotes it. Its SSD annotations reader takes any
#: annotation of ours for a solver without a name: those are dropped first.
_OMS_SC_SCRIPT = """
import sys
from OMSimulator import SSP, CRef
archive, out, stop, method, setting = sys.argv[1], sys.argv[2], float(sys.argv[3]), sys.argv[4], float(sys.argv[5])
model = SSP(archive)
system = model.activeVariant.system
system.solvers = [s for s in system.solvers if "name" in s]
option = {"stepSize": setting} if method == "euler" else {"tolerance": setting}
model.newSolver({"name": "sc", "method": method, **option})
for component in sys.argv[6:]:
    model.setSolver(CRef(system.name, component), "sc")
inst = model.instantiate()
inst.setResultFile(out); inst.setStopTime(stop)
inst.initialize(); inst.simulate(); inst.terminate(); inst.delete()
"""


def run_omsimulator_sc(package: Package, parameter_set: str, stop_time: float, method: str = "euler",
                       setting: float = 1e-4) -> dict:
    """The set's archive as OMSimulator's strongly coupled system: every component through its
    Model Exchange interface, integrated by OMSimulator (``method`` "euler" with step
    ``setting``, or "cvode" with tolerance ``setting``); the plant's columns as the runners
    return them. Not a registered runner: it integrates the continuous loop, which the sampled
    runners approximate (tests/cosim/test_continuous.py compares them)."""
    from cosim.system import as_system
    lib = omsimulator_home() / "lib" / "x86_64-linux-gnu"
    with tempfile.TemporaryDirectory() as tmp, chosen_set(package, parameter_set) as archive:
        out = Path(tmp) / "oms_sc.csv"
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(lib), os.environ.get("PYTHONPATH")]))}
        args = [str(Path(archive).resolve()), str(out), repr(stop_time), method, repr(setting),
                *as_system(archive).components]
        proc = subprocess.run([sys.executable, "-c", _OMS_SC_SCRIPT, *args], capture_output=True, text=True,
                              env=env, cwd=tmp)
        if proc.returncode != 0 or not out.exists():
            raise RuntimeError(f"OMSimulator (SC) failed ({proc.returncode}): {proc.stderr.strip()[-400:]}")
        return _omsimulator_columns(out)


@register("omsimulator", "OMSimulator (Python API)", "gauss-seidel")
def run_omsimulator(package: Package, parameter_set: str, step_size: float, stop_time: float) -> dict:
    """OMSimulator's Python API (``SSP(path).instantiate()``, Gauss-Seidel), in a child process,
    on the set's archive (:func:`chosen_set`: OMSimulator applies every binding of
    SystemStructure.ssd, of which there is one). Its CSV holds every time point twice: the last
    row of each time is kept."""
    lib = omsimulator_home() / "lib" / "x86_64-linux-gnu"
    with tempfile.TemporaryDirectory() as tmp, chosen_set(package, parameter_set) as archive:
        out = Path(tmp) / "oms.csv"
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(lib), os.environ.get("PYTHONPATH")]))}
        args = [str(Path(archive).resolve()), str(out), repr(stop_time), repr(step_size)]
        proc = subprocess.run([sys.executable, "-c", _OMS_SCRIPT, *args], capture_output=True, text=True,
                              env=env, cwd=tmp)
        if proc.returncode != 0 or not out.exists():
            raise RuntimeError(f"OMSimulator failed ({proc.returncode}): {proc.stderr.strip()[-400:]}")
        return _omsimulator_columns(out)


def _omsimulator_columns(path) -> dict:
    """Our columns of an OMSimulator CSV (names prefixed with the model and system); it writes
    every time point twice: the last row of each time is kept."""
    named = _read_columns(path)
    prefix = next(n[:-len("plant.w_x")] for n in named if n.endswith(".plant.w_x"))
    columns = {"time": named["time"], **{ours: named[prefix + theirs] for ours, theirs in
                                         _plant_columns("plant.{}").items()}}
    t = columns["time"]
    last = np.r_[t[1:] != t[:-1], True]
    return {k: v[last] for k, v in columns.items()}


@register("omsimulator-cli", "OMSimulator CLI", "gauss-seidel")
def run_omsimulator_cli(package: Package, parameter_set: str, step_size: float, stop_time: float) -> dict:
    """``OMSimulator SSP --stopTime=T --stepSize=h --resultFile=out.csv`` (a C++ host: a clean
    environment for native FMUs, libpython preloaded for pythonfmu ones: :func:`host_env`) on
    the set's archive (:func:`chosen_set`)."""
    exe = omsimulator_home() / "bin" / "OMSimulator"
    with tempfile.TemporaryDirectory() as tmp, chosen_set(package, parameter_set) as archive:
        out = Path(tmp) / "oms.csv"
        cmd = [str(exe), str(Path(archive).resolve()), f"--stopTime={stop_time!r}", f"--stepSize={step_size!r}",
               f"--resultFile={out}"]
        proc = subprocess.run(cmd, cwd=tmp, env=host_env(archive), capture_output=True, text=True)
        if proc.returncode != 0 or not out.exists():
            raise RuntimeError(f"OMSimulator CLI failed ({proc.returncode}): "
                               f"{(proc.stderr or proc.stdout).strip()[-400:]}")
        return _omsimulator_columns(out)
