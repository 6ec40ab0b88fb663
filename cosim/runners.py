"""The registry of runners: the same SSP package run by the project master and by other tools,
each behind one signature and one result type.

``RUNNERS[name].run(package, parameter_set, step_size, stop_time) -> RunResult``. Registered:

* ``master``, ``master-jacobi`` — the project master (cosim.master), Gauss-Seidel or Jacobi;
* ``fmpy-container`` — ``fmpy simulate SSP``: the container FMU at the archive root, the set's
  values given as start values;
* ``fmpy-ssp`` — fmpy's minimal SSP runner ``fmpy.ssp.simulation.simulate_ssp``;
* ``libcosim`` — libcosim through libcosimpy, CSV through its file observer;
* ``ecos``, ``ecos-cli`` — Vico ecos through ecospy in-process, and its ``ecos`` CLI (a
  non-Python host: libpython preloaded and the venv's site-packages on PYTHONPATH,
  :func:`ecos_cli_env`).

A tool that cannot run on this machine raises :class:`ToolUnavailable`. Step orders differ:
libcosim, ecos and fmpy's minimal runner step every FMU and then exchange (Jacobi), so the
controller sees the plant one communication step late; the project master (default) and fmpy's
container exchange along the signal flow first (Gauss-Seidel); ``master-jacobi`` reproduces the
Jacobi masters. Adding a tool: write ``run_<tool>(package, parameter_set, step_size,
stop_time) -> dict of columns`` and register it with :func:`register`; ``Runner.run`` wraps it
in a temporary folder of its own (:func:`own_temp_folder`) and returns a :class:`RunResult`.
"""
from __future__ import annotations

import contextlib
import csv
import os
import signal
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from fmpy.util import read_csv

from ssp import wiring

if TYPE_CHECKING:
    from .system import SystemInfo

#: an archive or FMU as a path
Package = str | os.PathLike
#: what a runner is: (package, parameter set, step, stop time) -> {column: values}
ToolFunction = Callable[[Package, str, float, float], dict]

#: the plant outputs every runner returns (with ``time``)
PLANT_OUTPUTS = ("w_x", "w_y", "v", "xi")


class ToolUnavailable(RuntimeError):
    """The tool cannot run on this machine (not installed, or a system library is missing)."""


class ToolCrashed(RuntimeError):
    """An external tool's process was killed by a signal (a crash inside the tool's process)."""


def check_process(proc: subprocess.CompletedProcess, tool: str) -> None:
    """Raise ToolCrashed (killed by a signal) or RuntimeError (non-zero exit) for ``proc``."""
    if proc.returncode < 0:
        try:
            name = signal.Signals(-proc.returncode).name
        except ValueError:
            name = f"signal {-proc.returncode}"
        raise ToolCrashed(f"{tool} was killed by {name}: {proc.stderr.strip()[-500:]}")
    if proc.returncode != 0:
        raise RuntimeError(f"{tool} failed ({proc.returncode}): {proc.stderr.strip()[-500:]}")


@dataclass
class RunResult:
    """What every runner returns: ``columns`` {"time", "plant.w_x", ...} -> numpy arrays
    (indexing a RunResult indexes its columns)."""
    tool: str
    parameter_set: str
    step_size: float
    stop_time: float
    columns: dict

    def __getitem__(self, key):
        return self.columns[key]


@dataclass(frozen=True)
class Runner:
    name: str
    label: str
    step_order: str            # "gauss-seidel" or "jacobi"
    function: Callable

    def run(self, package: Package | SystemInfo, parameter_set: str | None = None,
            step_size: float = wiring.STEP_SIZE, stop_time: float = wiring.STOP_TIME) -> RunResult:
        """Run ``parameter_set`` (default: the archive's default set) of ``package``; whatever
        the tool unpacks into the temporary folder is removed when it returns."""
        from .system import as_system
        system = as_system(package)
        package = system.path
        parameter_set = parameter_set or system.default_set or ""
        with own_temp_folder():
            columns = self.function(package, parameter_set, step_size, stop_time)
        return RunResult(self.name, parameter_set, step_size, stop_time, columns)


