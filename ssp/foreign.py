"""Run ``system.ssp`` in other masters and tools, each returning the same kind of result.

* ``fmpy simulate system.ssp`` — the stock fmpy CLI on the container FMU at the archive root;
* libcosim through libcosimpy (``CosimExecution.from_ssp_file``), CSV through its file observer;
* Vico ecos through ecospy in-process, and through the ``ecos`` CLI (a non-Python host: it
  needs libpython preloaded and the venv's site-packages on PYTHONPATH, see :func:`ecos_cli_env`);
* fmpy's minimal SSP runner ``fmpy.ssp.simulation.simulate_ssp``.

Every runner returns ``{"time", "plant.w_x", "plant.w_y", "plant.v", "plant.xi", ...}`` as numpy
arrays (a dict of columns), so results can be compared column by column.

Step orders differ: libcosim, ecos and fmpy's minimal runner step every FMU and then exchange
(Jacobi), so the controller sees the plant one communication step late; the project master
(default) and fmpy's container exchange along the signal flow first (Gauss-Seidel). With
``simulate(..., algorithm="jacobi")`` the project master reproduces the Jacobi masters.
"""
from __future__ import annotations

import csv
import os
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

import numpy as np

from . import wiring

COLUMNS = ("plant.w_x", "plant.w_y", "plant.v", "plant.xi")


class ToolUnavailable(RuntimeError):
    """The tool cannot run on this machine (not installed, or a system library is missing)."""


def _columns_from_csv(path, time_column, name_map, delimiter=","):
    with open(path, newline="") as f:
        rows = list(csv.reader(f, delimiter=delimiter))
    header = [h.strip() for h in rows[0]]
    data = np.array([[float(x) for x in r] for r in rows[1:] if r], dtype=float)
    out = {"time": data[:, header.index(time_column)]}
    for ours, theirs in name_map.items():
        if theirs in header:
            out[ours] = data[:, header.index(theirs)]
    return out


def _n_steps(stop, step):
    return int(round(stop / step))


# ----------------------------------------------------------------------------- fmpy CLI
def run_fmpy_cli(ssp, stop_time=None, step_size=None, start_values=None, workdir=None) -> dict:
    """``fmpy simulate SSP --output-file out.csv`` (the container FMU at the archive root)."""
    fmpy_exe = Path(sys.executable).with_name("fmpy")
    cmd = [str(fmpy_exe) if fmpy_exe.exists() else "fmpy", "simulate", str(ssp)]
    if stop_time is not None:
        cmd += ["--stop-time", repr(float(stop_time))]
    cmd += ["--output-interval", repr(float(step_size or wiring.STEP_SIZE))]
    if start_values:
        cmd += ["--start-values"] + [str(x) for kv in start_values.items() for x in kv]
    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        out = Path(tmp) / "out.csv"
        proc = subprocess.run(cmd + ["--output-file", str(out)], capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"fmpy simulate failed ({proc.returncode}): {proc.stderr.strip()[-500:]}")
        return _columns_from_csv(out, "time", {f"plant.{k}": k for k in ("w_x", "w_y", "v", "xi")})


# ----------------------------------------------------------------------------- libcosim
def run_libcosim(ssp, parameter_set="closed_loop", stop_time=wiring.STOP_TIME,
                 step_size=wiring.STEP_SIZE, workdir=None) -> dict:
    """libcosim's fixed-step (Jacobi) master, results through its CSV file observer.

    libcosim applies each component's first ParameterBinding (``closed_loop``) by itself; for
    another set its .ssv values are given as initial values (``real/boolean_initial_value``)."""
    try:
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
    except Exception as exc:  # pragma: no cover - depends on the machine
        raise ToolUnavailable(f"libcosimpy cannot be imported: {exc}") from None
    from .master import read_system
    log_output_level(CosimLogLevel.ERROR)
    system = read_system(ssp)
    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        ex = CosimExecution.from_ssp_file(str(ssp), step_size=int(round(step_size * 1e9)))
        if parameter_set != system.parameter_set_names[0]:
            for comp, info in system.components.items():
                idx = ex.slave_index_from_instance_name(comp)
                refs = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}
                for name, typ, value in info.parameter_sets[parameter_set]:
                    if typ == "Boolean":
                        ex.boolean_initial_value(idx, refs[name], value.strip().lower() == "true")
                    else:
                        ex.real_initial_value(idx, refs[name], float(value))
        observer = CosimObserver.create_to_dir(tmp)
        ex.add_observer(observer)
        ex.simulate_until(int(round(stop_time * 1e9)))
        del ex, observer
        files = list(Path(tmp).glob("plant_*.csv"))
        if not files:
            raise RuntimeError("libcosim wrote no CSV for the plant")
        return _columns_from_csv(files[0], "Time", {f"plant.{k}": k for k in ("w_x", "w_y", "v", "xi")})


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


