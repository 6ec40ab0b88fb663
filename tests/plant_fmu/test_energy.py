"""Energy and Newton-Euler checks for every ground law (#21, point 5): viscous (the paper's),
Coulomb, viscous + Coulomb, patches, pegs and the sloped plane.

* At any state the power balance is exact: dT/dt (from the accelerations of eq. 4-5) equals the
  motors' power u . phi_dot plus the ground's, sum Re(conj(f_i) z_dot_i) + tau_i theta_dot_i.
* The ground dissipates: its power minus gravity's (on a slope) minus the pegs' conservative
  part (-dV/dt, V = sum k delta^2 / 2) is <= 0 at every state.
* Over a run: the motors' work + gravity's work - the dissipated energy = delta T + delta V,
  with the powers integrated by Simpson's rule along the RK4 trajectory (both O(h^4): at
  h = 1 ms the balance closes to 1e-7 of the work moved, and the error falls ~16x per halving).
* Newton-Euler: the accelerations equal an independent free-body solution with each link's
  ground force written out from its formula (tests/plant_fmu/test_model.newton_euler_accelerations).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from plant_fmu.snake_plant.ground import GroundSettings, Patch
from plant_fmu.snake_plant.model import SnakeModel, SnakeParameters
from tests.plant_fmu.test_model import newton_euler_accelerations

RNG = np.random.default_rng(2121)
G = 9.81
LAWS = {
    "viscous": GroundSettings(),
    "coulomb": GroundSettings(law="coulomb", mu_t=(0.1,), mu_n=(0.5,), v_eps=0.05),
    "viscous+coulomb": GroundSettings(law="viscous+coulomb", mu_t=(0.2,), mu_n=(0.4,), v_eps=0.05),
    "patches": GroundSettings(law="viscous+coulomb", mu_t=(0.1,), mu_n=(0.3,), v_eps=0.05,
                              patches=(Patch(-1.0, 1.5, -2.0, 2.0, 0.4, 4.0, 0.2, 0.6),)),
    "pegs": GroundSettings(pegs=((0.4, 0.55, 0.2), (-1.5, -0.45, 0.25)), contact_k=1e4,
                           contact_d=0.5, contact_mu=0.2, v_eps=0.05),
    "slope": GroundSettings(law="viscous+coulomb", mu_t=(0.1,), mu_n=(0.5,), v_eps=0.05,
                            slope=math.radians(8.0), slope_direction=2.0),
    "distributed": GroundSettings(law="coulomb", mu_t=(0.1,), mu_n=(0.5,), v_eps=0.1, coulomb_points=6),
    # a stick band as wide as the states' slips: the holding forces of stiction join the balance
    "stick-slip": GroundSettings(law="viscous+stick-slip", mu_t=(0.1,), mu_n=(0.5,), mu_s_t=(0.8,),
                                 mu_s_n=(1.5,), v_stick=0.8, stick_time=0.5, slope=0.1),
}
#: the laws whose power is a function of the state alone and smooth in time (the holding forces
#: of stiction depend on the torques, and switch where a slip enters or leaves the stick band:
#: tests/plant_fmu/test_stiction.py bounds their power)
SMOOTH_LAWS = [law for law in LAWS if law != "stick-slip"]


def model_of(law: str, n: int = 6) -> SnakeModel:
    return SnakeModel(SnakeParameters.uniform(n, c_t=0.3, c_n=3.0), ground=LAWS[law].law_class())


def state(model, scale=1.0):
    n = model.n
    return model.initial_state(theta=RNG.uniform(-0.4, 0.4, n), theta_dot=scale * RNG.normal(size=n),
                               w=RNG.normal(0, 0.2, 2), w_dot=scale * RNG.normal(size=2))


def kinematics(model, q):
    theta, theta_dot, w, w_dot = model.split(q)
    e = np.exp(1j * theta)
    z = complex(w[0], w[1]) - model.N @ e
    xd, yd = model.link_velocities(theta, theta_dot, w_dot)
    return theta, theta_dot, w, w_dot, e, z, xd + 1j * yd


def ground_power(model, q, u=None) -> float:
    """sum Re(conj(f_i) z_dot_i) + tau_i theta_dot_i of the ground at q (and the torques u:
    the holding forces of stiction depend on them)."""
    _, theta_dot, *_, zd = kinematics(model, q)
    f, tau = model.ground_forces(q, np.zeros(model.n - 1) if u is None else u)
    return float(np.sum((f.conj() * zd).real) + tau @ theta_dot)


def gravity_power(model, q) -> float:
    zd = kinematics(model, q)[-1]
    gravity = getattr(model.ground, "gravity", 0j)
    return float(np.sum(model.params.m * (np.conj(gravity) * zd).real))


def penalty_energy(model, q) -> float:
    if not hasattr(model.ground, "penalty_energy"):
        return 0.0
    _, _, _, _, e, z, _ = kinematics(model, q)
    return model.ground.penalty_energy(z, e)


def dT_dt(model, q, u) -> float:
    """The kinetic energy's rate from the accelerations: d/dt (1/2 thd' F thd + 1/2 m |w_dot|^2)."""
    theta, theta_dot, w, w_dot = model.split(q)
    theta_ddot, w_ddot = model.accelerations(theta, theta_dot, w_dot, u, w)
    dF = -model.H * np.sin(theta[:, None] - theta[None, :]) * (theta_dot[:, None] - theta_dot[None, :])
    return float(theta_dot @ model.mass_matrix(theta) @ theta_ddot + 0.5 * theta_dot @ dF @ theta_dot
                 + model.mass * w_dot @ w_ddot)


def penalty_rate(model, q, eps=1e-7) -> float:
    """dV/dt along the motion (central difference of V along dq/dt: V is smooth where a contact
    is active; at first touch it is C1)."""
    qd = model.rhs(q, np.zeros(model.n - 1))
    qd[model.n:2 * model.n] = 0.0               # positions move with the velocities only
    qd[2 * model.n + 2:] = 0.0
    return (penalty_energy(model, q + eps * qd) - penalty_energy(model, q - eps * qd)) / (2 * eps)


@pytest.mark.parametrize("law", LAWS)
def test_the_power_balance_is_exact_at_every_state(law):
    model = model_of(law)
    for _ in range(20):
        q = state(model)
        u = RNG.normal(0, 3, model.n - 1)
        motor = float(u @ (model.D @ model.split(q)[1]))
        assert dT_dt(model, q, u) == pytest.approx(motor + ground_power(model, q, u), rel=1e-10, abs=1e-10)


@pytest.mark.parametrize("law", SMOOTH_LAWS)
def test_the_ground_dissipates_at_every_state(law):
    """Friction's power <= 0; the pegs' normal force beyond its spring part k delta dissipates
    too (Hunt-Crossley), so ground power - gravity's + dV/dt <= 0."""
    model = model_of(law)
    touched = 0
    for _ in range(40):
        q = state(model, scale=2.0)
        dissipated = -(ground_power(model, q) - gravity_power(model, q) + penalty_rate(model, q))
        assert dissipated >= -1e-6 * (1.0 + abs(ground_power(model, q)))
        touched += penalty_energy(model, q) > 0
    if law == "pegs":
        assert touched >= 3                       # some states press into a peg


