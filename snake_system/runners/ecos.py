"""Vico ecos as runners: ecospy in-process and its ``ecos`` CLI (a non-Python host), and one
FMU alone in each."""
from __future__ import annotations

import os
import subprocess
import sysconfig
import tempfile
from collections.abc import Sequence
from pathlib import Path

from ssp import wiring

from .common import (
    Package,
    ToolUnavailable,
    _columns_from_csv,
    _n_steps,
    _plant_columns,
    _read_columns,
    check_process,
    chosen_set,
    host_env,
    own_temp_folder,
)
from .registry import register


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


def _ecos_cli(path, step_size, stop_time, cwd, *extra_args) -> list[Path]:
    """``ecos simulate --path X --stopTime T --stepSize h ...`` in ``cwd``; its CSV files.

    ecos accumulates time in floating point and stops one step short of a stop time that is a
    multiple of the step; half a step more makes it take the last one."""
    cmd = [str(ecos_executable()), "simulate", "--path", str(Path(path).resolve()),
           "--stopTime", repr(stop_time + 0.5 * step_size), "--stepSize", repr(step_size),
           "-l", "warn", *extra_args]
    proc = subprocess.run(cmd, cwd=cwd, env=host_env(path), capture_output=True, text=True)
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
