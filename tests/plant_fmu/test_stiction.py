"""Stiction: the stick-slip laws, friction_law 3 (stick-slip) and 4
(viscous+stick-slip), Karnopp's model through the Delassus matrix
(plant_fmu/snake_plant/stiction.py, model.SnakeModel._hold, kernel.c hold).

* The holding forces, checked without the solver: the accelerations they give equal an
  independent Newton-Euler solution with the forces as loads at the link centres, and the slip
  accelerations (a finite difference of the link-frame velocities along the motion) meet
  Karnopp's conditions: v_dot = -v / stick_time where a component is held below its breakaway
  force, and a slip against the force where it is at it.
* A straight snake on a slope, through both flavours of the FMU, against the closed forms: it
  stays put below the static friction angle (the regularised Coulomb law creeps there, at the
  speed v_eps atanh(tan(sigma) / mu) its own closed form gives), breaks away at
  atan(mu_s), and slides with g (sin(sigma) - mu cos(sigma)), along its axis against mu_t,
  sideways against mu_n; per link (weak links held through the joints by strong ones) and per
  patch.
* Bad input: mu_s < mu, the distributed law with stiction, a stick band or time <= 0.
"""
from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from fmpy import simulate_fmu

from cosim.master import SimulationError, simulate
from plant_fmu.snake_plant.errors import ModelInputError
from plant_fmu.snake_plant.ground import FRICTION_LAW_TABLE, GroundSettings, Patch
from plant_fmu.snake_plant.model import SnakeModel, SnakeParameters
from tests.plant_fmu.test_model import newton_euler_accelerations

G = 9.81
N = 6
#: held to: the regularisation's creep (EPSILON times the force, below 1e-9 m/s) over 60 s and
#: the integrator's tolerance, far inside the 1 mm asked of it
STAY_PUT = 1e-3


# ----------------------------------------------------------------------------- the holding forces
def stick_model(rng, n=6, **settings):
    """A snake without viscous friction (so the Newton-Euler reference's loads are the ground
    forces alone), on a slope, with a stick band wide enough that random states hold some
    components and leave others slipping."""
    params = SnakeParameters(m=rng.uniform(0.5, 2, n), l=rng.uniform(0.3, 1.2, n),
                             c_t=np.zeros(n), c_n=np.zeros(n))
    ground = GroundSettings(**{"law": "stick-slip", "mu_t": 0.2, "mu_n": 0.5,
                               "mu_s_t": tuple(rng.uniform(0.3, 3.0, n)), "mu_s_n": 3.0,
                               "v_stick": 0.6, "stick_time": 0.3, "slope": 0.3,
                               "slope_direction": 0.7, **settings})
    return SnakeModel(params, ground=ground.law_class())


def link_velocities(model, q):
    """v_t + i v_n of every link centre in its own frame."""
    theta, theta_dot, _, w_dot = model.split(q)
    xd, yd = model.link_velocities(theta, theta_dot, w_dot)
    return np.exp(-1j * theta) * (xd + 1j * yd)


def holding_forces(model, q, u):
    """(the holding force of every component in the link frame, their breakaway forces, the
    slip velocities): the ground's total force minus the kinetic law's and gravity's."""
    theta, theta_dot, w, _ = model.split(q)
    e = np.exp(1j * theta)
    v = link_velocities(model, q)
    z = complex(w[0], w[1]) - model.N @ e
    kinetic, _ = model.ground.forces(e, v, theta_dot, z)
    total, _ = model.ground_forces(q, u)
    local = e.conj() * (total - kinetic)
    return (np.concatenate([local.real, local.imag]), model.ground.stick_limits(v, z),
            np.concatenate([v.real, v.imag]))


