"""Physics of the pure plant model (eq. 1-8), checked against invariants and independent
computations (Newton-Euler with constraint forces, quadrature of the distributed friction,
finite differences of the link positions)."""
from __future__ import annotations

import numpy as np
import pytest

from plant_fmu.snake_plant import ModelInputError, SnakeModel, SnakeParameters
from plant_fmu.snake_plant.ground import ViscousGround

RNG = np.random.default_rng(20021)


def random_snake(n=6, friction=True):
    m = RNG.uniform(0.5, 2.0, n)
    l = RNG.uniform(0.3, 1.5, n)
    c_t = RNG.uniform(0.05, 0.5, n) if friction else np.zeros(n)
    c_n = RNG.uniform(2.0, 20.0, n) if friction else np.zeros(n)
    return SnakeModel(SnakeParameters(m, l, c_t, c_n))


def random_state(model, scale=1.0):
    n = model.n
    return model.initial_state(theta=RNG.uniform(-1, 1, n), theta_dot=scale * RNG.normal(size=n),
                               w=RNG.normal(size=2), w_dot=scale * RNG.normal(size=2))


def cross(a, b):
    return a[0] * b[1] - a[1] * b[0]


def angular_momentum(model, q):
    """About the origin: sum J_i theta_dot_i + m_i (x_i ydot_i - y_i xdot_i)."""
    theta, theta_dot, w, w_dot = model.split(q)
    x, y = model.link_positions(theta, w)
    xd, yd = model.link_velocities(theta, theta_dot, w_dot)
    p = model.params
    return np.sum(model.J * theta_dot) + np.sum(p.m * (x * yd - y * xd))


def integrate(model, q, u, h, T):
    for _ in range(int(round(T / h))):
        q = model.step(q, u, h)
    return q


# ----------------------------------------------------------------------------- invariants
@pytest.mark.slow
def test_energy_momenta_conserved_without_friction():
    """c_t = c_n = 0, u = 0: T, linear and angular momentum constant over 10 s.

    RK4 with h = 1e-3: the global error is O(h^4); with |lambda| ~ |theta_dot| ~ 1 the
    relative drift is ~1e-12..1e-10, so 1e-8 (the issue's bound) holds with margin, and halving
    h must shrink the energy drift by about 2^4 (accepting 8x..32x)."""
    model = random_snake(6, friction=False)
    q0 = random_state(model)
    u = np.zeros(5)
    T0, L0 = model.kinetic_energy(q0), angular_momentum(model, q0)
    p0 = model.mass * q0[model.i_w_dot]
    drifts = []
    for h in (2e-3, 1e-3):
        q = integrate(model, q0, u, h, 10.0)
        drifts.append(abs(model.kinetic_energy(q) - T0) / T0)
    assert drifts[1] < 1e-8
    assert 8.0 < drifts[0] / drifts[1] < 32.0
    assert abs(angular_momentum(model, q) - L0) < 1e-8 * (abs(L0) + T0)
    np.testing.assert_allclose(model.mass * q[model.i_w_dot], p0, rtol=0, atol=1e-12 * np.abs(p0).max())
    # the centre of mass moves on a straight line at the initial velocity
    np.testing.assert_allclose(q[model.i_w], q0[model.i_w] + 10.0 * q0[model.i_w_dot], rtol=1e-12, atol=1e-10)


def test_internal_torques_do_work_but_keep_momenta():
    """c = 0, constant u != 0: joint torques are internal, so linear and angular momentum stay
    constant, and T(t) - T(0) equals the integral of the motor power u . phi_dot.

    Angular momentum is not a quadratic invariant RK4 keeps exactly: its drift is the O(h^4)
    global error, so it must shrink ~16x when h halves and be < 1e-7 relative at h = 1 ms.
    The work integral uses Simpson's rule on the same samples (error O(h^4) as well)."""
    model = random_snake(5, friction=False)
    q0 = random_state(model, 0.5)
    u = RNG.normal(size=4)
    L0, T0 = angular_momentum(model, q0), model.kinetic_energy(q0)

    def run(h, N):
        q, power = q0, []
        for _ in range(N):
            power.append(u @ (model.D @ q[model.i_theta_dot]))
            q = model.step(q, u, h)
        power.append(u @ (model.D @ q[model.i_theta_dot]))
        power = np.array(power)
        work = h / 3 * (power[0] + power[-1] + 4 * power[1:-1:2].sum() + 2 * power[2:-1:2].sum())
        scale = abs(L0) + T0 + abs(work)
        return (abs(model.kinetic_energy(q) - T0 - work) / scale,
                abs(angular_momentum(model, q) - L0) / scale, q)

    e_coarse, l_coarse, _ = run(2e-3, 1000)
    e_fine, l_fine, q = run(1e-3, 2000)
    assert e_fine < 1e-7 and l_fine < 1e-7
    assert 8.0 < l_coarse / l_fine < 32.0
    assert 8.0 < e_coarse / e_fine < 32.0
    np.testing.assert_allclose(q[model.i_w_dot], q0[model.i_w_dot], rtol=0, atol=1e-12)


