"""Ground beyond the paper (plant_fmu/snake_plant/ground.py): Coulomb friction, patches, pegs.

Each property is checked against a closed form or an independent computation: the smooth
Coulomb law's exact solution for a sliding straight snake, the viscous law with the patch's
coefficients, energy of the penalty contact, and the Newton-Euler equations with the contact
forces applied at their points.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from plant_fmu.snake_plant.ground import GroundContact, GroundSettings, Patch, ViscousGround, lattice
from plant_fmu.snake_plant.model import ModelInputError, SnakeModel, SnakeParameters
from tests.plant_fmu.test_model import newton_euler_accelerations

RNG = np.random.default_rng(3)
G, V_EPS = 9.81, 0.01


def coulomb_model(n=6, **settings):
    ground = GroundSettings(law="coulomb", mu_t=0.1, mu_n=0.5, v_eps=V_EPS, g=G, **settings)
    return SnakeModel(SnakeParameters.uniform(n), ground=ground.law_class())


def integrate(model, q, t_end, h=1e-3, u=None):
    u = np.zeros(model.n - 1) if u is None else u
    out = [q]
    for _ in range(int(round(t_end / h))):
        q = model.step(q, u, h)
        out.append(q)
    return np.array(out)


def smooth_coulomb_speed(v0, a, t):
    """Exact solution of dv/dt = -a tanh(v / eps): sinh(v / eps) = sinh(v0 / eps) exp(-a t / eps)."""
    return V_EPS * np.arcsinh(np.sinh(v0 / V_EPS) * np.exp(-a * t / V_EPS))


# ----------------------------------------------------------------------------- Coulomb
@pytest.mark.parametrize("axis,mu", [("tangential", 0.1), ("normal", 0.5)])
def test_sliding_straight_snake_decelerates_at_mu_g_stops_and_does_not_creep(axis, mu):
    """Straight snake, no torque, 1 m/s along (or across) its axis: every link feels the same
    force, so v obeys dv/dt = -mu g tanh(v / v_eps) exactly; RK4 at 1 ms follows the closed
    form to 5e-6 m/s (largest near the stop, where the law's rate mu g / v_eps is 98 and 490 1/s,
    so lambda h = 0.1 and 0.49 for RK4: measured 1.7e-6 across). While |v| > 3 v_eps the
    deceleration is mu g within tanh(3) (0.5 %); it stops at t ~ 1 / (mu g); after that the
    speed decays like exp(-mu g t / v_eps)."""
    model = coulomb_model()
    w_dot = (1.0, 0.0) if axis == "tangential" else (0.0, 1.0)
    h = 1e-3
    traj = integrate(model, model.initial_state(w_dot=w_dot), 3.0, h)
    speed = traj[:, 2 * 6 + 2] if axis == "tangential" else traj[:, 2 * 6 + 3]
    t = h * np.arange(len(traj))
    a = mu * G
    np.testing.assert_allclose(speed, smooth_coulomb_speed(1.0, a, t), rtol=0, atol=5e-6)
    band = speed > 3 * V_EPS
    decel = -np.diff(speed)[band[1:]] / h
    assert np.all(np.abs(decel / a - 1) < 0.005 + 0.01)      # tanh(3) band + one step of RK4
    t_stop = t[np.argmax(speed < V_EPS)]
    assert t_stop == pytest.approx(1.0 / a, rel=0.02)
    later = t >= t_stop + 0.5
    assert np.abs(speed[later]).max() < 1e-9
    position = traj[:, 12] if axis == "tangential" else traj[:, 13]
    assert abs(position[-1] - position[later][0]) < 1e-9      # no creep
    np.testing.assert_allclose(traj[:, :6], 0.0, atol=1e-12)  # no rotation


def test_coulomb_law_requires_positive_smoothing_and_nonnegative_coefficients():
    params = SnakeParameters.uniform(3)
    with pytest.raises(ModelInputError, match=r"v_eps=0.0 is invalid: it must be finite and > 0"):
        GroundContact(params, GroundSettings(law="coulomb", v_eps=0.0))
    with pytest.raises(ModelInputError, match=r"mu_n\[2\]=-0.1 is invalid"):
        GroundContact(params, GroundSettings(law="coulomb", mu_n=(0.5, -0.1, 0.5)))


# ----------------------------------------------------------------------------- patches
def random_state(model, spread=1.0, centre=(0.0, 0.0)):
    n = model.n
    return model.initial_state(theta=RNG.uniform(-1, 1, n), theta_dot=RNG.normal(size=n),
                               w=centre, w_dot=spread * RNG.normal(size=2))


def test_a_snake_wholly_inside_a_patch_feels_the_patch_everywhere():
    """Inside a patch (farther than transition/2 from its edges) the law is the viscous law
    with the patch's coefficients, to round-off."""
    params = SnakeParameters.uniform(6)
    patch = Patch(-50, 50, -50, 50, c_t=0.7, c_n=3.0, mu_t=0.0, mu_n=0.0)
    inside = SnakeModel(params, ground=GroundSettings(patches=(patch,)).law_class())
    same = SnakeModel(SnakeParameters.uniform(6, c_t=0.7, c_n=3.0))
    for _ in range(5):
        q, u = random_state(inside), RNG.normal(size=5)
        np.testing.assert_allclose(inside.rhs(q, u), same.rhs(q, u), rtol=1e-12, atol=1e-12)


