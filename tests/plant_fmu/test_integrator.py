"""The plant's adaptive integrator (#21, point 1): Dormand-Prince 5(4) under error control,
the default (``integrator = 1``); fixed-step RK4 (``integrator = 0``) stays, pinned by the
paper's three sets.

What is established: the C kernel's dopri5 is the numpy model's, step for step; with default
settings every shipped set and every ground ends within 1e-4 of the distance travelled of the
limit of the internal step -> 0 (a run at rtol = 1e-11), at the same communication step; a
snake stopped on Coulomb ground stays stopped (RK4 at the default max_step drifts, the bug
this fixes); the step proposal and the counters are part of the FMU state; a tolerance that
would need more than 100000 steps in one communication step is an error naming the cause.
"""
from __future__ import annotations

import math
import re
import tempfile

import numpy as np
import pytest

from cosim.instance import FmuInstance
from cosim.master import SimulationError, simulate
from cosim.system import as_system
from plant_fmu.snake_plant import kernel
from plant_fmu.snake_plant.ground import GroundSettings, Patch
from plant_fmu.snake_plant.model import ATOL, RTOL, SnakeModel, SnakeParameters
from tests.helpers import compiled_kernel

RNG = np.random.default_rng(2024)
TIGHT = {"plant.rtol": 1e-11, "plant.atol": 1e-13}


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    from plant_fmu import spec
    return compiled_kernel(tmp_path_factory, kernel, spec)


@pytest.mark.parametrize("ground", [GroundSettings(), GroundSettings(law="coulomb", mu_t=(0.1,), mu_n=(0.5,)),
                                    GroundSettings(law="viscous+coulomb", mu_t=(0.2,), mu_n=(0.4,), slope=0.1,
                                                   patches=(Patch(-1, 2, -3, 3, 1, 5, 0.3, 0.9),))])
def test_the_kernels_dopri5_is_the_numpy_models_step_for_step(lib, ground):
    from fmu_framework.table import layout
    from plant_fmu.snake_plant import variables
    model = SnakeModel(SnakeParameters.uniform(6), ground=ground.law_class())
    if type(model.ground).__name__ == "ViscousGround":
        model = SnakeModel(SnakeParameters.uniform(6))
    u = RNG.normal(0, 3, 5)
    out = layout(variables.TABLE, variables.sizes(6), "output")
    plant = kernel.CompiledPlant(lib, model, out, u)
    y = np.zeros(max(s.stop for s in out.values()))
    q_np = q_c = model.initial_state(theta=0.3 * np.sin(np.arange(6)), w_dot=(0.4, -0.1))
    c_np, c_c = [0.0, 0.0, 0.0], np.zeros(3)
    for _ in range(20):
        q_np, s_np = model.step_adaptive(q_np, u, 0.01, RTOL, ATOL, 0.01, c_np)
        q_c, s_c = plant.advance_adaptive(q_c.copy(), u, 0.01, RTOL, ATOL, 0.01, c_c, y)
        assert s_np == s_c == 1
        np.testing.assert_allclose(q_c, q_np, rtol=1e-12, atol=1e-12)
        assert list(c_c[1:]) == c_np[1:]                    # the same steps taken and rejected
    assert c_np[1] >= 20


def test_a_snake_stopped_on_coulomb_ground_stays_stopped_with_default_settings(flavoured):
    """The issue's case: sideways slide on Coulomb ground (mu_n = 0.6) with the plant's defaults.
    dopri5 stops it at the same place as a run at rtol = 1e-11 (1e-9 m) and it stays put; RK4 at
    the default max_step = 10 ms drifts by millimetres a second (the stiff smoothed sign, rate
    mu g / v_eps = 590 1/s, is beyond RK4's stability there)."""
    import fmpy
    _flavour, fmus = flavoured
    slide = {"friction_law": 1, "w_y_dot_start": 1.0, **{f"mu_n[{i}]": 0.6 for i in range(1, 7)}}

    def run(**extra):
        r = fmpy.simulate_fmu(str(fmus["plant"]), stop_time=5.0, output_interval=0.01,
                              start_values={**slide, **extra}, output=["w_y", "steps_taken"])
        at1 = np.searchsorted(r["time"], 1.0)
        return r["w_y"][at1], r["w_y"][-1]
    stopped, end = run()
    reference = run(rtol=1e-11, atol=1e-13)[1]
    assert abs(end - reference) <= 1e-9
    assert abs(end - stopped) / 4.0 <= 1e-9                  # m/s: no drift
    assert end == pytest.approx(1.0 / (2 * 0.6 * 9.81), rel=0.01)   # v0^2 / (2 mu g), smoothed
    rk4_stopped, rk4_end = run(integrator=0)
    assert abs(rk4_end - rk4_stopped) / 4.0 > 1e-3           # the fixed-step drift it replaces


def final(r):
    return np.array([r["plant.w_x"][-1], r["plant.w_y"][-1]])


def travelled(r):
    return float(np.sum(np.hypot(np.diff(r["plant.w_x"]), np.diff(r["plant.w_y"]))))