def run_ecos(ssp, parameter_set="closed_loop", stop_time=wiring.STOP_TIME,
             step_size=wiring.STEP_SIZE, workdir=None) -> dict:
    """ecos in-process through ecospy, parameter set applied by name, CSV writer."""
    ecospy = _ecospy()
    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        out = Path(tmp) / "ecos.csv"
        with ecospy.EcosSimulation(ssp_path=str(ssp), step_size=step_size) as sim:
            sim.add_csv_writer(str(out))
            sim.init(parameter_set=parameter_set)
            sim.step(_n_steps(stop_time, step_size))      # step_until drops the last step
        return _ecos_columns(out)


def _ecos_columns(path):
    return _columns_from_csv(path, "time", {f"plant.{k}": f"plant::{k}[REAL]"
                                            for k in ("w_x", "w_y", "v", "xi")})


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


def run_ecos_cli(ssp, parameter_set="closed_loop", stop_time=wiring.STOP_TIME,
                 step_size=wiring.STEP_SIZE, workdir=None, extra_args=()) -> dict:
    """``ecos simulate --path SSP --stopTime T --stepSize h --parameterSet NAME``.

    ecos accumulates time in floating point and stops one step short of a stop time that is a
    multiple of the step; half a step more makes it take the last one."""
    exe = ecos_executable()
    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        cmd = [str(exe), "simulate", "--path", str(Path(ssp).resolve()),
               "--stopTime", repr(stop_time + 0.5 * step_size), "--stepSize", repr(step_size),
               "--parameterSet", parameter_set, "-l", "warn", *extra_args]
        proc = subprocess.run(cmd, cwd=tmp, env=ecos_cli_env(), capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"ecos CLI failed ({proc.returncode}): {proc.stderr.strip()[-500:]}")
        files = [f for f in Path(tmp).glob("*.csv")]
        if not files:
            raise RuntimeError(f"ecos CLI wrote no CSV: {proc.stdout[-300:]}")
        return _ecos_columns(files[0])


# ----------------------------------------------------------------------------- fmpy SSP
def run_fmpy_ssp(ssp, parameter_set="closed_loop", stop_time=wiring.STOP_TIME,
                 step_size=wiring.STEP_SIZE) -> dict:
    """fmpy's minimal runner ``simulate_ssp`` with an explicit step size.

    It ignores the SSD's bindings, so the chosen set is passed as its ``parameter_set``
    argument with names ``component.variable``; Booleans are given as 0/1 numbers because it
    converts with ``value != 0.0`` (the ssv text "false" would become True). It labels each row
    with the time at the start of the step whose results it holds; it is relabelled here.
    """
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import Parameter, ParameterSet

    from .master import read_system
    system = read_system(ssp)
    ps = ParameterSet(name=parameter_set)
    for comp, info in system.components.items():
        for name, typ, value in info.parameter_sets[parameter_set]:
            p = Parameter(name=f"{comp}.{name}")
            p.type = typ
            p.value = (1.0 if value.strip().lower() == "true" else 0.0) if typ == "Boolean" else float(value)
            ps.parameters.append(p)
    # stop slightly below the last point: its `while time < stop` loop accumulates round-off
    r = simulate_ssp(str(ssp), stop_time=stop_time - 0.5 * step_size, step_size=step_size,
                     parameter_set=ps)
    out = {"time": r["time"] + step_size}
    for k in ("w_x", "w_y", "v", "xi"):
        out[f"plant.{k}"] = r[f"plant.{k}"]
    return out