def test_patch_edges_keep_the_right_hand_side_continuous():
    """Moving the snake across an edge by 1e-7 m changes the right-hand side by O(1e-7)
    (C1 blend over the transition width), also with a zero width the jump is only where a
    link centre crosses."""
    params = SnakeParameters.uniform(6)
    patch = Patch(0.0, 100.0, -100.0, 100.0, c_t=1.0, c_n=30.0, mu_t=0.0, mu_n=0.0)
    model = SnakeModel(params, ground=GroundSettings(patches=(patch,), transition=0.2).law_class())
    q = model.initial_state(w=(5.0, 0.0), w_dot=(1.0, 0.3))         # link 3's centre at x = -1
    for shift in (-1.0 + 0.1, -1.0, -1.0 - 0.1):                    # edge of the blend, edge, inside
        a = q.copy()
        a[12] -= shift + 5.0 - 1e-7
        b = a.copy()
        b[12] -= 2e-7
        assert np.abs(model.rhs(a, np.zeros(5)) - model.rhs(b, np.zeros(5))).max() < 1e-4


def test_patch_with_min_above_max_is_refused():
    with pytest.raises(ModelInputError, match=r"patch_x_min\[1\]=2.0 > patch_x_max\[1\]=1.0"):
        GroundContact(SnakeParameters.uniform(3),
                      GroundSettings(patches=(Patch(2.0, 1.0, 0, 1, 0.1, 10, 0, 0),)))


# ----------------------------------------------------------------------------- pegs
def peg_model(c=0.0, k=1e4, d=0.0, mu=0.0, pegs=((0.5, 0.6, 0.2),)):
    settings = GroundSettings(pegs=pegs, contact_k=k, contact_d=d, contact_mu=mu, v_eps=0.01)
    return SnakeModel(SnakeParameters.uniform(6, c_t=c, c_n=c), ground=settings.law_class())


def energy(model, q):
    n = model.n
    theta, w = q[:n], q[2 * n:2 * n + 2]
    e = np.exp(1j * theta)
    z = complex(w[0], w[1]) - model.N @ e
    return model.kinetic_energy(q) + model.ground.penalty_energy(z, e)


def collision(model, h, t_end=0.8, v0=1.0):
    """The straight snake slides sideways at v0 into a peg 0.3 m away (ahead of link 4)."""
    return integrate(model, model.initial_state(w_dot=(0.0, v0)), t_end, h)


@pytest.mark.slow
def test_frictionless_undamped_contact_conserves_kinetic_plus_penalty_energy():
    """No ground friction, no contact damping or friction: T + k delta^2 / 2 is conserved up to
    the integrator's error, which falls as the step halves (to < 1e-5 of T0 at 0.25 ms)."""
    model = peg_model()
    drift = {}
    for h in (5e-4, 2.5e-4):
        traj = collision(model, h)
        E = np.array([energy(model, q) for q in traj])
        drift[h] = np.abs(E - E[0]).max() / E[0]
    assert np.array([model.contact_state(q)[1] for q in collision(model, 5e-4)]).max() >= 1
    assert drift[2.5e-4] < 1e-5
    assert drift[2.5e-4] < drift[5e-4] / 3         # converging (order > 1.5 across the kinks)


