"""The XML namespaces of SSP 1.0 files and the tools' annotations, their ``{uri}`` tag
prefixes, and a parameter value's SSV text: what a reader (or a sweep writing parameter sets)
needs without :mod:`ssp.package`'s archive writing and the declarations of :mod:`ssp.wiring`
it imports."""
from __future__ import annotations

from typing import Any

from fmu_framework.units import number

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
    "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd",
}
SSD, SSC, SSV, OSP, OMS = (f"{{{NS[k]}}}" for k in ("ssd", "ssc", "ssv", "osp", "oms"))


def value_text(vtype: str, value: Any) -> str:
    """A parameter value as SSV text for its type (Boolean true/false, Integer digits, Real the
    shortest exact form)."""
    if vtype == "Boolean":
        if isinstance(value, str):
            return value.strip().lower()
        return "true" if value else "false"
    if vtype == "Integer":
        x = float(value)
        if x != int(x):
            raise ValueError(f"value {value!r} is not an integer")
        return str(int(x))
    return number(value)
