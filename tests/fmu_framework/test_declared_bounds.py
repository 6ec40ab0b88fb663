"""A declared min or max is what the FMU accepts (FMI 2.0 has no exclusive bounds): a variable
whose min is exclusive (a mass > 0) declares the next double above it, which the FMU takes,
while the value below that (the exclusive bound itself) is refused, by the table's check and by
the master's check of the model description alike. Generated from every FMU's variable table."""
from __future__ import annotations

import math

import pytest
from fmpy import read_model_description

from cosim import values
from fmu_framework.table import FmuInputError
from ssp.wiring import SPECS

EXCLUSIVE = [(identifier, row) for identifier, spec in SPECS.items() for row in spec.table
             if row.min is not None and row.min_exclusive]


def test_the_matrix_holds_the_exclusive_bounds_of_the_tables():
    assert {"m", "l", "atol"} <= {row.name for _, row in EXCLUSIVE}


@pytest.mark.parametrize("identifier,row", EXCLUSIVE, ids=lambda x: getattr(x, "name", x))
def test_an_exclusive_min_is_declared_as_the_least_value_the_fmu_accepts(identifier, row):
    sizes = SPECS[identifier].sizes(6)
    declared = row.declared_min()
    assert declared == math.nextafter(row.min, math.inf)
    assert float(row.check(row.name, declared, sizes)) == declared
    with pytest.raises(FmuInputError):
        row.check(row.name, row.min, sizes)


@pytest.mark.parametrize("flavour", ["plant", "controller", "guidance"])
def test_the_built_descriptions_declare_what_the_fmus_accept(built, flavour):
    """The master checks a value against the description (cosim.values): it accepts the
    declared min of every exclusive bound and refuses the bound itself, as the FMU does."""
    md = read_model_description(str(built[flavour]))
    identifier = md.coSimulation.modelIdentifier
    exclusive = {row.name for i, row in EXCLUSIVE if i == identifier}
    checked = 0
    for v in md.modelVariables:
        if v.name.partition("[")[0] in exclusive:
            row = next(r for i, r in EXCLUSIVE if i == identifier and r.name == v.name.partition("[")[0])
            assert float(v.min) == row.declared_min()
            values.check_declared_bounds(v.name, v, float(v.min))
            with pytest.raises(ValueError, match="its declared min"):
                values.check_declared_bounds(v.name, v, row.min)
            checked += 1
    assert checked >= len(exclusive)
