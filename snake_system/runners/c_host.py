"""The project's C host (cosim.c_host: fmi_host.c, a minimal FMI 2.0 / 3.0 master with no Python
in its process) as a runner."""
from __future__ import annotations

from .common import PLANT_OUTPUTS, Package, ToolUnavailable, host_env
from .registry import register


@register("c-host", "C host (fmi_host.c, no Python)", "gauss-seidel")
def run_c_host(package: Package, parameter_set: str, step_size: float, stop_time: float) -> dict:
    """The set in the C host, Gauss-Seidel in the project master's exchange order, in a clean
    environment for native FMUs (libpython preloaded for pythonfmu ones: :func:`host_env`)."""
    from cosim.c_host import default_host
    from cosim.c_host import run_c_host as run
    try:
        host = default_host()
    except RuntimeError as exc:            # no C compiler on this machine
        raise ToolUnavailable(str(exc)) from None
    watch = {f"plant.{k}": f"plant.{k}" for k in PLANT_OUTPUTS}
    columns, _seconds = run(package, parameter_set, step_size, stop_time, watch=watch, host=host,
                            env=host_env(package))
    return columns
