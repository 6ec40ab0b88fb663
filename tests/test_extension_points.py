"""The three extension points each have today's behaviour as their one implementation, and a
new implementation plugs in without touching anything else (docs/architecture.md)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from controller_fmu.snake_controller.controller import ControllerSettings, HierarchicalController
from controller_fmu.snake_controller.heading import HEADING_SIGN, PIDHeading, wrap_angle
from controller_fmu.snake_controller.pid import PID
from plant_fmu.snake_plant.ground import ViscousGround
from plant_fmu.snake_plant.model import SnakeModel, SnakeParameters
from snake_system import runners
from studies.cross_tool import compare

RNG = np.random.default_rng(7)


def random_state(model):
    n = model.n
    return model.initial_state(theta=RNG.uniform(-1, 1, n), theta_dot=RNG.normal(size=n),
                               w_dot=RNG.normal(size=2))


# ----------------------------------------------------------------------------- (a) ground law
class IsotropicViscous:
    """A second law written from scratch: f = -c m z_dot (the same in every direction) and the
    distributed torque -c J theta_dot: ViscousGround with c_t = c_n = c must give the same."""
    name = "isotropic"

    def __init__(self, params):
        self.cm = 2.5 * params.m
        self.cJ = 2.5 * params.m * params.l ** 2 / 3.0

    uses_positions = False

    def forces(self, e, v, theta_dot, z):
        return -self.cm * (e * v), -self.cJ * theta_dot     # e v = z_dot in the world frame


def test_the_default_ground_law_is_the_papers_viscous_law():
    params = SnakeParameters.uniform(5, c_t=0.3, c_n=7.0)
    model = SnakeModel(params)
    assert isinstance(model.ground, ViscousGround) and model.ground.name == "viscous"
    q = random_state(model)
    theta, theta_dot, _, w_dot = model.split(q)
    e = np.exp(1j * theta)
    xd, yd = model.link_velocities(theta, theta_dot, w_dot)
    f, tau = model.ground.forces(e, e.conj() * (xd + 1j * yd), theta_dot, None)
    fx, fy = model.ground.world_forces(theta, xd, yd)             # eq. (1)/(3), real form
    np.testing.assert_allclose(f.real, fx, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(f.imag, fy, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(tau, -7.0 * params.m * params.l ** 2 / 3.0 * theta_dot, rtol=1e-14)


def test_a_new_ground_law_plugs_into_the_model():
    params = SnakeParameters.uniform(6, c_t=2.5, c_n=2.5)
    paper, new = SnakeModel(params), SnakeModel(params, ground=IsotropicViscous)
    assert new.ground.name == "isotropic"
    for _ in range(5):
        q, u = random_state(paper), RNG.normal(size=5)
        np.testing.assert_allclose(new.rhs(q, u), paper.rhs(q, u), rtol=1e-12, atol=1e-12)
    other = SnakeModel(SnakeParameters.uniform(6), ground=IsotropicViscous)
    q = random_state(other)
    assert not np.allclose(other.rhs(q, np.zeros(5)), SnakeModel(SnakeParameters.uniform(6)).rhs(q, np.zeros(5)))


# ----------------------------------------------------------------------------- (b) heading law
class ConstantTurn:
    """A second heading law: a fixed offset, whatever the heading (memory: steps taken)."""
    name = "constant"

    def __init__(self):
        self.steps = 0

    def reset(self):
        self.steps = 0

    def gamma(self, xi, settings):
        return 0.2, None

    def advance(self, memo, h):
        self.steps += 1

    def get_state(self):
        return {"steps": self.steps}

    def set_state(self, state):
        self.steps = state["steps"]


def test_the_default_heading_law_is_the_papers_c_xi():
    s = ControllerSettings(Kp_xi=0.8, Ki_xi=0.0, Kd_xi=0.0, xi_ref=3.0, gamma0=0.05)
    ctrl = HierarchicalController(5, s)
    assert isinstance(ctrl.heading, PIDHeading) and ctrl.heading.name == "pid"
    xi = -3.0                                        # xi* - xi = 6 rad: wrapped to 6 - 2 pi
    _, _, _, gamma, _ = ctrl.evaluate(np.zeros(5), np.zeros(5), xi, 1.0)
    assert gamma == pytest.approx(0.05 + HEADING_SIGN * 0.8 * (6.0 - 2 * math.pi), rel=1e-14)
    assert wrap_angle(6.0) == pytest.approx(6.0 - 2 * math.pi)


def test_a_new_heading_law_plugs_into_the_controller():
    s = ControllerSettings()
    ctrl = HierarchicalController(5, s, heading_law=ConstantTurn)
    for _ in range(3):
        evaluated = ctrl.evaluate(np.zeros(5), np.zeros(5), 1.0, 1.0)
        ctrl.advance(np.zeros(5), np.zeros(5), 1.0, 1.0, 0.01, evaluated)
    assert evaluated[3] == 0.2 and ctrl.heading.steps == 3
    state = ctrl.get_state()
    ctrl.reset()
    assert ctrl.heading.steps == 0
    ctrl.set_state(state)
    assert ctrl.heading.steps == 3
    s.outer_loop = False                             # open loop: the law is not asked
    assert ctrl.evaluate(np.zeros(5), np.zeros(5), 1.0, 1.0)[3] == s.gamma0


def test_pid_state_round_trips_exactly():
    pid = PID(Kp=1.0, Ki=0.5, Kd=0.2, T_f=0.01, size=3)
    for e in (np.array([0.1, -0.2, 0.3]), np.array([0.3, 0.1, -0.7])):
        pid.advance(e, 0.01)
    copy = PID(Kp=1.0, Ki=0.5, Kd=0.2, T_f=0.01, size=3)
    copy.set_state(pid.get_state())
    e = np.array([1 / 3, -2 / 7, 0.0])
    np.testing.assert_array_equal(copy.output(e), pid.output(e))


# ----------------------------------------------------------------------------- (c) runners
def test_the_registry_holds_every_supported_tool_with_one_signature():
    assert set(runners.RUNNERS) == {"master", "master-jacobi", "fmpy-container", "fmpy-ssp",
                                    "libcosim", "ecos", "ecos-cli", "omsimulator", "omsimulator-cli",
                                    "c-host"}
    for runner in runners.RUNNERS.values():
        assert runner.step_order in ("gauss-seidel", "jacobi")


def test_a_registered_runner_joins_the_comparison(ssp_path, monkeypatch):
    """A new tool is one function and one register call; the comparison loops over it."""
    from snake_system.runners import registry
    monkeypatch.setattr(registry, "RUNNERS", dict(runners.RUNNERS))     # register() adds there
    monkeypatch.setattr(runners, "RUNNERS", registry.RUNNERS)

    @runners.register("shifted", "the master, 1 m east", "gauss-seidel")
    def run_shifted(package, parameter_set, step_size, stop_time):
        r = runners.RUNNERS["master"].run(package, parameter_set, step_size, stop_time)
        return {**r.columns, "plant.w_x": r["plant.w_x"] + 1.0}

    chosen = [runners.RUNNERS["master"], runners.RUNNERS["shifted"]]
    from studies import cross_tool
    monkeypatch.setattr(cross_tool, "RUNNERS", runners.RUNNERS)
    rows = compare(ssp_path, ("straight_gait",), chosen)
    assert [r["tool"] for r in rows] == ["project master (Gauss-Seidel)", "the master, 1 m east"]
    assert rows[1]["w_x"] == pytest.approx(rows[0]["w_x"] + 1.0, rel=1e-15)
    result = runners.RUNNERS["shifted"].run(ssp_path, "straight_gait", stop_time=1.0)
    assert isinstance(result, runners.RunResult) and result.tool == "shifted"
    assert result["time"][-1] == pytest.approx(1.0)


def test_a_python_ground_law_is_a_build_option_of_the_pythonfmu_flavour_and_not_native(tmp_path):
    """``ground_law="module:Class"`` at build time: the pythonfmu plant runs it (numpy: the
    law has no C version; ``kernel`` reads 0), and the native build refuses it, pointing to the
    pythonfmu flavour. IsotropicViscous (c = 2.5 in every direction) slides a straight snake
    to v0 R(z)^100 after 1 s, R the RK4 factor of z = -2.5 h."""
    import fmpy

    from fmu_framework.build import build_fmu
    from fmu_framework.compiler import NativeBuildError
    from fmu_framework.native_build import build_native_fmu
    from plant_fmu.spec import SPEC
    from ssp import wiring
    law = "tests.test_extension_points:IsotropicViscous"
    fmu = build_fmu(SPEC, tmp_path / "SnakePlant.fmu", 4, wiring.DEFAULT_EXPERIMENT, ground_law=law)
    r = fmpy.simulate_fmu(str(fmu), stop_time=1.0, output_interval=0.01,
                          start_values={"w_x_dot_start": 0.8, "integrator": 0}, output=["w_x_dot", "kernel"])
    z = -2.5 * 0.01
    assert r["w_x_dot"][-1] == pytest.approx(0.8 * (1 + z + z ** 2 / 2 + z ** 3 / 6 + z ** 4 / 24) ** 100, rel=1e-12)
    assert r["kernel"][-1] == 0
    with pytest.raises(NativeBuildError, match="ground_law='tests.test_extension_points:IsotropicViscous' is "
                                               "Python, with no C version; build the pythonfmu flavour"):
        build_native_fmu(SPEC, tmp_path / "native.fmu", 4, wiring.DEFAULT_EXPERIMENT, ground_law=law)


@pytest.mark.parametrize("law,said", [("no_such_module:Law", "No module named 'no_such_module'"),
                                      ("tests.test_extension_points:Nope", "has no attribute 'Nope'"),
                                      ("tests.test_extension_points", "must name a class")])
def test_a_ground_law_that_does_not_import_is_refused_at_build_time(tmp_path, law, said):
    from fmu_framework.build import build_fmu
    from plant_fmu.spec import SPEC
    from ssp import wiring
    with pytest.raises(ValueError, match=f"ground_law={law!r} is invalid: .*{said}"):
        build_fmu(SPEC, tmp_path / "p.fmu", 3, wiring.DEFAULT_EXPERIMENT, ground_law=law)