def run_balance(model, h, seconds=2.0):
    """(motor work + gravity work - dissipated energy, delta T + delta V, work moved): the powers
    integrated by Simpson's rule on the RK4 trajectory (u held)."""
    u = np.random.default_rng(7).normal(0, 4, model.n - 1) if not hasattr(model, "_u") else model._u
    model._u = u
    q = model.initial_state(theta=0.3 * np.sin(np.arange(model.n)), w_dot=(0.3, -0.2))
    steps = round(seconds / h)
    powers, energies = [], []
    for k in range(steps + 1):
        motor = float(u @ (model.D @ model.split(q)[1]))
        ground, gravity = ground_power(model, q), gravity_power(model, q)
        dissipation = -(ground - gravity + penalty_rate(model, q))
        powers.append((motor, gravity, dissipation))
        energies.append(model.kinetic_energy(q) + penalty_energy(model, q))
        if k < steps:
            q = model.step(q, u, h)
    p = np.array(powers)
    weights = np.ones(steps + 1)
    weights[1:-1:2], weights[2:-1:2] = 4.0, 2.0
    work = (h / 3.0) * weights @ p                 # Simpson: motor, gravity, dissipated
    return work[0] + work[1] - work[2], energies[-1] - energies[0], abs(work).sum()


@pytest.mark.slow
@pytest.mark.parametrize("law", [k for k in SMOOTH_LAWS if k != "pegs"])
def test_motor_work_is_the_kinetic_energy_gained_plus_the_dissipated(law):
    """Over 2 s with constant torques: W_motor + W_gravity - E_dissipated = delta T, to 1e-7 of
    the work moved at h = 1 ms, and ~16x closer at h = 0.5 ms (fourth order)."""
    model = model_of(law)
    errors = []
    for h in (2e-3, 1e-3):
        balance, gained, moved = run_balance(model, h)
        errors.append(abs(balance - gained) / moved)
    assert errors[1] <= 1e-7
    assert errors[1] < errors[0] / 8 or errors[1] < 1e-12


