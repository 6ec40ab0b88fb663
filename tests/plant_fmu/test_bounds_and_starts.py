"""#31 classes 5, 6, 7 inside the FMUs, both flavours: every RK4 stability bound the plant
checks x a setting just inside and just past it; the adaptive budget refused at the first
doStep; a start inside a peg refused; a non-finite controller output an error naming it.

The bounds themselves are checked independently: RK4's stability function
R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24 has |R| = 1 at the real bound and on the imaginary one."""
from __future__ import annotations

import shutil
import tempfile

import pytest

from cosim.instance import FmuInstance
from plant_fmu.snake_plant.messages import say
from plant_fmu.snake_plant.model import MAX_ADAPTIVE_STEPS
from plant_fmu.snake_plant.stability import RK4_IMAG_BOUND, RK4_REAL_BOUND
from tests.helpers import errors, fmu_instance, get

G = 9.81
H = 0.01          # max_step of every case


def _rk4(z: complex) -> complex:
    return 1 + z + z ** 2 / 2 + z ** 3 / 6 + z ** 4 / 24


def test_the_bounds_are_rk4s_stability_limits():
    assert abs(_rk4(-RK4_REAL_BOUND)) == pytest.approx(1.0, abs=1e-12)
    assert abs(_rk4(-RK4_REAL_BOUND * (1 - 1e-6))) < 1 < abs(_rk4(-RK4_REAL_BOUND * (1 + 1e-6)))
    assert abs(_rk4(1j * RK4_IMAG_BOUND)) == pytest.approx(1.0, abs=1e-12)
    assert abs(_rk4(1j * RK4_IMAG_BOUND * (1 + 1e-6))) > 1


def _viscous(f):
    return {"c_n[2]": RK4_REAL_BOUND / H * f}, "viscous friction c_n[2]"


def _coulomb(f):
    # rate mu g cos(0) / v_eps with mu = mu_n = 0.5: v_eps for a rate of bound / H times f
    return {"friction_law": 1, "v_eps": 0.5 * G * H / (RK4_REAL_BOUND * f)}, "Coulomb law's rate"


def _patch(f):
    return {"patch_count": 1, "patch_x_min[1]": 50.0, "patch_x_max[1]": 60.0, "patch_y_min[1]": 0.0,
            "patch_y_max[1]": 1.0, "patch_c_n[1]": RK4_REAL_BOUND / H * f}, "viscous friction patch_c_n[1]"


def _contact(f):
    return {"peg_count": 1, "peg_x[1]": 100.0, "peg_y[1]": 100.0, "peg_r[1]": 0.2,
            "contact_k": (RK4_IMAG_BOUND / H * f) ** 2 * 1.0}, "peg contact's frequency"


def _snakeskin(f):
    return {"friction_law": 5, "mu_b[3]": 0.9, "v_eps": 0.9 * G * H / (RK4_REAL_BOUND * f)}, "(mu_b[3]=0.9"


BOUNDS = {"viscous": _viscous, "coulomb": _coulomb, "patch": _patch, "contact": _contact,
          "snakeskin": _snakeskin}


def _warnings(inst):
    return [text for status, text in inst.messages if status == 1]


@pytest.mark.parametrize("bound", BOUNDS)
def test_every_rk4_bound_warns_just_past_it_and_not_just_inside(flavoured, bound):
    _flavour, fmus = flavoured
    said = {}
    for factor in (1 - 1e-6, 1 + 1e-6):
        values, text = BOUNDS[bound](factor)
        with fmu_instance(fmus["plant"], "plant", {"integrator": 0, "max_step": H, **values}) as inst:
            said[factor] = [w for w in _warnings(inst) if "stability bound" in w]
    assert said[1 - 1e-6] == []
    assert len(said[1 + 1e-6]) == 1 and text in said[1 + 1e-6][0]
    assert "integrator=1 (dopri5)" in said[1 + 1e-6][0]


def test_both_flavours_say_the_same_words(built):
    from tests.helpers import flavour_build
    if built["flavour"] != "native":
        pytest.skip("one flavour only")
    texts = []
    for flavour in ("native", "pythonfmu"):
        values, _ = _coulomb(2.0)
        with fmu_instance(flavour_build(built, flavour)["plant"], "plant",
                          {"integrator": 0, "max_step": H, **values}) as inst:
            texts.append([w.removeprefix("[plant] ") for w in _warnings(inst) if "stability" in w])
    assert texts[0] == texts[1] and texts[0]


def test_dopri5_has_no_rk4_bound(flavoured):
    _flavour, fmus = flavoured
    values, _ = _coulomb(10.0)
    with fmu_instance(fmus["plant"], "plant", {"integrator": 1, "max_step": H, **values}) as inst:
        assert not [w for w in _warnings(inst) if "stability bound" in w]


def test_a_budget_the_adaptive_integrator_cannot_meet_is_refused_at_the_first_step(flavoured):
    _flavour, fmus = flavoured
    with fmu_instance(fmus["plant"], "plant", {"integrator": 1, "max_step": 1e-6}) as inst:
        h = 0.2
        with pytest.raises(Exception, match="status"):
            inst.fmu.doStep(0.0, h)
        want = say("adaptive_budget", h=h, max_step=1e-6, steps=h / 1e-6, limit=MAX_ADAPTIVE_STEPS,
                   needed=h / MAX_ADAPTIVE_STEPS)
        assert any(want in e for e in errors(inst)), errors(inst)
        assert get(inst, "steps_taken")[0] == 0.0, "nothing was integrated"