def test_kinetic_energy_never_increases_with_friction():
    """u = 0 with friction: dT/dt = friction power <= 0, at every step (RK4, h = 1 ms)."""
    model = random_snake(6)
    q = random_state(model, 2.0)
    u = np.zeros(5)
    energies = [model.kinetic_energy(q)]
    for _ in range(3000):
        q = model.step(q, u, 1e-3)
        energies.append(model.kinetic_energy(q))
    dT = np.diff(energies)
    assert np.all(dT <= 1e-12 * energies[0])
    assert energies[-1] < 0.5 * energies[0]      # and it does dissipate


def test_power_balance_is_exact_at_a_state():
    """dT/dt computed from the accelerations equals the friction power computed per link
    (f . z_dot + tau . theta_dot) plus the motor power u . phi_dot, to round-off."""
    model = random_snake(7)
    q = random_state(model)
    u = RNG.normal(size=6)
    theta, theta_dot, _, w_dot = model.split(q)
    theta_ddot, w_ddot = model.accelerations(theta, theta_dot, w_dot, u)
    dF = -model.H * np.sin(theta[:, None] - theta[None, :]) * (theta_dot[:, None] - theta_dot[None, :])
    dT = theta_dot @ model.mass_matrix(theta) @ theta_ddot + 0.5 * theta_dot @ dF @ theta_dot \
        + model.mass * w_dot @ w_ddot
    xd, yd = model.link_velocities(theta, theta_dot, w_dot)
    fx, fy = model.ground.world_forces(theta, xd, yd)
    p_friction = fx @ xd + fy @ yd - np.sum(model.ground.D_tau * theta_dot ** 2)
    p_motor = u @ (model.D @ theta_dot)
    assert p_friction < 0
    assert dT == pytest.approx(p_friction + p_motor, rel=1e-11, abs=1e-11)


# ----------------------------------------------------------------------------- kinematics
def test_joint_constraints_hold_to_machine_precision():
    """Head end of link i coincides with the tail end of link i+1; the CoM is w."""
    model = random_snake(9)
    q = random_state(model)
    theta, theta_dot, w, w_dot = model.split(q)
    x, y = model.link_positions(theta, w)
    l = model.params.l
    head = np.array([x + l * np.cos(theta), y + l * np.sin(theta)])[:, :-1]
    tail = np.array([x - l * np.cos(theta), y - l * np.sin(theta)])[:, 1:]
    np.testing.assert_allclose(head, tail, rtol=0, atol=1e-14 * 10 * l.sum())
    m = model.params.m
    np.testing.assert_allclose([m @ x / m.sum(), m @ y / m.sum()], w, rtol=0, atol=1e-14 * 10)


def test_link_velocities_are_the_time_derivative_of_positions():
    """z_dot = Fcal theta_dot + E w_dot against a central difference of the positions
    (error O(eps^2) ~ 1e-10 with eps = 1e-5)."""
    model = random_snake(6)
    q = random_state(model)
    theta, theta_dot, w, w_dot = model.split(q)
    eps = 1e-5
    xp, yp = model.link_positions(theta + eps * theta_dot, w + eps * w_dot)
    xm, ym = model.link_positions(theta - eps * theta_dot, w - eps * w_dot)
    xd, yd = model.link_velocities(theta, theta_dot, w_dot)
    np.testing.assert_allclose((xp - xm) / (2 * eps), xd, atol=1e-8)
    np.testing.assert_allclose((yp - ym) / (2 * eps), yd, atol=1e-8)


def test_mass_matrix_is_the_kinetic_energy_form():
    """1/2 theta_dot^T F theta_dot + 1/2 m |w_dot|^2 equals the sum of the links' translational
    and rotational energies computed from the link velocities."""
    model = random_snake(6)
    q = random_state(model)
    theta, theta_dot, _, w_dot = model.split(q)
    xd, yd = model.link_velocities(theta, theta_dot, w_dot)
    direct = 0.5 * np.sum(model.params.m * (xd ** 2 + yd ** 2)) + 0.5 * np.sum(model.J * theta_dot ** 2)
    assert model.kinetic_energy(q) == pytest.approx(direct, rel=1e-13)


