"""The container FMU at the root of system.ssp, and complete model descriptions."""
from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.ssp.ssd import read_ssd
from fmpy.validation import validate_fmu

from cosim.master import simulate

FMPY = str(Path(sys.executable).with_name("fmpy"))
EXPOSED = (["v_ref", "xi_ref", "alpha", "beta", "omega0", "gamma0", "outer_loop",
            "Kp_phi", "Ki_phi", "Kd_phi", "Kp_v", "Ki_v", "Kd_v", "Kp_xi", "Ki_xi", "Kd_xi",
            "v", "xi", "omega", "gamma", "w_x", "w_y", "power"]
           + [f"{k}[{i}]" for k in ("m", "l", "c_t", "c_n", "x", "y") for i in range(1, 7)]
           + [f"{k}[{i}]" for k in ("phi", "u") for i in range(1, 6)])


@pytest.mark.parametrize("which", ["plant", "controller", "container", "ssp"])
def test_model_descriptions_are_complete_and_valid(built, which):
    path = str(built[which])
    assert validate_fmu(path) == []
    md = fmpy.read_model_description(path)
    units = {u.name for u in md.unitDefinitions}
    for v in md.modelVariables:
        assert v.description, v.name
        if v.type == "Real" and not v.name.startswith("event_indicator["):   # mixes m and m/s
            assert v.unit in units, v.name
    assert md.defaultExperiment is not None and float(md.defaultExperiment.stopTime) == 20.0
    assert md.version and "snake-cosim" in md.generationTool
    for v in md.modelVariables:
        base = v.name.split("[")[0]
        if base in ("m", "l"):       # > 0: FMI 2.0's closed bound is the least double above 0
            assert float(v.min) == 5e-324
        if base in ("c_t", "c_n"):
            assert float(v.min) == 0.0


def test_container_exposes_the_scenario(built):
    md = fmpy.read_model_description(str(built["container"]))
    names = {v.name: v for v in md.modelVariables}
    for name in EXPOSED:
        assert name in names, name
    assert names["v_ref"].causality == "parameter" and names["v"].causality == "output"
    assert float(names["xi_ref"].start) == pytest.approx(np.pi / 4, rel=1e-15)
    assert float(md.defaultExperiment.stepSize) == 0.01


def test_ssp_root_carries_the_container_and_stays_a_valid_ssp(built):
    read_ssd(str(built["ssp"]))
    with zipfile.ZipFile(built["ssp"]) as z:
        names = set(z.namelist())
    assert {"SystemStructure.ssd", "modelDescription.xml", "binaries/linux64/container_fmu.so",
            "resources/container.json"} <= names


def test_fmpy_simulate_with_a_start_value(built, tmp_path):
    """``fmpy simulate build/system.ssp --start-values v_ref 0.5 --output-file out.csv``."""
    out = tmp_path / "out.csv"
    proc = subprocess.run([FMPY, "simulate", str(built["ssp"]), "--start-values", "v_ref", "0.5",
                           "--output-file", str(out)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    r = fmpy.util.read_csv(str(out))
    assert r["time"][-1] == 20.0
    ours = simulate(built["ssp"], "closed_loop", start_values={"controller.v_ref": 0.5})
    step = int(round((r["time"][1] - r["time"][0]) / 0.01))
    np.testing.assert_allclose(r["v"], ours["plant.v"][::step], rtol=1e-9, atol=1e-12)
    late = r["time"] >= 15.0
    assert r["v"][late].mean() < 0.7          # slower than with v* = 1 (pure PD: ~20 % above v*)


@pytest.mark.slow
@pytest.mark.parametrize("fmu", ["plant", "controller", "guidance", "container", "path_following_container"])
def test_a_second_checker_finds_every_fmu_compliant(built, fmu):
    """fmu-manipulation-toolbox's ``fmutool -check``, besides fmpy's validation."""
    import shutil
    import subprocess
    import sys
    from pathlib import Path
    exe = Path(sys.executable).with_name("fmutool")
    if not exe.exists() and shutil.which("fmutool") is None:
        pytest.skip("fmu-manipulation-toolbox is not installed")
    proc = subprocess.run([str(exe if exe.exists() else "fmutool"), "-input", str(built[fmu]), "-check"],
                          capture_output=True, text=True, timeout=120)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    assert "This FMU seems to be compliant with FMI-2.0." in out
    assert "No semantic error against the FMI-2 standard." in out
