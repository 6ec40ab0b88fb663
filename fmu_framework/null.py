"""Do-nothing twins of the project's FMUs: the floor of the FMU technology, for the benchmark.

A twin is a plain pythonfmu slave (no ``TableSlave``, no model) with the same variables as the
FMU of a spec (names, types, causalities, variabilities, start values, value references), whose
getters and setters only read and store a value and whose ``do_step`` does nothing. Under the
same master and wiring, the twins' cost per step is what pythonfmu and the master cost alone;
the benchmark reports the real FMUs against it.
"""
from __future__ import annotations

import dataclasses
import tempfile
from pathlib import Path
from typing import Any

from .atomic import PathLike
from .build import FmuSpec, build_fmu
from .runtime import DEFAULT_VARIABILITY, expand

_SCRIPT = '''"""Do-nothing twin of {identifier}.fmu (fmu_framework.null): same variables, no model."""
from pythonfmu import Fmi2Slave
from pythonfmu.enums import Fmi2Causality, Fmi2Variability
from pythonfmu.variables import Boolean, Integer, Real

VARIABLES = {variables!r}
KIND = {{"Real": Real, "Integer": Integer, "Boolean": Boolean}}


class {identifier}(Fmi2Slave):
    author = "snake-cosim benchmark"
    description = "do-nothing twin of {identifier}"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.values = {{}}
        for name, kind, causality, variability, start in VARIABLES:
            self.values[name] = start
            setter = None if causality in ("output", "calculatedParameter") else (
                lambda value, name=name: self.values.__setitem__(name, value))
            self.register_variable(KIND[kind](
                name, start=None if causality in ("output", "calculatedParameter") else start,
                causality=getattr(Fmi2Causality, causality),
                variability=getattr(Fmi2Variability, variability),
                getter=lambda name=name: self.values[name], setter=setter))

    def do_step(self, current_time, step_size):
        return True
'''


def null_script(spec: FmuSpec, sizes: dict) -> str:
    """The twin's slave script for an FMU of ``sizes``."""
    zero = {"Real": 0.0, "Integer": 0, "Boolean": False}
    variables = [(name, row.type, row.causality,
                  row.variability or DEFAULT_VARIABILITY[row.causality],
                  zero[row.type] if row.start is None else row.start_of(i))
                 for name, row, i in expand(spec.table, sizes)]
    return _SCRIPT.format(identifier=spec.identifier, variables=variables)


def build_null_fmu(spec: FmuSpec, dest: PathLike, n_links: int, default_experiment: dict,
                   **options: Any) -> Path:
    """Build the do-nothing twin of ``spec``'s FMU at ``dest`` (same identifier, same table)."""
    sizes = spec.sizes(spec.check_links(n_links), **options)
    with tempfile.TemporaryDirectory(prefix="snake_null_") as tmp:
        script = Path(tmp) / spec.script.name
        script.write_text(null_script(spec, sizes))
        package = Path(tmp) / spec.package.name
        package.mkdir()
        twin = dataclasses.replace(spec, script=script, package=package, native=None)
        return build_fmu(twin, dest, n_links, default_experiment, **options)