# ----------------------------------------------------------------------------- matrices
def test_F_and_C_equal_their_matrix_and_elementwise_forms():
    model = random_snake(8)
    theta = RNG.uniform(-2, 2, 8)
    S, C = np.diag(np.sin(theta)), np.diag(np.cos(theta))
    H, J = model.H, np.diag(model.J)
    F_matrix = J + S @ H @ S + C @ H @ C
    C_matrix = S @ H @ C - C @ H @ S
    F_elem = np.array([[J[i, j] + H[i, j] * np.cos(theta[i] - theta[j]) for j in range(8)] for i in range(8)])
    C_elem = np.array([[H[i, j] * np.sin(theta[i] - theta[j]) for j in range(8)] for i in range(8)])
    np.testing.assert_allclose(model.mass_matrix(theta), F_matrix, rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(model.mass_matrix(theta), F_elem, rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(model.coriolis_matrix(theta), C_matrix, rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(model.coriolis_matrix(theta), C_elem, rtol=1e-13, atol=1e-14)


def test_F_symmetric_positive_definite_and_constants():
    model = random_snake(10)
    for _ in range(20):
        F = model.mass_matrix(RNG.uniform(-3, 3, 10))
        np.testing.assert_array_equal(F, F.T)
        assert np.linalg.eigvalsh(F).min() > 0
    m = model.params.m
    np.testing.assert_allclose(np.ones(10) @ np.diag(m) @ model.N, 0, atol=1e-13)   # e^T M N = 0
    D, A, L = model.D, model.A, np.diag(model.params.l)
    np.testing.assert_allclose(D @ model.N, A @ L, atol=1e-13)    # D x = -A L cos(theta)


# ----------------------------------------------------------------------------- friction
def test_friction_force_and_torque_equal_the_distributed_integral():
    """Eq. (1)-(2) against Gauss-Legendre quadrature of the friction density along each link:
    dm = m/(2l) ds, point velocity z_dot_i + s theta_dot_i n_i. The integrand is polynomial of
    degree <= 2 in s, so 3 nodes are exact up to round-off."""
    model = random_snake(6)
    q = random_state(model)
    theta, theta_dot, _, w_dot = model.split(q)
    xd, yd = model.link_velocities(theta, theta_dot, w_dot)
    fx, fy = model.ground.world_forces(theta, xd, yd)
    nodes, weights = np.polynomial.legendre.leggauss(3)
    p = model.params
    for i in range(6):
        t_hat = np.array([np.cos(theta[i]), np.sin(theta[i])])
        n_hat = np.array([-np.sin(theta[i]), np.cos(theta[i])])
        force, torque = np.zeros(2), 0.0
        for s_unit, wq in zip(nodes, weights):
            s = p.l[i] * s_unit
            v = np.array([xd[i], yd[i]]) + s * theta_dot[i] * n_hat
            dm = p.m[i] / (2 * p.l[i]) * p.l[i] * wq
            df = -(p.c_t[i] * (v @ t_hat) * t_hat + p.c_n[i] * (v @ n_hat) * n_hat) * dm
            force += df
            torque += cross(s * t_hat, df)
        np.testing.assert_allclose([fx[i], fy[i]], force, rtol=1e-12, atol=1e-13)
        assert -model.ground.D_tau[i] * theta_dot[i] == pytest.approx(torque, rel=1e-12, abs=1e-13)


# ----------------------------------------------------------------------------- dynamics
def newton_euler_accelerations(model, q, u, point_forces=()):
    """Independent equations of motion: every link a free rigid body, joints as unknown
    constraint forces g_i (link i+1 on link i), solved as one linear system. Loads: the
    viscous friction of eq. (1)-(2), and ``point_forces`` [(link i, point (x, y), force
    (F_x, F_y))], each adding F to the link's force and (p - centre) x F to its torque."""
    n, p = model.n, model.params
    theta, theta_dot, w, w_dot = model.split(q)
    xd, yd = model.link_velocities(theta, theta_dot, w_dot)
    fx, fy = ViscousGround(p).world_forces(theta, xd, yd)
    tau = -p.c_n * model.J * theta_dot
    x, y = model.link_positions(theta, w)
    for i, (px, py), (Fx, Fy) in point_forces:
        fx[i] += Fx
        fy[i] += Fy
        tau[i] += (px - x[i]) * Fy - (py - y[i]) * Fx
    c, s = np.cos(theta), np.sin(theta)
    nu = 3 * n + 2 * (n - 1)
    ax, ay, al = (lambda i: i), (lambda i: n + i), (lambda i: 2 * n + i)
    gx, gy = (lambda j: 3 * n + j), (lambda j: 3 * n + (n - 1) + j)
    Amat, rhs, row = np.zeros((nu, nu)), np.zeros(nu), 0
    torque = np.zeros(n)
    torque[:-1] += u
    torque[1:] -= u
    for i in range(n):
        # m a = f + g_i - g_{i-1}
        for _comp, acc, g, f in ((0, ax, gx, fx), (1, ay, gy, fy)):
            Amat[row, acc(i)] = p.m[i]
            if i < n - 1:
                Amat[row, g(i)] -= 1.0
            if i > 0:
                Amat[row, g(i - 1)] += 1.0
            rhs[row] = f[i]
            row += 1
        # J alpha = tau + torques + (l e_i) x g_i + (l e_i) x g_{i-1}
        Amat[row, al(i)] = model.J[i]
        for j in (i, i - 1):
            if 0 <= j < n - 1:
                # (l c, l s) x (gx, gy) = l c gy - l s gx
                Amat[row, gy(j)] -= p.l[i] * c[i]
                Amat[row, gx(j)] += p.l[i] * s[i]
        rhs[row] = tau[i] + torque[i]
        row += 1
    for j in range(n - 1):
        # a_j + l_j (alpha_j e_perp_j - thd_j^2 e_j) = a_{j+1} - l_{j+1}(alpha_{j+1} e_perp_{j+1} - thd^2 e_{j+1})
        i, k = j, j + 1
        for _comp, acc, eperp, e in ((0, ax, -s, c), (1, ay, c, s)):
            Amat[row, acc(i)] = 1.0
            Amat[row, acc(k)] = -1.0
            Amat[row, al(i)] = p.l[i] * eperp[i]
            Amat[row, al(k)] = p.l[k] * eperp[k]
            rhs[row] = p.l[i] * theta_dot[i] ** 2 * e[i] + p.l[k] * theta_dot[k] ** 2 * e[k]
            row += 1
    sol = np.linalg.solve(Amat, rhs)
    a_x, a_y, alpha = sol[:n], sol[n:2 * n], sol[2 * n:3 * n]
    return alpha, np.array([p.m @ a_x, p.m @ a_y]) / p.m.sum()


@pytest.mark.parametrize("n", [2, 3, 6, 11])
def test_accelerations_equal_newton_euler_with_constraint_forces(n):
    model = random_snake(n)
    for _ in range(5):
        q = random_state(model)
        u = RNG.normal(size=n - 1)
        theta, theta_dot, _, w_dot = model.split(q)
        theta_ddot, w_ddot = model.accelerations(theta, theta_dot, w_dot, u)
        alpha, a_com = newton_euler_accelerations(model, q, u)
        np.testing.assert_allclose(theta_ddot, alpha, rtol=1e-9, atol=1e-10)
        np.testing.assert_allclose(w_ddot, a_com, rtol=1e-9, atol=1e-10)


def test_shape_dynamics_eq8():
    """phi_ddot + D F^-1 (C theta_dot^2 + R theta_dot + S w_dot) = B u with B = D F^-1 D^T:
    the joint-torque-to-phi_ddot map of the model is B (its u-linear part)."""
    model = random_snake(6)
    q = random_state(model)
    theta, theta_dot, _, w_dot = model.split(q)
    base, _ = model.accelerations(theta, theta_dot, w_dot, np.zeros(5))
    F = model.mass_matrix(theta)
    B = model.D @ np.linalg.solve(F, model.D.T)
    for j in range(5):
        e = np.zeros(5)
        e[j] = 1.0
        td, _ = model.accelerations(theta, theta_dot, w_dot, e)
        np.testing.assert_allclose(model.D @ (td - base), B[:, j], rtol=1e-10, atol=1e-12)


def test_rk4_is_fourth_order_on_the_full_model():
    """Error of one fixed horizon against a 4x finer run shrinks ~16x per halving."""
    model = random_snake(6)
    q0 = random_state(model)
    u = RNG.normal(size=5)
    ref = integrate(model, q0, u, 1.25e-3, 1.0)
    e1 = np.linalg.norm(integrate(model, q0, u, 2e-2, 1.0) - ref)
    e2 = np.linalg.norm(integrate(model, q0, u, 1e-2, 1.0) - ref)
    assert 10.0 < e1 / e2 < 20.0


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("field,value", [("m", 0.0), ("m", -1.0), ("l", 0.0), ("l", np.nan),
                                         ("c_t", -0.1), ("c_n", -1.0), ("c_n", np.inf)])
def test_bad_parameters_are_refused_with_their_name(field, value):
    kwargs = {k: np.ones(4) for k in ("m", "l", "c_t", "c_n")}
    kwargs[field] = np.array([1.0, 1.0, value, 1.0])
    with pytest.raises(ModelInputError, match=rf"{field}\[3\]={value!r}".replace("(", r"\(")):
        SnakeParameters(**kwargs)


@pytest.mark.parametrize("n", [1, 65, 0, -3, 2.5, True])
def test_link_count_outside_2_to_64_is_refused(n):
    with pytest.raises(ModelInputError, match="n_links"):
        SnakeParameters.uniform(n)