@contextlib.contextmanager
def own_temp_folder() -> Iterator[str]:
    """A fresh temporary folder as TMPDIR (for this process, its C++ libraries and the tools it
    starts) while a tool runs, removed afterwards with whatever the tool left there (ecos leaves
    its unpacked FMUs, ~6 MB a run)."""
    import shutil
    folder = tempfile.mkdtemp(prefix="snake_tool_")
    saved_env, saved_default = os.environ.get("TMPDIR"), tempfile.tempdir
    os.environ["TMPDIR"], tempfile.tempdir = folder, folder
    try:
        yield folder
    finally:
        tempfile.tempdir = saved_default
        if saved_env is None:
            os.environ.pop("TMPDIR", None)
        else:
            os.environ["TMPDIR"] = saved_env
        shutil.rmtree(folder, ignore_errors=True)


RUNNERS: dict[str, Runner] = {}


def register(name: str, label: str, step_order: str) -> Callable[[ToolFunction], ToolFunction]:
    """Decorator: add ``function(package, parameter_set, step_size, stop_time)`` to RUNNERS."""
    def add(function):
        RUNNERS[name] = Runner(name, label, step_order, function)
        return function
    return add


def _read_columns(path) -> dict:
    """{column name: values} of a tool's CSV. fmpy.util.read_csv reads the CSVs of fmpy and
    libcosim; ecos and OMSimulator separate their cells with ", " (OMSimulator also ends rows
    with a comma), which fmpy's reader takes for array cells (space-separated vectors), so those
    are read with the csv module."""
    with open(path, newline="") as f:
        f.readline()
        sample = f.readline()
    if ", " not in sample:
        traj = read_csv(path)
        return {name.strip(): traj[name] for name in traj.dtype.names}
    with open(path, newline="") as f:
        rows = [[c for c in row if c != ""] for row in csv.reader(f, skipinitialspace=True)]
    header = [h.strip() for h in rows[0]]
    data = np.array([[float(c) for c in row[:len(header)]] for row in rows[1:] if row], dtype=float)
    return {name: data[:, j] for j, name in enumerate(header)}


def _columns_from_csv(path, time_column, name_map):
    """{"time", ours...} from a tool's CSV."""
    named = _read_columns(path)
    out = {"time": named[time_column]}
    out.update({ours: named[theirs] for ours, theirs in name_map.items() if theirs in named})
    return out


def _plant_columns(pattern="{}"):
    return {f"plant.{k}": pattern.format(k) for k in PLANT_OUTPUTS}


def _n_steps(stop, step):
    return int(round(stop / step))


def _set_values(package, parameter_set):
    """[(component, variable, type, value text)] of a parameter set, as the SSD binds it."""
    from .system import as_system
    system = as_system(package)
    return [(comp, name, typ, value) for comp, info in system.components.items()
            for name, typ, value in info.parameter_sets[parameter_set]]


@contextlib.contextmanager
def chosen_set(package: str | os.PathLike, parameter_set: str) -> Iterator[Path]:
    """The archive for a tool that runs what SystemStructure.ssd binds: the package itself for
    its default set, else a temporary copy whose SystemStructure.ssd is the set's variant
    ``<set>.ssd`` (how a user picks a set in libcosim, ecos or OMSimulator: docs/running.md)."""
    from .system import as_system
    if parameter_set == as_system(package).default_set:
        yield Path(package)
        return
    with zipfile.ZipFile(package) as z, tempfile.TemporaryDirectory(prefix="snake_set_") as tmp:
        variant = f"{parameter_set}.ssd"
        if variant not in z.namelist():
            raise ValueError(f"parameter set {parameter_set!r}: {str(package)!r} has no {variant}")
        archive = Path(tmp) / f"{Path(package).stem}_{parameter_set}.ssp"
        with zipfile.ZipFile(archive, "w", zipfile.ZIP_DEFLATED) as out:
            for item in z.infolist():
                if item.filename.endswith(".ssd") and item.filename != "SystemStructure.ssd":
                    continue                        # one system description: the chosen one
                data = z.read(variant if item.filename == "SystemStructure.ssd" else item.filename)
                out.writestr(item, data)
        yield archive


# ----------------------------------------------------------------------------- project master
def _master(algorithm):
    def run(package, parameter_set, step_size, stop_time):
        from .master import simulate
        r = simulate(package, parameter_set, step_size=step_size, stop_time=stop_time,
                     algorithm=algorithm, reuse=False)     # its folder goes with the run
        return {k: r[k] for k in r.dtype.names or ()}
    return run


register("master", "project master (Gauss-Seidel)", "gauss-seidel")(_master("gauss-seidel"))
register("master-jacobi", "project master (Jacobi)", "jacobi")(_master("jacobi"))