@pytest.mark.parametrize("n", [2, 6, 13])
def test_the_holding_forces_move_the_snake_as_newton_euler_says(n):
    """The accelerations with the holding forces equal an independent free-body solution
    (joints as unknown constraint forces) with every link's ground force as a load at its
    centre: the forces enter eq. (4) and (5) as forces do."""
    rng = np.random.default_rng(40 + n)
    for _ in range(5):
        model = stick_model(rng, n)
        q = model.initial_state(rng.uniform(-1, 1, n), rng.normal(0, 0.3, n), rng.normal(0, 1, 2),
                                rng.normal(0, 0.3, 2))
        u = rng.normal(0, 1, n - 1)
        theta, theta_dot, w, w_dot = model.split(q)
        f, tau = model.ground_forces(q, u)
        assert not np.any(tau)                         # the centre law: no torque about it
        x, y = model.link_positions(theta, w)
        loads = [(i, (x[i], y[i]), (f[i].real, f[i].imag)) for i in range(n)]
        alpha, a_com = newton_euler_accelerations(model, q, u, loads)
        theta_ddot, w_ddot = model.accelerations(theta, theta_dot, w_dot, u, w)
        np.testing.assert_allclose(theta_ddot, alpha, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(w_ddot, a_com, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("n", [2, 6, 13])
def test_the_holding_forces_meet_karnopps_conditions(n):
    """At random states: a component held below its breakaway force slips with
    v_dot = -v / stick_time, one held at it accelerates against its force (r = v_dot +
    v / stick_time opposite to the force's sign), a component outside the band feels the
    kinetic force only. v_dot is a central difference of the link-frame velocities along
    dq/dt (error ~1e-9 at eps = 1e-6); the regularisation leaves EPSILON times W times the
    force, below 1e-7."""
    rng = np.random.default_rng(7 + n)
    seen = {"inside": 0, "at the bound": 0}
    for _ in range(10):
        model = stick_model(rng, n)
        q = model.initial_state(rng.uniform(-1, 1, n), rng.normal(0, 0.3, n), rng.normal(0, 1, 2),
                                rng.normal(0, 0.3, 2))
        u = rng.normal(0, 3, n - 1)
        force, limit, slip = holding_forces(model, q, u)
        qd = model.rhs(q, u)
        eps = 1e-6
        v_plus, v_minus = link_velocities(model, q + eps * qd), link_velocities(model, q - eps * qd)
        slip_rate = np.concatenate([((v_plus - v_minus) / (2 * eps)).real,
                                    ((v_plus - v_minus) / (2 * eps)).imag])
        r = slip_rate + slip / model.ground.stick_time
        for k in range(2 * n):
            if limit[k] == 0.0:
                assert abs(force[k]) < 1e-12 * (1 + abs(force).max())
            elif abs(force[k]) < limit[k] * (1 - 1e-9):
                assert abs(r[k]) < 1e-6, (k, r[k])
                seen["inside"] += 1
            else:
                assert abs(force[k]) == pytest.approx(limit[k], rel=1e-9)
                assert r[k] * np.sign(force[k]) <= 1e-6, (k, r[k], force[k])
                seen["at the bound"] += 1
    assert min(seen.values()) >= 3, seen             # both kinds were exercised


def test_the_holding_forces_do_no_work_beyond_the_slip_they_stop():
    """The kinetic law (ground.forces less the slope's pull) dissipates, its power <= 0; the
    holding forces' power is bounded by the breakaway forces times the residual slips
    (|v| < v_stick) they bring to rest."""
    rng = np.random.default_rng(3)
    for _ in range(10):
        model = stick_model(rng, 6)
        q = model.initial_state(rng.uniform(-1, 1, 6), rng.normal(0, 0.3, 6), rng.normal(0, 1, 2),
                                rng.normal(0, 0.3, 2))
        force, limit, slip = holding_forces(model, q, rng.normal(0, 1, 5))
        theta, theta_dot, w, _ = model.split(q)
        e = np.exp(1j * theta)
        v = link_velocities(model, q)
        kinetic, _ = model.ground.forces(e, v, theta_dot, complex(w[0], w[1]) - model.N @ e)
        friction = kinetic - model.params.m * model.ground.gravity
        assert float(np.sum((friction.conj() * (e * v)).real)) <= 0.0
        assert abs(force @ slip) <= limit @ np.abs(slip) * (1 + 1e-12)


# ----------------------------------------------------------------------------- on a slope
def on_slope(fmu, slope_deg, direction=0.0, law=3, mu=(0.3, 0.3), mu_s=(0.5, 0.5), stop=60.0,
             **extra):
    """A straight snake (along x, at rest) on the slope, no torques: the plant alone."""
    values = {"friction_law": law, "slope": math.radians(slope_deg), "slope_direction": direction}
    for key, pair in (("mu", mu), ("mu_s", mu_s)):
        for axis, value in zip("tn", pair):
            for i in range(1, N + 1):
                values[f"{key}_{axis}[{i}]"] = value[i - 1] if isinstance(value, tuple) else value
    values.update(extra)
    return simulate_fmu(fmu, stop_time=stop, output_interval=0.05, start_values=values,
                        output=["w_x", "w_y", "w_x_dot", "w_y_dot"] + [f"theta[{i}]" for i in range(1, N + 1)])


def moved(r):
    return float(np.hypot(r["w_x"] - r["w_x"][0], r["w_y"] - r["w_y"][0]).max())


def acceleration(r, t0=1.0, t1=2.0):
    """The centre of mass's acceleration over [t0, t1] from its speed (constant once sliding)."""
    speed = np.hypot(r["w_x_dot"], r["w_y_dot"])
    i0, i1 = (int(np.argmin(np.abs(r["time"] - t))) for t in (t0, t1))
    return (speed[i1] - speed[i0]) / (r["time"][i1] - r["time"][i0])


@pytest.mark.parametrize("slope_deg", [10.0, 20.0])
def test_a_snake_below_its_friction_angle_stays_put_where_coulomb_creeps(flavoured, slope_deg):
    """mu = 0.3, mu_s = 0.5 (friction angles 16.7 and 26.6 deg): held, it moves less than
    1 mm in 60 s. The regularised Coulomb law on the same ground: at 10 deg it creeps at
    v_eps atanh(tan(sigma) / mu) (its closed form, 6.7 mm/s: 0.40 m in 60 s); at 20 deg,
    beyond the kinetic angle, it slides away."""
    _, fmus = flavoured
    assert moved(on_slope(fmus["plant"], slope_deg)) <= STAY_PUT
    coulomb = on_slope(fmus["plant"], slope_deg, law=1, stop=20.0)
    if slope_deg == 10.0:
        creep = 0.01 * math.atanh(math.tan(math.radians(slope_deg)) / 0.3)
        assert coulomb["w_x_dot"][-1] == pytest.approx(creep, rel=1e-3)
    else:
        assert moved(coulomb) > 10.0


@pytest.mark.parametrize("direction,mu,mu_s,slope_deg,against", [
    (0.0, (0.3, 0.3), (0.5, 0.5), 30.0, 0.3),                  # isotropic, along the axis
    (math.pi / 2, (0.3, 0.3), (0.5, 0.5), 30.0, 0.3),          # isotropic, sideways
    (0.0, (0.2, 0.4), (0.3, 0.5), 25.0, 0.2),                  # along the axis: mu_t
    (math.pi / 2, (0.2, 0.4), (0.3, 0.5), 30.0, 0.4),          # sideways: mu_n
])
def test_beyond_the_static_angle_it_slides_at_g_sin_minus_mu_cos(flavoured, direction, mu, mu_s,
                                                                 slope_deg, against):
    """Broken away, every link slips with the kinetic force mu m g cos(sigma) (the exact sign:
    no smoothing), so the centre of mass accelerates at g (sin(sigma) - mu cos(sigma)),
    downhill, the snake straight: to 1e-9 (the adaptive integrator's tolerance)."""
    _, fmus = flavoured
    r = on_slope(fmus["plant"], slope_deg, direction, mu=mu, mu_s=mu_s, stop=2.0)
    sigma = math.radians(slope_deg)
    assert acceleration(r) == pytest.approx(G * (math.sin(sigma) - against * math.cos(sigma)), rel=1e-9)
    heading = math.atan2(r["w_y_dot"][-1], r["w_x_dot"][-1])
    assert heading == pytest.approx(direction, abs=1e-9)
    assert max(np.abs(r[f"theta[{i}]"]).max() for i in range(1, N + 1)) < 1e-9


def test_held_across_its_axis_it_still_slides_along_it(flavoured):
    """mu_s_t = 0.3 < tan(25 deg) = 0.466 < mu_s_n = 0.5: along the slope's fall line the snake
    lying along it slides, the snake lying across it stays put."""
    _, fmus = flavoured
    kwargs = {"mu": (0.2, 0.4), "mu_s": (0.3, 0.5)}
    assert moved(on_slope(fmus["plant"], 25.0, math.pi / 2, **kwargs)) <= STAY_PUT
    assert moved(on_slope(fmus["plant"], 25.0, 0.0, stop=2.0, **kwargs)) > 1.0


@pytest.mark.parametrize("mu_s", [0.3, 0.6])
def test_it_breaks_away_at_the_static_friction_angle(flavoured, mu_s):
    """Half a degree below the breakaway angle the snake stays put; half a degree above it
    slides. The static law is per component, as the kinetic one (the box |f_t| <= mu_s_t m g,
    |f_n| <= mu_s_n m g): with the fall line at delta = 0.3 rad to the snake's axis the pull's
    component along it, m g sin(sigma) cos(delta), breaks away first, at
    tan(sigma) = mu_s / cos(delta)."""
    _, fmus = flavoured
    angle = math.degrees(math.atan(mu_s / math.cos(0.3)))
    kwargs = {"mu": (0.2, 0.2), "mu_s": (mu_s, mu_s)}
    assert moved(on_slope(fmus["plant"], angle - 0.5, 0.3, stop=20.0, **kwargs)) <= STAY_PUT
    assert moved(on_slope(fmus["plant"], angle + 0.5, 0.3, stop=2.0, **kwargs)) > 0.5


def test_strong_links_hold_weak_ones_through_the_joints(flavoured):
    """Per-link coefficients: the downhill half (links 4-6, towards +x) slips at
    mu = mu_s = 0.1 alone, the uphill half holds with mu_s = 0.7: together their breakaway
    force, (3 x 0.7 + 3 x 0.1) m g cos(20 deg) = 2.26 m g, exceeds the pull 6 m g sin(20 deg)
    = 2.05 m g, so the chain in tension stays put. With mu_s = 0.5 uphill (1.69 m g) it slides,
    straight, at g (sin(sigma) - cos(sigma) mean(mu)) = 1.051 m/s^2, mean(mu) = 0.25."""
    _, fmus = flavoured
    weak, strong = (0.1, 0.1, 0.1), (0.4, 0.4, 0.4)
    mu = strong + weak
    held = on_slope(fmus["plant"], 20.0, mu=(mu, mu), mu_s=((0.7,) * 3 + weak, (0.7,) * 3 + weak))
    assert moved(held) <= STAY_PUT
    sliding = on_slope(fmus["plant"], 20.0, mu=(mu, mu), mu_s=((0.5,) * 3 + weak, (0.5,) * 3 + weak),
                       stop=2.0)
    sigma = math.radians(20.0)
    assert acceleration(sliding) == pytest.approx(G * (math.sin(sigma) - 0.25 * math.cos(sigma)), rel=1e-9)
    assert max(np.abs(sliding[f"theta[{i}]"]).max() for i in range(1, N + 1)) < 1e-9


def test_a_patch_of_grippier_ground_holds_the_snake(flavoured):
    """Per patch: mu = mu_s = 0.3 on the open ground slides at 20 deg; a patch under the whole
    snake with patch_mu_s = 0.5 holds it there."""
    _, fmus = flavoured
    patch = {"patch_count": 1, "patch_x_min[1]": -50.0, "patch_x_max[1]": 50.0,
             "patch_y_min[1]": -50.0, "patch_y_max[1]": 50.0, "patch_mu_t[1]": 0.3,
             "patch_mu_n[1]": 0.3, "patch_mu_s_t[1]": 0.5, "patch_mu_s_n[1]": 0.5}
    kwargs = {"mu": (0.3, 0.3), "mu_s": (0.3, 0.3)}
    assert moved(on_slope(fmus["plant"], 20.0, **kwargs, **patch)) <= STAY_PUT
    assert moved(on_slope(fmus["plant"], 20.0, stop=2.0, **kwargs)) > 1.0


def test_the_viscous_part_adds_to_the_stick_slip_law(flavoured):
    """friction_law 4 (viscous+stick-slip): sliding on the slope the viscous force -c_t m v
    joins, so the speed tends to the terminal g (sin - mu cos) / c_t, as v(t) = v_inf (1 -
    exp(-c_t t)) (c_t = 0.5 1/s: the closed form of m v_dot = m a - c_t m v)."""
    _, fmus = flavoured
    values = {f"c_t[{i}]": 0.5 for i in range(1, N + 1)}
    r = on_slope(fmus["plant"], 30.0, law=4, stop=4.0, **values)
    sigma = math.radians(30.0)
    v_inf = G * (math.sin(sigma) - 0.3 * math.cos(sigma)) / 0.5
    t = r["time"]
    late = t > 1.0
    # held at mu_s while in the band, v_stick / a ~ 0.4 ms: that delay shifts v by < 1e-3
    np.testing.assert_allclose(r["w_x_dot"][late], v_inf * (1 - np.exp(-0.5 * t[late])), rtol=2e-3)


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("values,message", [
    ({"plant.friction_law": 3, "plant.mu_t[2]": 0.3, "plant.mu_s_t[2]": 0.2},
     "mu_s_t[2]=0.2 is invalid: the static coefficient must be >= the kinetic mu_t[2]=0.3"),
    ({"plant.friction_law": 4, "plant.mu_n[6]": 0.8},
     "mu_s_n[6]=0.6 is invalid: the static coefficient must be >= the kinetic mu_n[6]=0.8"),
    ({"plant.friction_law": 3, "plant.patch_count": 1, "plant.patch_mu_n[1]": 0.4,
      "plant.patch_mu_s_n[1]": 0.1},
     "patch_mu_s_n[1]=0.1 is invalid: the static coefficient must be >= the kinetic patch_mu_n[1]=0.4"),
    ({"plant.friction_law": 3, "plant.coulomb_points": 4},
     "coulomb_points=4 is invalid with friction law 'stick-slip': the stick-slip law acts at the link centres"),
    ({"plant.v_stick": 0.0}, "v_stick=0.0 is invalid: it must be > 0.0"),
    ({"plant.stick_time": -1.0}, "stick_time=-1.0 is invalid: it must be > 0.0"),
    ({"plant.stick_time": 0.0}, "stick_time=0.0 is invalid: it must be > 0.0"),
    # the first code past the friction-law table (ground.FRICTION_LAW_TABLE), refused by its bound
    ({"plant.friction_law": len(FRICTION_LAW_TABLE)},
     f"friction_law={float(len(FRICTION_LAW_TABLE))!r} is invalid: it must be <= {len(FRICTION_LAW_TABLE) - 1}"),
])
def test_bad_stiction_input_is_an_fmi_error_naming_it(flavoured, values, message):
    _, fmus = flavoured
    with pytest.raises((SimulationError, ValueError), match=message.replace("[", r"\[").replace("]", r"\]")):
        simulate(fmus["ssp"], "coulomb_gait", start_values=values, stop_time=0.1)


def test_bad_stiction_input_is_one_line_and_exit_2_in_the_cli(ssp_path):
    proc = subprocess.run([sys.executable, "-m", "ssp", "run", str(ssp_path), "--set", "coulomb_gait",
                           "--stop", "0.1", "-v", "plant.friction_law=3", "-v", "plant.mu_s_t[1]=0.05"],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "mu_s_t[1]=0.05 is invalid" in lines[0]


@pytest.mark.parametrize("settings,message", [
    ({"mu_t": 0.3, "mu_s_t": 0.2}, r"mu_s_t\[1\]=0.2 is invalid: the static coefficient must be >="),
    ({"patches": (Patch(0, 1, 0, 1, 0, 0, 0.2, 0.2, 0.1, 0.3),)}, r"patch_mu_s_t\[1\]=0.1 is invalid"),
    ({"coulomb_points": 2}, "coulomb_points=2 is invalid with friction law 'stick-slip'"),
    ({"v_stick": float("nan")}, "v_stick=nan is invalid: it must be finite and > 0"),
    ({"stick_time": 0.0}, "stick_time=0.0 is invalid: it must be finite and > 0"),
])
def test_the_model_refuses_bad_stiction_settings(settings, message):
    base = {"law": "stick-slip", "mu_t": 0.1, "mu_n": 0.5, "mu_s_t": 0.15, "mu_s_n": 0.6}
    with pytest.raises(ModelInputError, match=message):
        SnakeModel(SnakeParameters.uniform(4), ground=GroundSettings(**{**base, **settings}).law_class())


@pytest.mark.slow
def test_the_slope_rest_set_stays_put_where_the_regularised_law_creeps(ssp_path):
    """slope_rest through the system (the controller's gait amplitude 0: no torques), the
    default coefficients: tan(5 deg) = 0.087 below mu_t = 0.1 and mu_s_t = 0.15, so the snake
    is held (1 mm over 60 s); friction_law = 1 on the same ground creeps at its closed form
    v_eps atanh(tan(5 deg) / 0.1) = 13.5 mm/s."""
    held = simulate(ssp_path, "slope_rest", stop_time=60.0)
    assert float(np.abs(held["plant.w_x"] - held["plant.w_x"][0]).max()) <= STAY_PUT
    creep = simulate(ssp_path, "slope_rest", start_values={"plant.friction_law": 1}, stop_time=20.0)
    expected = 0.01 * math.atanh(math.tan(math.radians(5.0)) / 0.1)
    assert creep["plant.w_x_dot"][-1] == pytest.approx(expected, rel=1e-3)


def test_a_snake_sliding_sideways_stops_where_the_closed_form_says_and_stays(flavoured):
    """The case: a straight snake launched sideways at v0 = 0.5 m/s on dry ground
    (mu_n = 0.6). The kinetic force decelerates it at mu g until its slip enters the band
    (|v| < v_stick), (v0^2 - v_stick^2) / (2 mu g) later; held there, its residual slip decays
    as exp(-t / stick_time), v_stick stick_time further: 21.2 mm in all, to 1e-9 m. Then it
    stays put (the regularised law, the issue found, drifted there at 3 mm/s under RK4)."""
    _, fmus = flavoured
    values = {"w_y_dot_start": 0.5, "friction_law": 3}
    for i in range(1, N + 1):
        values.update({f"mu_n[{i}]": 0.6, f"mu_s_n[{i}]": 0.8})
    r = simulate_fmu(fmus["plant"], stop_time=10.0, output_interval=0.01, start_values=values,
                     output=["w_x", "w_y", "w_y_dot"])
    v0, mu, v_stick, tau = 0.5, 0.6, 1e-3, 0.01
    expected = (v0 ** 2 - v_stick ** 2) / (2 * mu * G) + v_stick * tau
    assert r["w_y"][-1] == pytest.approx(expected, abs=1e-9)
    settled = r["time"] >= 1.0
    assert np.ptp(r["w_y"][settled]) < 1e-9 and abs(r["w_x"][-1]) < 1e-12


@pytest.mark.parametrize("integrator", [0, 1])
def test_stiction_with_fixed_steps_is_warned_of(flavoured, integrator):
    """With RK4 (integrator = 0) the band's jump in force is resolved to first order in
    max_step only (stick_slip_gait, 20 s, against rtol 1e-11: 0.038 m at 10 ms, 5.2 mm at 1 ms,
    0.85 mm at 0.1 ms): both flavours say so once, at initialisation, as a warning; with the
    default dopri5 nothing is said."""
    _, fmus = flavoured
    logs = []
    simulate_fmu(fmus["plant"], stop_time=0.05, start_values={"friction_law": 3, "integrator": integrator},
                 debug_logging=True, logger=lambda *a: logs.append((a[2], a[-1].decode())))
    warned = [text for status, text in logs if "with integrator=0 (rk4)" in text]
    if integrator == 0:
        assert len(warned) == 1 and "friction_law=3 (stick-slip)" in warned[0]
        assert [status for status, text in logs if text == warned[0]] == [1]      # fmi2Warning
    else:
        assert not warned


@pytest.mark.slow
def test_a_stick_time_too_short_for_the_tolerances_is_an_error_naming_it(flavoured):
    """stick_time = 1e-300 s makes the held slips' decay infinitely stiff: the adaptive
    integrator gives up within its step limit and says which settings make the ground stiff."""
    _, fmus = flavoured
    with pytest.raises(SimulationError, match=r"stiff for these tolerances \(v_eps, contact_k, stick_time\)"):
        simulate(fmus["ssp"], "stick_slip_gait", start_values={"plant.stick_time": 1e-300}, stop_time=0.1)