@pytest.mark.slow
def test_damped_contact_never_gains_energy_and_penetration_stays_bounded():
    """With Hunt-Crossley damping and contact friction, T + V never increases (beyond the
    integrator's 1e-9 of T0 per step); energy alone bounds the penetration:
    k delta^2 / 2 <= T0 = M v0^2 / 2, delta <= v0 sqrt(M / k) = 2.4 cm for M = 6 kg."""
    model = peg_model(d=0.5, mu=0.2)
    traj = collision(model, 2.5e-4)
    E = np.array([energy(model, q) for q in traj])
    assert np.all(np.diff(E) <= 1e-9 * E[0])
    assert E[-1] < 0.99 * E[0]                      # it did dissipate
    reach = 0.2 + 0.1
    n = model.n
    worst = 0.0
    for q in traj:
        theta, w = q[:n], q[2 * n:2 * n + 2]
        x, y = model.link_positions(theta, w)
        for i in range(n):
            s = np.clip((0.5 - x[i]) * math.cos(theta[i]) + (0.6 - y[i]) * math.sin(theta[i]), -1, 1)
            d = math.hypot(x[i] + s * math.cos(theta[i]) - 0.5, y[i] + s * math.sin(theta[i]) - 0.6)
            worst = max(worst, reach - d)
    assert 0.0 < worst <= 1.0 * math.sqrt(6.0 / 1e4)


def contact_point_forces(model, q, k, d, mu, v_eps, pegs):
    """The contact law written out link by link and peg by peg (independent of ground.py):
    [(link, contact point, force)]."""
    n, p = model.n, model.params
    theta, theta_dot, w, w_dot = model.split(q)
    x, y = model.link_positions(theta, w)
    xd, yd = model.link_velocities(theta, theta_dot, w_dot)
    loads = []
    for i in range(n):
        ex, ey = math.cos(theta[i]), math.sin(theta[i])
        for cx, cy, r in pegs:
            s = min(max((cx - x[i]) * ex + (cy - y[i]) * ey, -p.l[i]), p.l[i])
            qx, qy = x[i] + s * ex, y[i] + s * ey
            dist = math.hypot(qx - cx, qy - cy)
            delta = r + 0.1 - dist
            if delta <= 0:
                continue
            nx, ny = (qx - cx) / dist, (qy - cy) / dist
            vx, vy = xd[i] - s * theta_dot[i] * ey, yd[i] + s * theta_dot[i] * ex
            fn = max(0.0, k * delta * (1 - d * (vx * nx + vy * ny)))
            slip = -vx * ny + vy * nx
            ft = -mu * fn * math.tanh(slip / v_eps)
            loads.append((i, (qx, qy), (fn * nx - ft * ny, fn * ny + ft * nx)))
    return loads