# ----------------------------------------------------------------------------- fmpy CLI
@register("fmpy-container", "fmpy simulate (container)", "gauss-seidel")
def run_fmpy_container(package: Package, parameter_set: str, step_size: float, stop_time: float) -> dict:
    """``fmpy simulate SSP --start-values ...``: the container FMU at the archive root. Its own
    start values are the default set; the chosen set's values are given as start values (the
    container exposes every parameter a set binds, under the inner variable's name, or as
    ``component.name`` where two components have that name)."""
    from fmpy import read_model_description
    exposed = {v.name for v in read_model_description(str(package)).modelVariables}
    values = {(name if name in exposed else f"{comp}.{name}"): value
              for comp, name, _, value in _set_values(package, parameter_set)}
    return run_fmpy_cli(package, stop_time, step_size, values)


def run_fmpy_cli(package: Package, stop_time: float | None = None, step_size: float | None = None,
                 start_values: dict | None = None) -> dict:
    """``fmpy simulate SSP --output-file out.csv`` with optional start values."""
    fmpy_exe = Path(sys.executable).with_name("fmpy")
    cmd = [str(fmpy_exe) if fmpy_exe.exists() else "fmpy", "simulate", str(package)]
    if stop_time is not None:
        cmd += ["--stop-time", repr(float(stop_time))]
    cmd += ["--output-interval", repr(float(step_size or wiring.STEP_SIZE))]
    if start_values:
        cmd += ["--start-values"] + [str(x) for kv in start_values.items() for x in kv]
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out.csv"
        proc = subprocess.run(cmd + ["--output-file", str(out)], capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"fmpy simulate failed ({proc.returncode}): {proc.stderr.strip()[-500:]}")
        return _columns_from_csv(out, "time", _plant_columns())


# ----------------------------------------------------------------------------- libcosim
@register("libcosim", "libcosim", "jacobi")
def run_libcosim(package: Package, parameter_set: str, step_size: float, stop_time: float) -> dict:
    """libcosim's fixed-step (Jacobi) master, results through its CSV file observer. It applies
    the binding of SystemStructure.ssd; another set runs from its variant (:func:`chosen_set`)."""
    try:
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
    except Exception as exc:  # pragma: no cover - depends on the machine
        raise ToolUnavailable(f"libcosimpy cannot be imported: {exc}") from None
    log_output_level(CosimLogLevel.ERROR)
    with tempfile.TemporaryDirectory() as tmp, chosen_set(package, parameter_set) as archive:
        ex = CosimExecution.from_ssp_file(str(archive), step_size=int(round(step_size * 1e9)))
        observer = CosimObserver.create_to_dir(tmp)
        ex.add_observer(observer)
        ex.simulate_until(int(round(stop_time * 1e9)))
        del ex, observer
        files = list(Path(tmp).glob("plant_*.csv"))
        if not files:
            raise RuntimeError("libcosim wrote no CSV for the plant")
        return _columns_from_csv(files[0], "Time", _plant_columns())


# ----------------------------------------------------------------------------- ecos
def _ecospy():
    try:
        import ecospy
        return ecospy
    except OSError as exc:
        raise ToolUnavailable(f"ecospy's library cannot load ({exc}); on Debian: "
                              "apt-get install libtbb12") from None
    except ImportError as exc:  # pragma: no cover
        raise ToolUnavailable(f"ecospy is not installed: {exc}") from None


@register("ecos", "ecos (ecospy)", "jacobi")
def run_ecos(package: Package, parameter_set: str, step_size: float, stop_time: float) -> dict:
    """ecos in-process through ecospy, CSV writer; the set's binding (from SystemStructure.ssd or
    its variant, :func:`chosen_set`) applied by name, as ecos applies a set only when named."""
    ecospy = _ecospy()
    with tempfile.TemporaryDirectory() as tmp, chosen_set(package, parameter_set) as archive:
        out = Path(tmp) / "ecos.csv"
        with ecospy.EcosSimulation(ssp_path=str(archive), step_size=step_size) as sim:
            sim.add_csv_writer(str(out))
            sim.init(parameter_set=parameter_set)
            sim.step(_n_steps(stop_time, step_size))      # step_until drops the last step
        return _ecos_columns(out)


def _ecos_columns(path):
    return _columns_from_csv(path, "time", _plant_columns("plant::{}[REAL]"))


