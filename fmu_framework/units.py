"""Units of every variable of the project (FMI 2.0 <BaseUnit> / SSP <ssc:BaseUnit> exponents),
and the one number format of every file the project writes."""

#: SI base-unit exponents of every unit the FMUs use.
UNITS = {
    "m": {"m": 1}, "rad": {"rad": 1}, "s": {"s": 1}, "kg": {"kg": 1},
    "N.m": {"kg": 1, "m": 2, "s": -2}, "W": {"kg": 1, "m": 2, "s": -3},
    "1/s": {"s": -1}, "m/s": {"m": 1, "s": -1}, "rad/s": {"rad": 1, "s": -1},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "N.m/(rad.s)": {"kg": 1, "m": 2, "s": -3, "rad": -1},
    "s-1.m-1": {"s": -1, "m": -1}, "rad.s-1/(m.s-1)": {"rad": 1, "m": -1},
    "N": {"kg": 1, "m": 1, "s": -2}, "N/m": {"kg": 1, "s": -2}, "s/m": {"s": 1, "m": -1},
    "m/s2": {"m": 1, "s": -2}, "rad/N": {"rad": 1, "kg": -1, "m": -1, "s": 2},
    "rad/s2": {"rad": 1, "s": -2}, "rad.s": {"rad": 1, "s": 1}, "1/m": {"m": -1}, "1/(m.rad)": {"m": -1, "rad": -1},
    "1": {},
}


def number(x: float) -> str:
    """A real as text: the shortest form that reads back as the same double (``repr``)."""
    return repr(float(x))


def base_unit_attributes(unit: str) -> dict:
    """The <BaseUnit> attributes of ``unit``, e.g. {"kg": "1", "m": "2", "s": "-2"}."""
    return {k: str(v) for k, v in UNITS[unit].items()}
