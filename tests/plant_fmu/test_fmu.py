"""The SnakePlant FMU alone: builds, validates, simulates with fmpy, refuses bad input."""
from __future__ import annotations

import math
import re
import subprocess
import sys
import tempfile

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from cosim.master import SimulationError
from fmu_framework.build import build_fmu
from plant_fmu.snake_plant import ModelInputError
from plant_fmu.spec import SPEC
from ssp.wiring import DEFAULT_EXPERIMENT
from tests.helpers import errors, fmu_instance, get, set_refused


def test_validates_and_declares_the_interface(built):
    assert validate_fmu(str(built["plant"])) == []
    md = fmpy.read_model_description(str(built["plant"]))
    by_name = {v.name: v for v in md.modelVariables}
    assert [v.name for v in md.modelVariables if v.causality == "input"] == [f"u[{i}]" for i in range(1, 6)]
    for name in ["xi", "v", "w_x", "w_y", "w_x_dot", "w_y_dot", "power"] + \
            [f"{k}[{i}]" for k in ("theta", "theta_dot", "x", "y") for i in range(1, 7)] + \
            [f"{k}[{i}]" for k in ("phi", "phi_dot") for i in range(1, 6)]:
        assert by_name[name].causality == "output", name
    for k, default, unit in (("m", 1.0, "kg"), ("l", 1.0, "m"), ("c_t", 0.1, "1/s"), ("c_n", 10.0, "1/s")):
        for i in range(1, 7):
            var = by_name[f"{k}[{i}]"]
            assert (var.causality, float(var.start), var.unit) == ("parameter", default, unit)
    assert by_name["u[1]"].unit == "N.m" and by_name["power"].unit == "W"
    assert md.coSimulation.modelIdentifier == "SnakePlant"