def _start(fmu, values):
    """(exitInitializationMode raised, error messages) for the plant with ``values``."""
    workdir = tempfile.mkdtemp(prefix="snake_test_")
    inst = FmuInstance("plant", fmu, workdir)
    try:
        inst.fmu.setupExperiment(startTime=0.0)
        inst.fmu.enterInitializationMode()
        for key, value in values.items():
            inst.set_value(key, value)
        try:
            inst.fmu.exitInitializationMode()
            refused = False
        except Exception:
            refused = True
        return refused, errors(inst)
    finally:
        inst.close()
        shutil.rmtree(workdir, ignore_errors=True)


@pytest.mark.parametrize("offset,inside", [(0.05, True), (0.199, True), (0.201, False), (1.0, False)])
def test_a_start_inside_a_peg_is_refused_naming_peg_link_and_depth(flavoured, offset, inside):
    """A peg of radius 0.1 (reach 0.1 + body_radius 0.1) at height ``offset`` above the centre of
    link 2 (x = -3 for 6 links of half length 1): inside where offset < 0.2, with depth 0.2 - offset."""
    _flavour, fmus = flavoured
    refused, said = _start(fmus["plant"], {"peg_count": 1, "peg_x[1]": -3.0, "peg_y[1]": offset,
                                           "peg_r[1]": 0.1})
    assert refused == inside
    if inside:
        text = next(e for e in said if "overlaps" in e)
        assert "peg 1 at (-3.0, " in text and "overlaps link 2 at the start" in text
        assert f"{0.2 - offset:.3g} m inside" in text


def test_a_lattice_peg_is_numbered_after_the_single_ones(flavoured):
    _flavour, fmus = flavoured
    refused, said = _start(fmus["plant"], {"peg_count": 1, "peg_x[1]": 50.0, "peg_y[1]": 50.0,
                                           "lattice_spacing": 100.0, "lattice_x_min": -3.0, "lattice_x_max": 0.0,
                                           "lattice_y_min": 0.0, "lattice_y_max": 0.0, "lattice_r": 0.1})
    assert refused and any("peg 2 at (-3.0, 0.0)" in e and "link 2" in e for e in said), said


def _raises(fn, *args) -> bool:
    try:
        fn(*args)
    except Exception:
        return True
    return False


def test_a_non_finite_controller_output_is_an_error_naming_it(flavoured):
    """u = Kp_phi (phi* - phi) with Kp_phi = 1e308, phi[1] = 1e10 overflows to -inf. The
    native FMU refuses at initialisation (its outputs are computed there); the pythonfmu one
    logs the error at the read and refuses the next step."""
    flavour, fmus = flavoured
    workdir = tempfile.mkdtemp(prefix="snake_test_")
    inst = FmuInstance("controller", fmus["controller"], workdir)
    try:
        inst.fmu.setupExperiment(startTime=0.0)
        inst.fmu.enterInitializationMode()
        inst.set_value("Kp_phi", 1e308)
        inst.set_value("phi[1]", 1e10)
        refused = _raises(inst.fmu.exitInitializationMode)
        assert refused == (flavour == "native")
        if not refused:
            inst.fmu.getReal([inst.variables["u[1]"].valueReference])
            assert _raises(inst.fmu.doStep, 0.0, 0.01)
        said = errors(inst)
        assert any("output u[1]=-inf is not finite" in e for e in said), said
    finally:
        inst.close()
        shutil.rmtree(workdir, ignore_errors=True)


@pytest.mark.parametrize("max_step", [0.005, 0.0056, 0.0058, 0.006, 0.01])
def test_the_coulomb_bound_is_where_rk4_stops_meaning_anything(max_step):
    """A straight snake sliding sideways at 0.5 m/s on Coulomb ground (mu_n = 0.5, v_eps = 0.01:
    rate mu g / v_eps = 490.5 1/s) stops after (v0^2 + v_eps^2 pi^2 / 6) / (2 mu g) = 0.02550 m
    (the smoothed law's closed form). Inside the bound (rate x max_step < 2.785) RK4 lands on it
    within 1e-4 and stays put; past it the snake creeps (measured 2.4e-5, 1e-4, 2.8e-3 m/s at
    2.85, 2.94, 4.9) and stops short (10 % at 4.9). The plant warns exactly past it."""
    import numpy as np

    from plant_fmu.snake_plant.stability import rk4_warnings
    from tests.plant_fmu.test_ground import coulomb_model
    model = coulomb_model()
    q = model.initial_state(w_dot=(0.0, 0.5))
    n, y = int(round(1.0 / max_step)), []
    for _ in range(n):
        q = model.step(q, np.zeros(5), max_step)
        y.append(q[13])
    t = max_step * np.arange(1, n + 1)
    late = t > 0.5
    creep = abs(y[-1] - y[int(np.argmax(late))]) / (t[-1] - t[late][0])
    closed = (0.5 ** 2 + 0.01 ** 2 * np.pi ** 2 / 6) / (2 * 0.5 * G)
    past = 0.5 * G / 0.01 * max_step > RK4_REAL_BOUND
    if past:
        assert creep > 1e-5
    else:
        assert abs(y[-1] - closed) < 1e-4 * closed and creep < 1e-6
    one = lambda x: np.array([float(x)])
    p = {"integrator": one(0), "max_step": one(max_step), "friction_law": one(1), "mu_t": np.full(6, 0.1),
         "mu_n": np.full(6, 0.5), "patch_count": one(0), "patch_mu_t": np.zeros(4), "patch_mu_n": np.zeros(4),
         "g": one(G), "v_eps": one(0.01), "slope": one(0.0), "peg_count": one(0), "lattice_spacing": one(0.0),
         "field_spacing": one(0.0),
         "m": np.ones(6)}
    assert bool(rk4_warnings(p)) == past