def ecos_executable() -> Path:
    """The ``ecos`` CLI bundled with ecospy (made executable: the wheel ships it without +x)."""
    ecospy_dir = Path(sysconfig.get_paths()["purelib"]) / "ecospy" / "binaries"
    exe = ecospy_dir / "ecos"
    if not exe.exists():
        raise ToolUnavailable("ecospy's ecos CLI is not installed")
    for f in (exe, ecospy_dir / "proxyfmu"):
        if f.exists() and not os.access(f, os.X_OK):
            f.chmod(f.stat().st_mode | 0o111)
    return exe


def libpython_path() -> str:
    """The shared libpython of this interpreter (a pythonfmu FMU calls into it)."""
    lib = os.path.join(sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("LDLIBRARY"))
    if not lib.endswith(".so") and ".so." not in lib:
        raise ToolUnavailable(f"this Python has no shared libpython ({lib}); a non-Python host "
                              "cannot run pythonfmu FMUs with it")
    return lib


def ecos_cli_env() -> dict:
    """Environment for a non-Python host: libpython preloaded, this venv's packages importable."""
    env = dict(os.environ)
    env["LD_PRELOAD"] = libpython_path()
    env["PYTHONPATH"] = os.pathsep.join(
        p for p in [sysconfig.get_paths()["purelib"], env.get("PYTHONPATH", "")] if p)
    return env


def _ecos_cli(path, step_size, stop_time, cwd, *extra_args) -> list[Path]:
    """``ecos simulate --path X --stopTime T --stepSize h ...`` in ``cwd``; its CSV files.

    ecos accumulates time in floating point and stops one step short of a stop time that is a
    multiple of the step; half a step more makes it take the last one."""
    cmd = [str(ecos_executable()), "simulate", "--path", str(Path(path).resolve()),
           "--stopTime", repr(stop_time + 0.5 * step_size), "--stepSize", repr(step_size),
           "-l", "warn", *extra_args]
    proc = subprocess.run(cmd, cwd=cwd, env=ecos_cli_env(), capture_output=True, text=True)
    check_process(proc, "ecos CLI")
    files = list(Path(cwd).glob("*.csv"))
    if not files:
        raise RuntimeError(f"ecos CLI wrote no CSV: {proc.stdout[-300:]}")
    return files


@register("ecos-cli", "ecos CLI", "jacobi")
def run_ecos_cli(package: Package, parameter_set: str, step_size: float, stop_time: float) -> dict:
    """``ecos simulate --path SSP ... --parameterSet NAME`` on the set's archive
    (:func:`chosen_set`); it writes ``<system>.csv`` into its working folder (here a temporary
    one)."""
    with tempfile.TemporaryDirectory() as tmp, chosen_set(package, parameter_set) as archive:
        files = _ecos_cli(archive, step_size, stop_time, tmp, "--parameterSet", parameter_set)
        return _ecos_columns(files[0])


# ----------------------------------------------------------------------------- OMSimulator
def omsimulator_home() -> Path:
    """OMSimulator's folder: $OMSIMULATOR_HOME, else .tools/omsimulator (make setup unpacks it)."""
    home = Path(os.environ.get("OMSIMULATOR_HOME") or Path(__file__).resolve().parents[1] / ".tools" / "omsimulator")
    if not (home / "lib" / "x86_64-linux-gnu" / "OMSimulator").is_dir():
        raise ToolUnavailable(f"OMSimulator is not installed at {str(home)!r}: `make setup` unpacks it "
                              "where this project's machines provide a build; elsewhere `pip install "
                              "omsimulator` (needs internet) and set OMSIMULATOR_HOME")
    return home


_OMS_SCRIPT = """
import sys
from OMSimulator import SSP
archive, out, stop, step = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
inst = SSP(archive).instantiate()
inst.setResultFile(out); inst.setStopTime(stop); inst.setFixedStepSize(step)
inst.initialize(); inst.simulate(); inst.terminate(); inst.delete()
"""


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
    """``OMSimulator SSP --stopTime=T --stepSize=h --resultFile=out.csv`` (a C++ host: libpython
    preloaded, as for the ecos CLI) on the set's archive (:func:`chosen_set`)."""
    exe = omsimulator_home() / "bin" / "OMSimulator"
    with tempfile.TemporaryDirectory() as tmp, chosen_set(package, parameter_set) as archive:
        out = Path(tmp) / "oms.csv"
        cmd = [str(exe), str(Path(archive).resolve()), f"--stopTime={stop_time!r}", f"--stepSize={step_size!r}",
               f"--resultFile={out}"]
        proc = subprocess.run(cmd, cwd=tmp, env=ecos_cli_env(), capture_output=True, text=True)
        if proc.returncode != 0 or not out.exists():
            raise RuntimeError(f"OMSimulator CLI failed ({proc.returncode}): "
                               f"{(proc.stderr or proc.stdout).strip()[-400:]}")
        return _omsimulator_columns(out)