@pytest.mark.slow
@pytest.mark.parametrize("archive", ["ssp", "path_following_ssp"])
def test_every_shipped_set_is_within_1e_4_of_the_limit_with_default_settings(built, archive):
    """At the same communication step, default tolerances against rtol = 1e-11: the final
    centre of mass within 1e-4 of the distance travelled (1e-5 m where the snake barely moves).
    The paper's sets pin RK4 and are checked with dopri5 here (integrator = 1)."""
    ssp = built[archive]
    for pset in as_system(ssp).parameter_set_names:
        start = {"plant.integrator": 1}
        a = simulate(ssp, pset, start_values=start, stop_time=10.0)
        b = simulate(ssp, pset, start_values={**start, **TIGHT}, stop_time=10.0)
        bound = max(1e-4 * travelled(b), 1e-5)
        assert np.linalg.norm(final(a) - final(b)) <= bound, (pset, final(a) - final(b), bound)


@pytest.mark.slow
@pytest.mark.parametrize("values", [
    {"plant.max_step": 0.01},                                   # Coulomb at the default max_step
    {"plant.friction_law": 2, "plant.max_step": 0.01},          # viscous + Coulomb
    *({"plant.v_eps": v, "plant.max_step": 0.01} for v in (1e-4, 1e-3, 1e-2, 1e-1)),
])
def test_coulomb_ground_over_its_stiffness_range_meets_the_target(ssp_path, values):
    """coulomb_gait (the paper's gait on Coulomb ground) over v_eps 1e-4 .. 1e-1 at max_step 10
    ms: default tolerances within 1e-4 of the distance travelled of the rtol = 1e-11 limit."""
    a = simulate(ssp_path, "coulomb_gait", start_values=values, stop_time=4.0)
    b = simulate(ssp_path, "coulomb_gait", start_values={**values, **TIGHT}, stop_time=4.0)
    assert np.linalg.norm(final(a) - final(b)) <= max(1e-4 * travelled(b), 1e-5)


@pytest.mark.slow
@pytest.mark.parametrize("contact_k", [1e2, 1e4, 1e6])
def test_pegs_over_their_stiffness_range_meet_the_target(ssp_path, contact_k):
    values = {"plant.contact_k": contact_k, "plant.max_step": 0.01}
    a = simulate(ssp_path, "peg_field", start_values=values, stop_time=4.0)
    b = simulate(ssp_path, "peg_field", start_values={**values, **TIGHT}, stop_time=4.0)
    assert np.linalg.norm(final(a) - final(b)) <= max(1e-4 * travelled(b), 1e-5)


def test_the_step_proposal_and_counters_are_part_of_the_fmu_state(flavoured):
    """Saved at t = 0.5 s, run to 1 s, restored, run again: the same state, bit for bit, with
    the same steps taken (the proposal carried over); both flavours."""
    _flavour, fmus = flavoured
    inst = FmuInstance("plant", fmus["plant"], tempfile.mkdtemp())
    vr = {n: v.valueReference for n, v in inst.variables.items()}
    try:
        f = inst.fmu
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        f.setInteger([vr["friction_law"]], [2])
        f.exitInitializationMode()
        f.setReal([vr[f"u[{i}]"] for i in range(1, 6)], list(RNG.normal(0, 5, 5)))
        for k in range(50):
            f.doStep(k * 0.01, 0.01)
        saved = f.getFMUstate()
        watch = [vr[n] for n in ("w_x", "w_y", "theta[3]", "steps_taken", "steps_rejected")]

        def onward():
            for k in range(50, 100):
                f.doStep(k * 0.01, 0.01)
            return f.getReal(watch)
        first = onward()
        f.setFMUstate(saved)
        assert onward() == first
        assert first[3] > 50                                     # it did adapt
    finally:
        inst.close()


def test_a_tolerance_too_tight_for_the_ground_is_an_error_naming_the_cause(ssp_path):
    """v_eps = 1e-8 makes the smoothed sign's rate mu g / v_eps = 5e8 1/s: dopri5's stability
    alone needs ~1e6 steps per 10 ms. The plant stops with the reason, no endless loop."""
    with pytest.raises(SimulationError, match=r"the adaptive integrator \(dopri5\) took its 100000 steps "
                                              r"\((\d+) accepted, (\d+) rejected\).*rtol=1e-12.*stiff"):
        simulate(ssp_path, "coulomb_gait", start_values={"plant.rtol": 1e-12, "plant.atol": 1e-16,
                                                          "plant.v_eps": 1e-8}, stop_time=0.5)


@pytest.mark.parametrize("name,value,said", [
    ("rtol", 0.0, "rtol=0.0 is invalid: it must be >= 2.220446049250313e-14"),
    ("rtol", 1e-15, "rtol=1e-15 is invalid: it must be >= 2.220446049250313e-14"),
    ("atol", -1.0, "atol=-1.0 is invalid: it must be > 0.0"),
    ("rtol", math.nan, "rtol=nan is invalid: it must be finite"),
    ("integrator", 2, "integrator=2.0 is invalid: it must be <= 1")])
def test_bad_integrator_settings_are_refused_naming_them(ssp_path, name, value, said):
    """The master refuses what the model description's bounds exclude (atol < 0, integrator
    2), the FMU what it excludes itself (rtol = 0: the tolerances must be > 0; NaN)."""
    with pytest.raises((SimulationError, ValueError), match=re.escape(said)):
        simulate(ssp_path, "closed_loop", start_values={f"plant.{name}": value}, stop_time=0.1)