@pytest.mark.slow
def test_with_pegs_the_penalty_energy_joins_the_balance():
    """The pegs' springs store k delta^2 / 2: W_motor - E_dissipated = delta (T + V)."""
    model = model_of("pegs")
    balance, gained, moved = run_balance(model, 5e-4, seconds=3.0)
    assert abs(balance - gained) <= 1e-5 * moved


def centre_loads(model, q, settings: GroundSettings):
    """The Coulomb friction and the slope's pull of each link, from their formulas (at the link
    centre, in the world frame) - independent of ground.py: [(link, centre, force)]."""
    theta, theta_dot, w, w_dot = model.split(q)
    x, y = model.link_positions(theta, w)
    xd, yd = model.link_velocities(theta, theta_dot, w_dot)
    m = model.params.m
    loads = []
    for i in range(model.n):
        c, s = math.cos(theta[i]), math.sin(theta[i])
        vt, vn = c * xd[i] + s * yd[i], -s * xd[i] + c * yd[i]
        load = G * math.cos(settings.slope) * m[i]
        ft = -settings.mu_t[0] * load * math.tanh(vt / settings.v_eps)
        fn = -settings.mu_n[0] * load * math.tanh(vn / settings.v_eps)
        pull = G * math.sin(settings.slope) * m[i]
        loads.append((i, (x[i], y[i]), (c * ft - s * fn + pull * math.cos(settings.slope_direction),
                                        s * ft + c * fn + pull * math.sin(settings.slope_direction))))
    return loads


def test_newton_euler_holds_for_coulomb_friction_on_a_slope():
    settings = LAWS["slope"]
    model = model_of("slope")
    for _ in range(10):
        q = state(model)
        u = RNG.normal(size=model.n - 1)
        theta, theta_dot, w, w_dot = model.split(q)
        theta_ddot, w_ddot = model.accelerations(theta, theta_dot, w_dot, u, w)
        alpha, a_com = newton_euler_accelerations(model, q, u, centre_loads(model, q, settings))
        np.testing.assert_allclose(theta_ddot, alpha, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(w_ddot, a_com, rtol=1e-9, atol=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("law", ["coulomb", "slope"])
def test_rk4_is_fourth_order_on_every_law(law):
    """Halving h divides RK4's error (against a run at h = 0.25 ms) by ~16 on the smooth laws,
    once h is well inside RK4's stability for the smoothed sign's rate mu g / v_eps ~ 100 1/s
    (at h = 20 ms, z = -2, the ratio is 70: outside the asymptotic range)."""
    model = model_of(law)
    u = RNG.normal(0, 2, model.n - 1)
    q0 = model.initial_state(theta=0.3 * np.sin(np.arange(model.n)), w_dot=(0.3, -0.2))

    def run(h):
        q = q0
        for _ in range(round(1.0 / h)):
            q = model.step(q, u, h)
        return q
    ref = run(2.5e-4)
    e1, e2 = (np.linalg.norm(run(h) - ref) for h in (4e-3, 2e-3))
    assert 10.0 < e1 / e2 < 22.0


@pytest.mark.slow
@pytest.mark.parametrize("law,steps", [("viscous", (1e-2, 5e-3)), ("coulomb", (5e-3, 2.5e-3)),
                                       ("slope", (5e-3, 2.5e-3))])
def test_dopri5_is_at_least_fifth_order_at_fixed_steps(law, steps):
    """With tolerances so loose that every step is accepted, dopri5 takes steps of max_step:
    halving it divides the error (against a tight adaptive run) by at least 2^4.6 (fifth order;
    measured 45 on the viscous law, ~95 on the Coulomb ones, where the smoothed sign's leading
    error term is small in this range)."""
    model = model_of(law)
    u = np.random.default_rng(1).normal(0, 2, model.n - 1)
    q0 = model.initial_state(theta=0.3 * np.sin(np.arange(model.n)), w_dot=(0.3, -0.2))

    def run(max_step, rtol=1e3, atol=1e3):
        q, control = q0, [0.0, 0.0, 0.0]
        for _ in range(50):
            q, status = model.step_adaptive(q, u, 0.02, rtol, atol, max_step, control)
            assert status == 1
        return q, control
    ref = run(0.02, 1e-13, 1e-15)[0]
    (q1, c1), (q2, c2) = run(steps[0]), run(steps[1])
    assert c1[1:] == [round(1.0 / steps[0]), 0.0] and c2[1:] == [round(1.0 / steps[1]), 0.0]
    ratio = np.linalg.norm(q1 - ref) / np.linalg.norm(q2 - ref)
    assert 25.0 < ratio < 200.0
