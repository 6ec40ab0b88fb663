"""The SnakeController FMU alone: validates, simulates with fmpy, refuses bad input."""
from __future__ import annotations

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from tests.helpers import errors, fmu_instance, get, set_refused

PAPER = dict(alpha=np.pi / 6, beta=np.pi / 3, omega0=3.0, Kp=39.5789, Kd=9.1405)


def test_validates_and_declares_the_interface(built):
    assert validate_fmu(str(built["controller"])) == []
    md = fmpy.read_model_description(str(built["controller"]))
    by_name = {v.name: v for v in md.modelVariables}
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    assert inputs == ([f"phi[{i}]" for i in range(1, 6)] + [f"phi_dot[{i}]" for i in range(1, 6)]
                      + ["xi", "v", "xi_ref_in", "v_ref_in", "curvature_in"]
                      + [f"contact_force_{d}[{i}]" for d in "tn" for i in range(1, 7)])
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    assert outputs == ([f"u[{i}]" for i in range(1, 6)] + [f"phi_ref[{i}]" for i in range(1, 6)]
                       + ["omega", "gamma", "gamma_ff"])
    defaults = {"alpha": np.pi / 6, "beta": np.pi / 3, "omega0": 3.0, "gamma0": 0.0, "v_ref": 1.0,
                "xi_ref": np.pi / 4, "Kp_phi": 39.5789, "Ki_phi": 0.0, "Kd_phi": 9.1405,
                "Kp_v": 25.9837, "Ki_v": 0.0, "Kd_v": 10.1197, "Kp_xi": 0.79193, "Ki_xi": 0.0,
                "Kd_xi": 0.3998}
    for name, value in defaults.items():
        var = by_name[name]
        assert (var.causality, var.variability) == ("parameter", "tunable")
        assert float(var.start) == pytest.approx(value, rel=1e-15)
    assert by_name["outer_loop"].type == "Boolean" and by_name["outer_loop"].start in ("true", True)
    # direct feedthrough is declared: u depends on every input (and, with Model Exchange, on
    # the states: tests/fmu_framework/test_model_exchange.py)
    deps = {u.variable.name: {d.name for d in u.dependencies if d.causality == "input"} for u in md.outputs}
    assert deps["u[1]"] == set(inputs) and deps["omega"] == {"v", "v_ref_in"}
    assert deps["gamma"] == {"xi", "xi_ref_in", "curvature_in"} and deps["gamma_ff"] == {"curvature_in"}


def test_open_loop_torques_are_the_pd_of_the_serpenoid(built):
    """Inputs held at 0, outer loop off: u_i(t) = Kp phi*_i(t) + Kd phi_dot*_i(t) with
    phi*_i = alpha sin(omega0 t + (i-1) beta), eq. (14)."""
    r = fmpy.simulate_fmu(str(built["controller"]), stop_time=2.0, output_interval=0.01,
                          start_values={"outer_loop": False})
    t = r["time"]
    a, b, w = PAPER["alpha"], PAPER["beta"], PAPER["omega0"]
    for i in range(1, 6):
        phase = w * t + (i - 1) * b
        np.testing.assert_allclose(r[f"phi_ref[{i}]"], a * np.sin(phase), atol=1e-12)
        np.testing.assert_allclose(r[f"u[{i}]"], PAPER["Kp"] * a * np.sin(phase)
                                   + PAPER["Kd"] * a * w * np.cos(phase), atol=1e-10)
    np.testing.assert_allclose(r["omega"], 3.0)


def test_outputs_follow_the_inputs_at_the_same_instant(built):
    """Direct feedthrough: setting an input changes u before any step."""
    with fmu_instance(built["controller"], parameters={"outer_loop": False}) as inst:
        u0 = get(inst, "u[3]")[0]
        inst.fmu.setReal([inst.variables["phi[3]"].valueReference], [0.1])
        assert get(inst, "u[3]")[0] == pytest.approx(u0 - PAPER["Kp"] * 0.1, rel=1e-13)


@pytest.mark.parametrize("name,value", [("v", float("nan")), ("xi", float("inf")),
                                        ("phi[2]", float("nan")), ("Kp_v", float("nan")),
                                        ("T_f", -1.0)])
def test_bad_value_is_refused_naming_it(flavoured, name, value):
    flavour, fmus = flavoured
    with fmu_instance(fmus["controller"]) as inst:
        vr = inst.variables[name].valueReference
        step_refusal = set_refused(inst, flavour, vr, value)
        assert any(e.endswith(f"{name}={value!r} is invalid: it must be "
                              + ("finite" if np.isnan(value) or np.isinf(value) else ">= 0.0"))
                   for e in errors(inst)), errors(inst)
        with pytest.raises(Exception, match=step_refusal):
            inst.fmu.doStep(0.0, 0.01)
        assert np.all(np.isfinite(get(inst, "u[1]", "omega", "gamma")))


def test_set_points_come_from_the_inputs_only_when_asked(built):
    """reference_source = 0 (default): the parameters xi_ref, v_ref; 1: the inputs xi_ref_in,
    v_ref_in (a guidance). The speed loop's output omega = omega0 + Kp_v (v* - v) shows which."""
    def omega(parameters, v_ref_in):
        with fmu_instance(built["controller"], parameters=parameters) as inst:
            inst.fmu.setReal([inst.variables["v_ref_in"].valueReference], [v_ref_in])
            return get(inst, "omega")[0]
    base = {"v_ref": 1.0, "Kp_v": 2.0, "Kd_v": 0.0}
    assert omega(base, 5.0) == pytest.approx(3.0 + 2.0 * 1.0, rel=1e-15)
    assert omega({**base, "reference_source": 1}, 5.0) == pytest.approx(3.0 + 2.0 * 5.0, rel=1e-15)