def test_sliding_straight_snake_decays_exponentially(built):
    """RK4 (integrator = 0). Straight snake along x, CoM velocity (v_t, v_n), u = 0: the links do not rotate and each
    velocity component decays with its own coefficient, v_t e^{-c_t t} and v_n e^{-c_n t}
    (an independent closed-form solution). One RK4 step multiplies y' = -c y by
    R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24, z = -c h: the FMU must give R(z)^k to round-off,
    which is within k |R(z) e^{-z} - 1| (1.8e-5 for c_n = 10 at t = 2 s) of the exact decay."""
    r = fmpy.simulate_fmu(str(built["plant"]), stop_time=2.0, output_interval=0.01,
                          start_values={"w_x_dot_start": 0.8, "w_y_dot_start": 0.3, "integrator": 0})
    t = r["time"]
    k = np.round(t / 0.01)
    for key, v0, c in (("w_x_dot", 0.8, 0.1), ("w_y_dot", 0.3, 10.0)):
        z = -c * 0.01
        R = 1 + z + z ** 2 / 2 + z ** 3 / 6 + z ** 4 / 24
        np.testing.assert_allclose(r[key], v0 * R ** k, rtol=1e-12, atol=1e-15)
        per_step = abs(R * np.exp(-z) - 1)
        bound = 1.01 * k * per_step + 1e-14 * (k + 1)       # RK4 error per step, + round-off
        assert np.all(np.abs(r[key] / (v0 * np.exp(-c * t)) - 1) <= bound)
    np.testing.assert_allclose(r["w_x"], 0.8 / 0.1 * (1 - np.exp(-0.1 * t)), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(r["theta[3]"], 0.0, atol=1e-12)
    np.testing.assert_allclose(r["power"], 0.0, atol=0)


def test_frictionless_pose_outputs_are_consistent(built):
    """c = 0, spinning initial motion: CoM in uniform motion; x, y are the link centres (joint
    ends coincide), phi = D theta, xi = mean theta, v = w_dot . (cos xi, sin xi)."""
    start = {f"c_{k}[{i}]": 0.0 for k in "tn" for i in range(1, 7)}
    start.update({f"theta_dot_start[{i}]": 0.3 * (-1) ** i for i in range(1, 7)})
    start.update({"w_x_dot_start": 0.2, "w_y_start": 1.5})
    r = fmpy.simulate_fmu(str(built["plant"]), stop_time=3.0, output_interval=0.01, start_values=start)
    np.testing.assert_allclose(r["w_x"], 0.2 * r["time"], atol=1e-12)
    np.testing.assert_allclose(r["w_y"], 1.5, atol=1e-12)
    theta = np.array([r[f"theta[{i}]"] for i in range(1, 7)])
    x = np.array([r[f"x[{i}]"] for i in range(1, 7)])
    y = np.array([r[f"y[{i}]"] for i in range(1, 7)])
    np.testing.assert_allclose(x[:-1] + np.cos(theta[:-1]), x[1:] - np.cos(theta[1:]), atol=1e-12)
    np.testing.assert_allclose(y[:-1] + np.sin(theta[:-1]), y[1:] - np.sin(theta[1:]), atol=1e-12)
    np.testing.assert_allclose(x.mean(axis=0), r["w_x"], atol=1e-12)
    for i in range(1, 6):
        np.testing.assert_allclose(r[f"phi[{i}]"], theta[i - 1] - theta[i], atol=1e-14)
    np.testing.assert_allclose(r["xi"], theta.mean(axis=0), atol=1e-14)
    xi = r["xi"]
    np.testing.assert_allclose(r["v"], r["w_x_dot"] * np.cos(xi) + r["w_y_dot"] * np.sin(xi), atol=1e-14)
    assert np.ptp(r["phi[2]"]) > 0.1      # the body really moved


def test_power_is_u_dot_phi_dot(built):
    with fmu_instance(built["plant"]) as inst:
        inst.fmu.setReal([inst.variables[f"u[{i}]"].valueReference for i in range(1, 6)],
                         [1.0, -2.0, 0.5, 0.0, 3.0])
        inst.fmu.doStep(0.0, 0.05)
        phi_dot = get(inst, *[f"phi_dot[{i}]" for i in range(1, 6)])
        assert get(inst, "power")[0] == pytest.approx(np.dot([1.0, -2.0, 0.5, 0.0, 3.0], phi_dot), rel=1e-14)


@pytest.mark.slow
@pytest.mark.parametrize("n", [2, 12])
def test_number_of_links_is_a_build_option(tmp_path, n):
    path = build_fmu(SPEC, tmp_path / "SnakePlant.fmu", n, DEFAULT_EXPERIMENT)
    assert validate_fmu(str(path)) == []
    md = fmpy.read_model_description(str(path))
    names = [v.name for v in md.modelVariables]
    assert sum(nm.startswith("u[") for nm in names) == n - 1
    assert f"theta[{n}]" in names and f"theta[{n + 1}]" not in names
    r = fmpy.simulate_fmu(str(path), stop_time=0.5, output_interval=0.01,
                          start_values={"u[1]": 1.0})
    assert r["phi[1]"][-1] > 0.01      # torque +u_1 on link 1, -u_1 on link 2 opens joint 1


@pytest.mark.parametrize("n", [1, 65])
def test_link_count_outside_range_is_refused_at_build(tmp_path, n):
    with pytest.raises(ModelInputError, match=f"n_links={n}"):
        build_fmu(SPEC, tmp_path / "x.fmu", n, DEFAULT_EXPERIMENT)
    proc = subprocess.run([sys.executable, "-m", "ssp", "build", "--n-links", str(n),
                           "--out-dir", str(tmp_path)], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        f"error: n_links={n} is invalid: the number of links must be an integer in [2, 64]"]
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("name,value,message", [
    ("m[1]", 0.0, "m[1]=0.0 is invalid: it must be > 0.0"),
    ("m[4]", -2.0, "m[4]=-2.0 is invalid: it must be > 0.0"),
    ("l[2]", 0.0, "l[2]=0.0 is invalid: it must be > 0.0"),
    ("l[6]", float("nan"), "l[6]=nan is invalid: it must be finite"),
    ("c_t[3]", -0.1, "c_t[3]=-0.1 is invalid: it must be >= 0.0"),
    ("c_n[5]", -1.0, "c_n[5]=-1.0 is invalid: it must be >= 0.0"),
])
def test_bad_parameter_is_an_fmi_error_naming_it(built, name, value, message):
    """The setter logs fmi2Error naming variable and value (pythonfmu cannot return it as the
    call's status: see fmu_framework/runtime.py); the master turns it into SimulationError."""
    with pytest.raises(SimulationError, match=re.escape(message)):
        with fmu_instance(built["plant"], parameters={name: value}):
            pass


def test_nan_input_is_refused_and_the_state_kept(flavoured):
    flavour, fmus = flavoured
    with fmu_instance(fmus["plant"]) as inst:
        vr = inst.variables["u[2]"].valueReference
        step_refusal = set_refused(inst, flavour, vr, float("nan"))
        assert any("u[2]=nan is invalid: it must be finite" in e for e in errors(inst))
        with pytest.raises(Exception, match=step_refusal):
            inst.fmu.doStep(0.0, 0.01)
        assert np.all(np.isfinite(get(inst, *[n for n, v in inst.variables.items() if v.type == "Real"])))
        inst.fmu.setReal([vr], [1.0])          # a valid value clears the refusal
        inst.fmu.doStep(0.0, 0.01)
        assert get(inst, "phi[2]")[0] > 0


@pytest.mark.parametrize("slope", [math.pi / 2, -1.6])
def test_a_slope_of_90_degrees_or_more_is_refused_at_initialisation_by_both_flavours(flavoured, slope):
    """Both flavours, the same words: fmi2ExitInitializationMode fails naming slope and value."""
    _flavour, fmus = flavoured
    from cosim.instance import FmuInstance
    inst = FmuInstance("plant", fmus["plant"], tempfile.mkdtemp())
    try:
        inst.fmu.setupExperiment(startTime=0.0)
        inst.fmu.enterInitializationMode()
        inst.fmu.setReal([inst.variables["slope"].valueReference], [slope])
        with pytest.raises(Exception, match="status 3"):
            inst.fmu.exitInitializationMode()
        assert any(f"slope={slope!r} is invalid: it must lie within (-pi/2, pi/2) rad" in text
                   for _, text in inst.messages), inst.messages
    finally:
        inst.close()
