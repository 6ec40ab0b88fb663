"""#31 class 4: the inert-parameter tables (FmuSpec.inert, one per FMU, next to its variable
table) claim only what is true, and run and sweep refuse a value given to an inert parameter.

Generated: every rule of every FMU x every shipped set of both archives where the rule holds.
The rule's parameters are set to a value other than the one the run uses (every index of a
per-link row, the indices above the count of a ``beyond`` rule) and the run's outputs must be
bit for bit those without them. Then the same values through ``run`` and ``sweep`` are
refused, naming the parameter and the reason."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from cosim.master import simulate
from cosim.system import as_system
from cosim.values import as_number as _number
from fmu_framework.table import inert_reason
from ssp.wiring import SPECS
from studies.parameters import check_effective
from studies.run import run_scenario
from studies.sweep import run_sweep

#: runs of whole archives and sweeps: the slow tier (make test; not make test-fast)
pytestmark = pytest.mark.slow

STOP = 0.3      # 30 communication steps: every output moves (gait, loops, ground forces)


def _other(info) -> object:
    """A valid value of the variable other than its start."""
    start = _number(info.start)
    if info.type == "Boolean":
        return "false" if start == 1.0 else "true"
    if info.type == "Integer":
        up = start + 1
        return int(up if info.max is None or up <= info.max else start - 1)
    x = start * 1.37 + 0.29
    if info.max is not None and x > info.max:
        x = 0.5 * (start + info.max)
    return x


def _cases(system):
    """(set, component, rule index, {component.variable: value}) for every rule that holds."""
    for set_name in system.parameter_set_names:
        base = system.set_values(set_name)
        for comp, info in system.components.items():
            spec = SPECS.get(Path(info.source).stem)
            if spec is None:
                continue
            variables = system.variables[comp]
            own = {k.split(".", 1)[1]: v for k, v in base.items() if k.startswith(f"{comp}.")}

            def value(name, default, own=own, variables=variables):
                got = own.get(name, variables[name].start if name in variables else default)
                return float(_number(got))
            for k, rule in enumerate(spec.inert):
                names = [n for n in variables if n.split("[")[0] in rule.parameters
                         and inert_reason([rule], value, n) is not None]
                if names:
                    values = {f"{comp}.{n}": _other(variables[n]) for n in names}
                    yield set_name, comp, k, values


@pytest.fixture(scope="module")
def archives(built):
    return {"system": as_system(built["ssp"]), "path_following": as_system(built["path_following_ssp"]),
            "obstacle_aided": as_system(built["obstacle_aided_ssp"])}


def test_every_inert_rule_is_true_on_every_shipped_set_where_it_holds(archives):
    """Setting the parameters a rule declares inert changes no output, bit for bit."""
    checked = set()
    for system in archives.values():
        runs = {}
        for set_name, comp, k, values in _cases(system):
            if set_name not in runs:
                runs[set_name] = simulate(system, set_name, stop_time=STOP)
            changed = simulate(system, set_name, start_values=values, stop_time=STOP)
            base = runs[set_name]
            for name in base.dtype.names:
                assert np.array_equal(base[name], changed[name], equal_nan=True), (
                    f"{system.path.name} {set_name}: {sorted(values)} changed {name}: the table "
                    f"declares rule {k} of {comp} inert")
            checked.add((comp, k))
    declared = {(c, k) for c, s in (("plant", SPECS["SnakePlant"]), ("controller", SPECS["SnakeController"]),
                                    ("guidance", SPECS["SnakeGuidance"])) for k in range(len(s.inert))}
    # every rule is exercised by some shipped set (a rule no set can reach would go unchecked)
    assert declared <= checked, f"rules no shipped set exercises: {sorted(declared - checked)}"


def test_run_and_sweep_refuse_a_value_given_to_an_inert_parameter(archives, tmp_path):
    """One value per rule and set: run refuses it before the run, naming it and the reason;
    a sweep over it is refused before any variant runs."""
    refused = 0
    for system in archives.values():
        seen = set()
        for set_name, comp, k, values in _cases(system):
            if (comp, k) in seen:
                continue
            seen.add((comp, k))
            name, value = next(iter(values.items()))
            with pytest.raises(ValueError, match=re.escape(name) + "=.* would have no effect: "):
                run_scenario(system.path, set_name, {name: value}, stop=STOP)
            out = tmp_path / f"sweep_{refused}"
            with pytest.raises(ValueError, match="would have no effect"):
                run_sweep(system.path, [{name: value}, {}], out, base_set=set_name, workers=1,
                          progress=False)
            assert not (out / "variants").exists() or not any((out / "variants").iterdir())
            refused += 1
    assert refused >= 20


def test_a_sets_own_values_are_never_refused(archives):
    """Every shipped set runs as it is, though its .ssv binds every parameter, inert ones too
    (coulomb_gait binds c_t, which its friction law does not read): only the user's values
    are checked."""
    carried = 0
    for system in archives.values():
        for set_name in system.parameter_set_names:
            check_effective(system, set_name, {})
            carried += sum(1 for _ in _cases(system) if _[0] == set_name)
            run_scenario(system.path, set_name, {}, stop=0.02)
    assert carried > 0


def test_the_numbers_a_rule_reads_come_from_the_run(archives):
    """The same value is inert or not by the settings around it: mu_t under the viscous law and
    under the Coulomb law (``-v`` of both at once)."""
    system = archives["system"]
    with pytest.raises(ValueError, match="friction_law = 0 .viscous. does not read mu_t"):
        check_effective(system, "closed_loop", {"plant.mu_t[1]": 0.3})
    check_effective(system, "closed_loop", {"plant.mu_t[1]": 0.3, "plant.friction_law": 1})
