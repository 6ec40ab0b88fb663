"""The snakeskin ground (friction_law = 5): dry friction whose tangential
coefficient depends on the direction of sliding, mu_f forward (along the link's tangent, towards
the head) and mu_b backward, mu_n sideways (Hu et al., PNAS 106, 2009), regularised by v_eps as
the Coulomb law. Closed forms on straight snakes, the identity with the Coulomb law where
mu_f = mu_b, patches, the slope, coulomb_points, both flavours, and the propulsion the
anisotropy gives the paper's gait."""
from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.master import simulate
from plant_fmu.snake_plant.ground import GroundSettings, Patch
from plant_fmu.snake_plant.model import ModelInputError, SnakeModel, SnakeParameters
from tests.plant_fmu.test_ground import integrate, slide, smooth_coulomb_speed

G, V_EPS = 9.81, 0.01
MU_F, MU_B, MU_N = 0.11, 0.14, 0.20          # Hu et al.'s milk snakes


def snakeskin(**settings) -> GroundSettings:
    values = {"mu_f": MU_F, "mu_b": MU_B, "mu_n": MU_N, "v_eps": V_EPS, "g": G, **settings}
    return GroundSettings(law="snakeskin", **values)


def stopping_distance(v0: float, mu: float) -> float:
    """How far dv/dt = -mu g tanh(v / eps) carries a body from v0 > 0 to rest:
    int_0^v0 v coth(v / eps) dv / (mu g) = (v0^2 + eps^2 pi^2 / 6) / (2 mu g), up to terms of
    order exp(-2 v0 / eps) (int_0^inf u (coth u - 1) du = pi^2 / 12)."""
    return (v0 * v0 + V_EPS ** 2 * math.pi ** 2 / 6.0) / (2.0 * mu * G)


@pytest.mark.parametrize("direction,w_dot,mu", [("forward", (1.0, 0.0), MU_F), ("backward", (-1.0, 0.0), MU_B),
                                                ("sideways", (0.0, 1.0), MU_N)])
def test_a_straight_snake_slides_to_the_closed_form_distance_in_each_direction(direction, w_dot, mu):
    """A straight snake (theta = 0: its tangent is +x, towards the head) launched at 1 m/s
    forward, backward or sideways, no torque: every link feels the same force, so the speed
    obeys dv/dt = -mu g tanh(v / v_eps) with mu_f, mu_b or mu_n; RK4 at 1 ms follows its exact
    solution to 5e-6 m/s (as the Coulomb law's, test_ground) and stops at the closed-form
    distance to 1e-9 m (measured 3e-11 .. 2e-10); it does not turn."""
    model = SnakeModel(SnakeParameters.uniform(6), ground=snakeskin().law_class())
    h = 1e-3
    traj = integrate(model, model.initial_state(w_dot=w_dot), 3.0, h)
    t = h * np.arange(len(traj))
    speed = np.hypot(traj[:, 14], traj[:, 15])
    np.testing.assert_allclose(speed, smooth_coulomb_speed(1.0, mu * G, t), rtol=0, atol=5e-6)
    travelled = math.hypot(traj[-1, 12], traj[-1, 13])
    assert travelled == pytest.approx(stopping_distance(1.0, mu), abs=1e-9)
    np.testing.assert_allclose(traj[:, :6], 0.0, atol=1e-12)


def test_with_equal_forward_and_backward_coefficients_it_is_the_coulomb_law_bit_for_bit():
    """mu_f = mu_b = mu_t: the snakeskin law is the Coulomb law, on random states, with patches,
    a slope and the Coulomb law distributed along the links (coulomb_points = 1 and 7)."""
    rng = np.random.default_rng(30)
    n = 7
    params = SnakeParameters(m=rng.uniform(0.5, 2, n), l=rng.uniform(0.3, 1.5, n), c_t=rng.uniform(0, 1, n),
                             c_n=rng.uniform(1, 20, n))
    mu_t = tuple(rng.uniform(0.05, 0.3, n))
    patch = dict(x_min=-1.0, x_max=2.0, y_min=-3.0, y_max=3.0, c_t=1.0, c_n=5.0, mu_t=0.3, mu_n=0.9)
    for points in (1, 7):
        common = dict(mu_n=0.5, slope=0.2, slope_direction=2.5, coulomb_points=points, v_eps=V_EPS)
        coulomb = SnakeModel(params, ground=GroundSettings(law="coulomb", mu_t=mu_t, **common,
                                                           patches=(Patch(**patch),)).law_class())
        skin = SnakeModel(params, ground=GroundSettings(law="snakeskin", mu_f=mu_t, mu_b=mu_t, **common,
                                                        patches=(Patch(**patch, mu_f=0.3, mu_b=0.3),)).law_class())
        for _ in range(20):
            q = coulomb.initial_state(rng.uniform(-1, 1, n), rng.normal(0, 1, n), rng.normal(0, 1, 2),
                                      rng.normal(0, 0.5, 2))
            u = rng.normal(0, 3, n - 1)
            assert np.array_equal(skin.rhs(q, u), coulomb.rhs(q, u))