# ----------------------------------------------------------------------------- fmpy SSP
@register("fmpy-ssp", "fmpy.ssp.simulate_ssp", "jacobi")
def run_fmpy_ssp(package: Package, parameter_set: str, step_size: float, stop_time: float) -> dict:
    """fmpy's minimal runner ``simulate_ssp`` with an explicit step size.

    It ignores the SSD's bindings, so the chosen set is passed as its ``parameter_set``
    argument with names ``component.variable``; Booleans are given as 0/1 numbers because it
    converts with ``value != 0.0`` (the ssv text "false" would become True). It labels each row
    with the time at the start of the step whose results it holds; it is relabelled here.
    """
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import Parameter, ParameterSet

    ps = ParameterSet(name=parameter_set)
    for comp, name, typ, value in _set_values(package, parameter_set):
        p = Parameter(name=f"{comp}.{name}")
        p.type = typ
        p.value = _ssp_number(typ, value)
        ps.parameters.append(p)
    # stop slightly below the last point: its `while time < stop` loop accumulates round-off
    r = simulate_ssp(str(package), stop_time=stop_time - 0.5 * step_size, step_size=step_size,
                     parameter_set=ps)
    out = {"time": r["time"] + step_size}
    for k in PLANT_OUTPUTS:
        out[f"plant.{k}"] = r[f"plant.{k}"]
    return out


def _ssp_number(typ: str, text: str) -> float:
    """A set's value as fmpy's runner takes it: Booleans as 0/1 (it tests ``value != 0.0``)."""
    if typ == "Boolean":
        return 1.0 if text.strip().lower() == "true" else 0.0
    return int(text) if typ == "Integer" else float(text)


# ----------------------------------------------------------------------------- single FMUs
@own_temp_folder()
def run_fmu_in_libcosim(fmu: Package, outputs: Sequence[str], start_values: dict | None = None,
                        stop_time: float = 1.0, step_size: float = wiring.STEP_SIZE) -> dict:
    """One FMU alone in libcosim: {output: final value}."""
    try:
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
        from libcosimpy.CosimSlave import CosimLocalSlave
    except Exception as exc:  # pragma: no cover
        raise ToolUnavailable(f"libcosimpy cannot be imported: {exc}") from None
    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_step_size(step_size=int(round(step_size * 1e9)))
    slave = CosimLocalSlave(fmu_path=str(Path(fmu).resolve()), instance_name="fmu")
    idx = ex.add_local_slave(slave)
    refs = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}
    for name, value in (start_values or {}).items():
        if isinstance(value, bool):
            ex.boolean_initial_value(idx, refs[name], value)
        else:
            ex.real_initial_value(idx, refs[name], float(value))
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    ex.simulate_until(int(round(stop_time * 1e9)))
    values = observer.last_real_values(idx, [refs[o] for o in outputs])
    return dict(zip(outputs, values))


@own_temp_folder()
def run_fmu_in_ecos(fmu: Package, outputs: Sequence[str], start_values: dict | None = None,
                    stop_time: float = 1.0, step_size: float = wiring.STEP_SIZE) -> dict:
    """One FMU alone in ecos (ecospy, in-process): {output: final value}."""
    ecospy = _ecospy()
    from ecospy.EcosSimulationStructure import EcosSimulationStructure
    with EcosSimulationStructure() as structure:
        structure.add_model("fmu", str(Path(fmu).resolve()))
        if start_values:
            structure.add_parameter_set("start", {f"fmu::{k}": v for k, v in start_values.items()})
        with ecospy.EcosSimulation(structure=structure, step_size=step_size) as sim:
            sim.init(parameter_set="start" if start_values else None)
            sim.step(_n_steps(stop_time, step_size))
            return {o: sim.get_real(f"fmu::{o}") for o in outputs}


@own_temp_folder()
def run_fmu_in_ecos_cli(fmu: Package, stop_time: float = 1.0, step_size: float = wiring.STEP_SIZE) -> dict:
    """``ecos simulate --path X.fmu`` (non-Python host, libpython preloaded): the CSV columns."""
    with tempfile.TemporaryDirectory() as tmp:
        return _read_columns(_ecos_cli(fmu, step_size, stop_time, tmp)[0])