def test_newton_euler_holds_with_the_contact_forces_at_their_points():
    """The model's accelerations with pegs equal the independent Newton-Euler solution in which
    each contact force acts at its contact point (its torque about the centre included)."""
    pegs = ((0.4, 0.45, 0.2), (-2.3, -0.5, 0.25), (3.1, 0.4, 0.15))
    model = peg_model(c=2.0, d=0.5, mu=0.3, pegs=pegs)
    checked = 0
    for _ in range(20):
        q = model.initial_state(theta=RNG.uniform(-0.3, 0.3, 6), theta_dot=RNG.normal(size=6),
                                w_dot=RNG.normal(size=2))
        loads = contact_point_forces(model, q, 1e4, 0.5, 0.3, 0.01, pegs)
        u = RNG.normal(size=5)
        theta, theta_dot, w, w_dot = model.split(q)
        theta_ddot, w_ddot = model.accelerations(theta, theta_dot, w_dot, u, w)
        alpha, a_com = newton_euler_accelerations(model, q, u, loads)
        np.testing.assert_allclose(theta_ddot, alpha, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(w_ddot, a_com, rtol=1e-9, atol=1e-9)
        checked += bool(loads)
    assert checked >= 5                              # the states did touch pegs


def test_pegs_out_of_reach_change_nothing_bit_for_bit():
    params = SnakeParameters.uniform(6)
    far = SnakeModel(params, ground=GroundSettings(pegs=((1e3, 1e3, 0.5),)).law_class())
    paper = SnakeModel(params)
    assert isinstance(paper.ground, ViscousGround) and isinstance(far.ground, GroundContact)
    q = random_state(paper)
    for _ in range(50):
        a, b = far.step(q, np.ones(5), 0.01), paper.step(q, np.ones(5), 0.01)
        assert np.array_equal(a, b)
        q = a


def test_lattice_is_laid_out_over_its_extent_and_bounded():
    pegs = lattice(2.0, -3.0, 3.0, -1.0, 1.0, 0.2)
    assert sorted((x, y) for x, y, _ in pegs) == sorted(
        (x, y) for x in (-3.0, -1.0, 1.0, 3.0) for y in (-1.0, 1.0))
    assert lattice(0.0, 0, 10, 0, 10, 0.1) == []
    # the extent is doubles (FMU parameters): written as the native flavour writes them
    with pytest.raises(ModelInputError, match=r"lattice_spacing=0.01 over x \[0.0, 100.0\], "
                                              r"y \[0.0, 100.0\] gives 100020001 pegs: at most 4096"):
        lattice(0.01, 0, 100, 0, 100, 0.1)


# ----------------------------------------------------------------------------- sloped ground
def slide(settings, w_dot=(0.0, 0.0), seconds=3.0, h=0.01):
    """A straight snake (theta = 0) released on ``settings``' ground, torques zero: its CoM
    velocity after ``seconds``."""
    model = SnakeModel(SnakeParameters.uniform(6), ground=settings.law_class())
    q = model.initial_state(w_dot=w_dot)
    for _ in range(round(seconds / h)):
        q = model.step(q, np.zeros(5), h)
    return q[-2:], q


@pytest.mark.parametrize("direction,c", [(0.0, 0.1), (math.pi / 2, 10.0)])
def test_on_viscous_ground_a_slope_gives_the_closed_form_slide(direction, c):
    """Downhill along the links (resisted by c_t) or across them (c_n): m v' = m g sin(sigma)
    - c m v, so v(t) = (g sin(sigma) / c)(1 - exp(-c t)) along the downhill direction, nothing
    across it. RK4's error on this linear ODE is below 1e-9 at h = 0.01."""
    sigma, t = 0.1, 3.0
    v, _ = slide(GroundSettings(slope=sigma, slope_direction=direction), seconds=t)
    exact = 9.81 * math.sin(sigma) / c * (1.0 - math.exp(-c * t))
    assert np.hypot(*v) == pytest.approx(exact, rel=1e-9)
    assert math.atan2(v[1], v[0]) == pytest.approx(direction, abs=1e-12)


@pytest.mark.parametrize("direction,mu_t,mu_n", [(0.0, 0.2, 0.6), (math.pi / 2, 0.6, 0.2)])
def test_sliding_on_a_coulomb_slope_accelerates_at_g_sin_minus_mu_cos(direction, mu_t, mu_n):
    """Already sliding downhill (v = 0.5 m/s >> v_eps = 0.01, so tanh = 1 to the last bit),
    along the links (mu_t) or across them (mu_n): a = g (sin(sigma) - mu cos(sigma)), constant,
    which RK4 integrates exactly. The slope is steeper than the friction angle of the sliding
    direction. (The other direction is near rest, where the smoothed sign is stiff, rate
    mu g / v_eps = 590 1/s: h = 1 ms keeps RK4 stable there; at v_eps = 1e-3 it is not, and a
    round-off velocity across the slide grows.)"""
    sigma = 0.4
    mu = mu_t if direction == 0.0 else mu_n
    start = 0.5 * np.array([math.cos(direction), math.sin(direction)])
    v, _ = slide(GroundSettings(law="coulomb", mu_t=(mu_t,), mu_n=(mu_n,), v_eps=1e-2, slope=sigma,
                                slope_direction=direction), w_dot=start, seconds=2.0, h=0.001)
    a = 9.81 * (math.sin(sigma) - mu * math.cos(sigma))
    assert np.hypot(*v) == pytest.approx(0.5 + a * 2.0, rel=1e-12)


def test_a_slope_of_90_degrees_or_more_is_refused_naming_it():
    for sigma in (math.pi / 2, -2.0, float("nan")):
        with pytest.raises(ModelInputError, match=r"slope=.* is invalid: it must lie within \(-pi/2, pi/2\)"):
            SnakeModel(SnakeParameters.uniform(3), ground=GroundSettings(slope=sigma).law_class())


def test_the_level_ground_is_the_papers_law_bit_for_bit():
    """slope = 0 keeps the paper's ViscousGround (the regression anchor); any slope takes the
    general law."""
    assert GroundSettings(slope=0.0).is_paper()
    assert not GroundSettings(slope=1e-9).is_paper()