@pytest.mark.parametrize("facing,mu", [("downhill", MU_F), ("uphill", MU_B)])
def test_on_a_slope_it_slides_at_g_sin_minus_mu_cos_with_the_coefficient_of_its_direction(facing, mu):
    """A straight snake already sliding downhill at 0.5 m/s (>> v_eps: tanh = 1 to the last
    bit), head first (it slides forward: mu_f) or tail first (backward: mu_b), on a slope
    steeper than both friction angles: a = g (sin sigma - mu cos sigma), constant, which RK4
    integrates exactly."""
    sigma = 0.3
    direction = 0.0 if facing == "downhill" else math.pi      # downhill along +x or -x
    start = 0.5 * np.array([math.cos(direction), math.sin(direction)])
    v, _ = slide(snakeskin(slope=sigma, slope_direction=direction), w_dot=start, seconds=2.0, h=0.001)
    a = G * (math.sin(sigma) - mu * math.cos(sigma))
    assert np.hypot(*v) == pytest.approx(0.5 + a * 2.0, rel=1e-12)


@pytest.mark.slow
def test_between_the_two_friction_angles_head_first_accelerates_and_tail_first_creeps():
    """tan sigma = 0.125 lies between mu_f = 0.11 and mu_b = 0.14: head first the snake
    accelerates at g (sin - mu_f cos); tail first it settles where the regularised backward
    friction balances the pull, g sin sigma = mu_b g cos sigma tanh(v / v_eps), i.e. at
    v = v_eps atanh(tan sigma / mu_b) (to 1e-9 m/s after 3 s)."""
    sigma = math.atan(0.125)
    head_first, _ = slide(snakeskin(slope=sigma, slope_direction=0.0), w_dot=(0.5, 0.0), seconds=2.0, h=0.001)
    assert head_first[0] == pytest.approx(0.5 + 2.0 * G * (math.sin(sigma) - MU_F * math.cos(sigma)), rel=1e-12)
    tail_first, _ = slide(snakeskin(slope=sigma, slope_direction=math.pi), seconds=3.0, h=0.001)
    assert -tail_first[0] == pytest.approx(V_EPS * math.atanh(0.125 / MU_B), abs=1e-9)


def test_a_patch_of_other_snakeskin_takes_over_inside_it():
    """A straight snake sliding forward inside a patch whose mu_f is 0.3: it stops at the
    patch's closed-form distance (the default mu_f outside plays no part)."""
    patch = Patch(-100.0, 100.0, -100.0, 100.0, 0.1, 10.0, 0.0, 0.0, mu_f=0.3, mu_b=0.5)
    model = SnakeModel(SnakeParameters.uniform(6), ground=snakeskin(patches=(patch,), mu_n=0.2).law_class())
    traj = integrate(model, model.initial_state(w_dot=(1.0, 0.0)), 2.0, 1e-3)
    assert traj[-1, 12] == pytest.approx(stopping_distance(1.0, 0.3), abs=1e-9)


def test_negative_or_non_finite_coefficients_are_refused_naming_them():
    params = SnakeParameters.uniform(3)
    for name, value in (("mu_f", -0.1), ("mu_b", float("nan"))):
        with pytest.raises(ModelInputError, match=rf"{name}\[1\]=.* is invalid: it must be finite and >= 0"):
            SnakeModel(params, ground=snakeskin(**{name: value}).law_class())


@pytest.mark.slow
def test_the_backward_grip_propels_the_papers_gait(flavoured):
    """The paper's open-loop gait on snakeskin (set snakeskin_gait): the backward coefficient
    above the forward one is what a snake's scales give, and it propels: over 10-20 s the gait
    makes 0.108 m/s against 0.047 m/s with mu_b lowered to mu_f (measured), in both flavours;
    the set is refused nothing and warns of nothing (dopri5)."""
    _, build = flavoured
    lower = {f"plant.mu_b[{i}]": MU_F for i in range(1, 7)}
    speeds = []
    for extra in ({}, lower):
        r = simulate(build["ssp"], "snakeskin_gait", extra)
        speeds.append(float(np.mean(r["plant.v"][r["time"] >= 10.0])))
    assert speeds[0] > 2.0 * speeds[1] > 0.0
    assert speeds[0] == pytest.approx(0.108, abs=0.005)
