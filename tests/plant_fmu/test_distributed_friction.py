"""Coulomb friction distributed along each link: ground.py's
GroundContact with ``coulomb_points`` = Q > 1, the Q-point Gauss-Legendre rule of the force and
torque integrals along s in [-l, l], against closed forms and scipy's adaptive quadrature; the
numpy law and kernel.c alike; the plant's trajectory converging in Q; bad input."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from cosim.master import SimulationError, simulate
from plant_fmu.snake_plant.errors import ModelInputError
from plant_fmu.snake_plant.ground import GroundContact, GroundSettings
from plant_fmu.snake_plant.model import SnakeParameters


def law(points, v_eps=0.05, l=0.5, n=2):
    params = SnakeParameters.uniform(n, l=l)
    return GroundContact(params, GroundSettings(law="coulomb", mu_t=0.1, mu_n=0.5, v_eps=v_eps,
                                                coulomb_points=points))


def exact_mean_sign(v_n, w, l, eps):
    """(1/2l) int tanh((v_n + s w) / eps) ds in closed form: (eps / (2 l w)) [log cosh]."""
    log_cosh = lambda x: abs(x) + math.log1p(math.exp(-2 * abs(x))) - math.log(2.0)
    return eps / (2 * l * w) * (log_cosh((v_n + l * w) / eps) - log_cosh((v_n - l * w) / eps))


def exact_mean_moment(v_n, w, l, eps):
    """(1/2l) int (s / l) tanh((v_n + s w) / eps) ds by scipy's adaptive quadrature (no closed
    form), to 1e-13."""
    value, _ = quad(lambda s: (s / l) * math.tanh((v_n + s * w) / eps), -l, l, epsabs=1e-14,
                    epsrel=1e-13, limit=200, points=[-v_n / w] if abs(v_n / w) < l else None)
    return value / (2 * l)


@pytest.mark.parametrize("v_n,w,eps,rate", [(0.05, 0.4, 0.1, 1e-9), (0.1, 2.0, 0.05, 1e-2)])
def test_the_gauss_legendre_sums_converge_to_the_integrals(v_n, w, eps, rate):
    """Smooth along the link (the sign turns over eps / |w| = 0.25 m of the 1 m link): the
    error falls exponentially, as rho^(-2Q) with rho = 2.1 the Bernstein ellipse through
    tanh's nearest pole (measured 6e-2, 4e-3, 1e-5, 8e-11 at Q = 2, 4, 8, 16); a sharp sign
    (over 2.5 cm) is resolved only once the nodes are that close: 0.1 up to Q = 8, 4e-3 at
    Q = 16."""
    l = 0.5
    force, moment = exact_mean_sign(v_n, w, l, eps), exact_mean_moment(v_n, w, l, eps)
    errors = []
    for q in (2, 4, 8, 16):
        across, mom = law(q, v_eps=eps, l=l).distributed_sign(np.array([v_n, 0.0]), np.array([w, 0.0]))
        errors.append(max(abs(across[0] - force), abs(mom[0] - moment)))
    assert errors[-1] <= rate
    assert errors[-1] < errors[0] / 10


def test_a_link_that_does_not_turn_feels_the_centre_law_and_no_torque():
    """theta_dot = 0: every point moves alike, the force is the centre law's and the symmetric
    nodes cancel the torque."""
    g1, g8 = law(1), law(8)
    e, v, w, z = np.full(2, 1.0 + 0j), np.full(2, 0.3 + 0.02j), np.zeros(2), np.zeros(2, complex)
    (f1, t1), (f8, t8) = g1.forces(e, v, w, z), g8.forces(e, v, w, z)
    assert f8[0] == pytest.approx(f1[0], rel=1e-15) and t1[0] == 0.0 and abs(t8[0]) < 1e-16


def test_a_link_turning_about_its_centre_feels_the_dry_friction_torque():
    """v = 0, theta_dot = w: no force, and with a sharp sign (eps << l w) the torque tends to
    -mu_n m g l / 2 sgn(w), the moment of a uniform load of friction mu_n m g / 2l at every s;
    the centre law gives none."""
    g = law(16, v_eps=1e-4, l=0.5)
    e, v, z = np.full(2, 1.0 + 0j), np.zeros(2, complex), np.zeros(2, complex)
    f, tau = g.forces(e, v, np.full(2, 2.0), z)
    mg = 1.0 * 9.81
    assert abs(f[0]) < 1e-15
    assert tau[0] == pytest.approx(-0.5 * mg * 0.5 / 2, rel=5e-3)   # Gauss on |s|: O(1/Q^2)
    assert law(1).forces(e, v, np.full(2, 2.0), z)[1][0] == 0.0


def test_the_trajectory_converges_in_the_number_of_points(ssp_path):
    """The coulomb_gait set over 10 s: the final centre of mass with Q points against Q = 16.
    With the set's sharp sign (v_eps = 0.01 m/s: the sign turns over a few mm of a link that
    turns at rad/s) the integrand is nearly a step and the rule converges algebraically, not
    exponentially: measured 165 mm (the centre law), 46, 12, 12 and 7.8 mm at Q = 1, 2, 4, 8,
    12. Asserted: the centre law differs most, and 12 points are ten times closer."""
    def end(q):
        r = simulate(ssp_path, "coulomb_gait", start_values={"plant.coulomb_points": q}, stop_time=10.0)
        return np.array([r["plant.w_x"][-1], r["plant.w_y"][-1]])
    reference = end(16)
    gaps = {q: float(np.hypot(*(end(q) - reference))) for q in (1, 2, 4, 12)}
    assert gaps[1] > gaps[2] > gaps[4] > gaps[12]
    assert gaps[12] < gaps[1] / 10


def test_both_flavours_run_the_distributed_law_alike(built):
    """Both flavours of the plant on coulomb_gait with 8 points, every output to 1e-12 of its
    scale (the pythonfmu flavour's plant step is kernel.c too, packed from numpy's tables; the
    numpy law against kernel.c: tests/plant_fmu/test_kernel.py)."""
    from tests.helpers import flavour_build
    fmus = flavour_build(built, "pythonfmu")
    a = simulate(built["ssp"], "coulomb_gait", start_values={"plant.coulomb_points": 8}, stop_time=2.0)
    b = simulate(fmus["ssp"], "coulomb_gait", start_values={"plant.coulomb_points": 8}, stop_time=2.0)
    for name in b.dtype.names:
        assert np.max(np.abs(a[name] - b[name])) <= 1e-12 * max(1.0, np.max(np.abs(b[name]))), name


@pytest.mark.parametrize("points", [0, 17])
def test_a_point_count_out_of_range_is_refused_naming_it(flavoured, points):
    _, fmus = flavoured
    with pytest.raises((SimulationError, ValueError), match=f"coulomb_points={float(points)!r} is invalid"):
        simulate(fmus["ssp"], "coulomb_gait", start_values={"plant.coulomb_points": points}, stop_time=0.1)


@pytest.mark.parametrize("points", [0, 17, 2.5, True])
def test_the_model_refuses_a_point_count_out_of_range(points):
    with pytest.raises(ModelInputError, match="coulomb_points=.* is invalid: it must be an integer in"):
        law(points)
