"""The registry: every runner behind one signature (:class:`Runner`) and one result type
(:class:`RunResult`); :func:`register` adds one."""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from ssp import wiring

from .common import Package

if TYPE_CHECKING:
    from cosim.system import SystemInfo




#: what a runner is: (package, parameter set, step, stop time) -> {column: values}
ToolFunction = Callable[[Package, str, float, float], dict]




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
        from cosim.system import as_system
        system = as_system(package)
        package = system.path
        parameter_set = parameter_set or system.default_set or ""
        from .common import own_temp_folder
        with own_temp_folder():
            columns = self.function(package, parameter_set, step_size, stop_time)
        return RunResult(self.name, parameter_set, step_size, stop_time, columns)


RUNNERS: dict[str, Runner] = {}


def register(name: str, label: str, step_order: str) -> Callable[[ToolFunction], ToolFunction]:
    """Decorator: add ``function(package, parameter_set, step_size, stop_time)`` to RUNNERS."""
    def add(function):
        RUNNERS[name] = Runner(name, label, step_order, function)
        return function
    return add
