"""fmpy as runners: ``fmpy simulate`` on the container FMU at the archive's root, and fmpy's
minimal SSP runner ``simulate_ssp``."""
from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

from ssp import wiring

from .common import PLANT_OUTPUTS, Package, _columns_from_csv, _plant_columns, _set_values
from .registry import register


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
