"""The one place that reaches into fmpy's internals: an FMU's raw ctypes functions (fmpy keeps
them in its slaves' private ``_functions``, with their argtypes set). fmpy's checked wrappers
cost ~3 us a call; the stepping loops call these and check the returned status themselves."""
from __future__ import annotations

from typing import Any


def raw_function(slave: Any, name: str) -> Any:
    """The ctypes function ``name`` (e.g. "fmi2DoStep") of an fmpy FMU2Slave or FMU3Slave."""
    return slave._functions[name]
