"""Test helpers: drive one FMU directly with fmpy, keeping its log messages."""
from __future__ import annotations

import contextlib
import shutil
import tempfile

import numpy as np

from cosim.instance import FmuInstance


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
