"""Test helpers: drive one FMU directly with fmpy, keeping its log messages; read a viewer page's data."""
from __future__ import annotations

import contextlib
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest

from cosim.instance import FmuInstance

#: the two flavours of the FMUs: native C (what the archives carry) and pythonfmu (the Python
#: reference, in build/pythonfmu)
FLAVOURS = ("native", "pythonfmu")


def flavour_build(built: dict, flavour: str) -> dict:
    """The keys of ``built`` (plant, controller, guidance, ssp, ...) for one flavour."""
    if flavour == built["flavour"]:
        return built
    return {k[len("pythonfmu_"):]: v for k, v in built.items() if k.startswith("pythonfmu_")}


@contextlib.contextmanager
def fmu_instance(path, name="fmu", parameters=None):
    """An instantiated FMU after initialisation with ``parameters`` applied."""
    workdir = tempfile.mkdtemp(prefix="snake_test_")
    inst = FmuInstance(name, path, workdir)
    try:
        inst.fmu.setupExperiment(startTime=0.0)
        inst.fmu.enterInitializationMode()
        for key, value in (parameters or {}).items():
            inst.set_value(key, value)
        inst.fmu.exitInitializationMode()
        yield inst
    finally:
        inst.close()
        shutil.rmtree(workdir, ignore_errors=True)


def set_refused(inst, flavour, vr, value):
    """Set a value the FMU refuses. The native flavour answers the set with fmi2Error; the
    pythonfmu flavour logs the error and refuses its next doStep (fmi2Discard). Returns the
    pattern the next doStep's exception matches."""
    if flavour == "native":
        with pytest.raises(Exception, match="status 3"):
            inst.fmu.setReal([vr], [value])
        return "error"
    inst.fmu.setReal([vr], [value])
    return "discard"


def get(inst, *names):
    vrs = [inst.variables[n].valueReference for n in names]
    return np.array(inst.fmu.getReal(vrs))


def errors(inst):
    return [text for status, text in inst.messages if status >= 3]


def compiled_kernel(tmp_path_factory, kernel_module, spec_module):
    """The C kernel of ``kernel_module`` (the plant's or the controller's kernel.py) compiled
    into a fresh folder and loaded."""
    folder = tmp_path_factory.mktemp("kernel")
    spec_module.compile_kernel(folder)
    loaded, reason = kernel_module.load_kernel(folder)
    assert loaded is not None, reason
    return loaded


def page_data(page) -> dict:
    """The JSON data a viewer page (snake_system.viewer) carries in its data script."""
    import json
    import re
    text = Path(page).read_text(encoding="utf-8")
    found = re.search(r'<script type="application/json" id="(?:viewer|sweep)-data">(.*?)</script>', text, re.S)
    assert found, f"{page} holds no viewer data"
    return json.loads(found.group(1))
