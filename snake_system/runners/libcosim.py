"""libcosim (libcosimpy) as a runner, and one FMU alone in it."""
from __future__ import annotations

import tempfile
from collections.abc import Sequence
from pathlib import Path

from ssp import wiring

from .common import Package, ToolUnavailable, _columns_from_csv, _plant_columns, chosen_set, own_temp_folder
from .registry import register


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