# ----------------------------------------------------------------------------- single FMUs
def run_fmu_in_libcosim(fmu, outputs, start_values=None, stop_time=1.0, step_size=wiring.STEP_SIZE):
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


def run_fmu_in_ecos(fmu, outputs, start_values=None, stop_time=1.0, step_size=wiring.STEP_SIZE):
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


def run_fmu_in_ecos_cli(fmu, stop_time=1.0, step_size=wiring.STEP_SIZE):
    """``ecos simulate --path X.fmu`` (non-Python host, libpython preloaded): the CSV columns."""
    exe = ecos_executable()
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [str(exe), "simulate", "--path", str(Path(fmu).resolve()), "--stopTime",
               repr(stop_time + 0.5 * step_size), "--stepSize", repr(step_size), "-l", "warn"]
        proc = subprocess.run(cmd, cwd=tmp, env=ecos_cli_env(), capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"ecos CLI failed ({proc.returncode}): {proc.stderr.strip()[-300:]}")
        path = next(Path(tmp).glob("*.csv"))
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
        header = [h.strip() for h in rows[0]]
        return {h: [float(r[i]) for r in rows[1:] if r] for i, h in enumerate(header)}


# ----------------------------------------------------------------------------- comparison
def compare(ssp, parameter_sets=("closed_loop", "straight_gait")) -> list[dict]:
    """Run every tool on every set; rows with final CoM, mean speed over the last 5 s and the
    differences to the project master (Gauss-Seidel) - or the reason a tool could not run."""
    import time as _time

    from .master import simulate

    def as_dict(r):
        return {k: r[k] for k in r.dtype.names}

    rows = []
    for pset in parameter_sets:
        sv = None if pset == "closed_loop" else {"outer_loop": "false"}
        runners = {
            "project master (Gauss-Seidel)": lambda: as_dict(simulate(ssp, pset)),
            "project master (Jacobi)": lambda: as_dict(simulate(ssp, pset, algorithm="jacobi")),
            "fmpy simulate (container)": lambda: run_fmpy_cli(ssp, start_values=sv),
            "libcosim": lambda: run_libcosim(ssp, pset),
            "ecos (ecospy)": lambda: run_ecos(ssp, pset),
            "ecos CLI": lambda: run_ecos_cli(ssp, pset),
            "fmpy.ssp.simulate_ssp": lambda: run_fmpy_ssp(ssp, pset),
        }
        reference = None
        for tool, run in runners.items():
            t0 = _time.perf_counter()
            try:
                r = run()
            except Exception as exc:
                rows.append({"set": pset, "tool": tool, "error": str(exc)})
                continue
            wall = _time.perf_counter() - t0
            pos = np.array([r["plant.w_x"][-1], r["plant.w_y"][-1]])
            t = r["time"]
            v = float(r["plant.v"][t >= t[-1] - 5.0 - 1e-9].mean())
            if reference is None:
                reference = (pos, v)
            rows.append({"set": pset, "tool": tool, "w_x": pos[0], "w_y": pos[1], "mean_v": v,
                         "d_pos": float(np.linalg.norm(pos - reference[0]) / np.linalg.norm(reference[0])),
                         "d_v": abs(v - reference[1]) / abs(reference[1]), "wall": wall})
    return rows


def format_table(rows) -> str:
    lines = [f"{'set':14} {'tool':32} {'w_x [m]':>10} {'w_y [m]':>10} {'mean v':>8} "
             f"{'d pos':>8} {'d v':>8} {'wall s':>7}"]
    for r in rows:
        if "error" in r:
            lines.append(f"{r['set']:14} {r['tool']:32} could not run: {r['error']}")
        else:
            lines.append(f"{r['set']:14} {r['tool']:32} {r['w_x']:10.4f} {r['w_y']:10.4f} "
                         f"{r['mean_v']:8.4f} {100 * r['d_pos']:7.3f}% {100 * r['d_v']:7.3f}% "
                         f"{r['wall']:7.2f}")
    return "\n".join(lines)
