"""The compiled controller step (controller_fmu/snake_controller/kernel.c) against the numpy
controller it mirrors.

kernel.c evaluates the expressions of controller.py, pid.py, gait.py and heading.py in the
same order, with the C library's sin and cos (which numpy's float64 sin and cos call on this
platform): its outputs and states equal the numpy controller's bit for bit here. The bound
1e-12 relative is the portability bound, so that a numpy with its own sin stays within it.
"""
from __future__ import annotations

import dataclasses

import fmpy
import numpy as np
import pytest

from controller_fmu.snake_controller import kernel
from controller_fmu.snake_controller.controller import ControllerSettings, HierarchicalController
from controller_fmu.snake_controller.heading import PIDHeading
from controller_fmu.snake_controller.variables import TABLE, sizes
from controller_fmu.spec import layout_header
from fmu_framework.table import KERNEL_CODES, layout
from tests.helpers import compiled_kernel

TOL = 1e-12


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    from controller_fmu import spec
    return compiled_kernel(tmp_path_factory, kernel, spec)


def random_settings(rng, outer_loop, gait_mode=0) -> ControllerSettings:
    """Random gains, gait and set-points; with ``gait_mode`` 1 the contact gait with random
    reflex and jam settings (jams short enough to start and end within a test's 40 steps)."""
    gains = {name: float(rng.uniform(0, 40)) for name in ControllerSettings.names()
             if name[:2] in ("Kp", "Ki", "Kd")}
    contact = dict(link_length=rng.uniform(0.5, 3), contact_relief=rng.uniform(0, 0.05),
                   contact_force_limit=rng.uniform(0, 60), reflex_max=rng.uniform(0, 1.5),
                   jam_speed=rng.uniform(0, 1), jam_time=rng.uniform(0.01, 0.2),
                   jam_offset=rng.uniform(-0.5, 0.5), jam_turn_time=rng.uniform(0, 0.3),
                   phase_following=bool(rng.integers(0, 2)))
    return ControllerSettings(alpha=rng.uniform(0, 1), beta=rng.uniform(0, 2), omega0=rng.uniform(0, 5),
                              gamma0=rng.uniform(-0.3, 0.3), v_ref=rng.uniform(0, 2),
                              xi_ref=rng.uniform(-4, 4), T_f=float(rng.choice([0.0, 0.01, 0.3])),
                              outer_loop=outer_loop, gait_mode=gait_mode, **gains, **contact)


def pair(lib, k, settings):
    """(numpy step, compiled step, their output arrays, the shared input arrays)."""
    out_layout = layout(TABLE, sizes(k), "output")
    size = max(s.stop for s in out_layout.values())
    phi, phi_dot, contact = np.zeros(k), np.zeros(k), (np.zeros(k + 1), np.zeros(k + 1))
    y_numpy, y_kernel = np.zeros(size), np.zeros(size)
    numpy_step = kernel.NumpyController(HierarchicalController(k, settings), out_layout, y_numpy,
                                        phi, phi_dot, contact)
    compiled = kernel.CompiledController(lib, k, dataclasses.replace(settings), out_layout,
                                         y_kernel, phi, phi_dot, contact)
    return numpy_step, compiled, y_numpy, y_kernel, phi, phi_dot, contact


def flat(state) -> np.ndarray:
    """Every number of a controller state (None as NaN), in a fixed order."""
    values = [state["phase"], *state["inner"]["integral"], *state["jam"].values()]
    for loop in ("speed", "heading"):
        values += [np.nan if state[loop][key] is None else state[loop][key]
                   for key in ("integral", "derivative", "previous_error", "last_h")]
    return np.array(values, dtype=float)


def assert_close(a, b):
    scale = max(np.nanmax(np.abs(b)), 1e-300)
    assert np.array_equal(np.isnan(a), np.isnan(b))
    assert np.nanmax(np.abs(a - b)) <= TOL * scale


@pytest.mark.parametrize("k", [1, 5, 47])
@pytest.mark.parametrize("outer_loop", [True, False])
@pytest.mark.parametrize("gait_mode", [0, 1])
def test_kernel_equals_numpy_controller_over_random_samples(lib, k, outer_loop, gait_mode):
    """40 samples of random inputs (headings over several turns, so the wrap is exercised; for
    the contact gait contact forces on a random half of the links, none on the others, and
    speeds around its jam speed, so that jams start and end) and steps: the outputs at each
    sample and the state after each step."""
    rng = np.random.default_rng(10 * k + outer_loop + 1000 * gait_mode)
    settings = random_settings(rng, outer_loop, gait_mode)
    numpy_step, compiled, y_numpy, y_kernel, phi, phi_dot, contact = pair(lib, k, settings)
    jams = 0.0
    for _ in range(40):
        phi[:] = rng.uniform(-1, 1, k)
        phi_dot[:] = rng.uniform(-3, 3, k)
        for force in contact:
            force[:] = rng.uniform(-80, 80, k + 1) * (rng.uniform(size=k + 1) < 0.5)
        xi, v, h = rng.uniform(-20, 20), rng.uniform(-1, 2), rng.uniform(1e-3, 0.05)
        for step in (numpy_step, compiled):
            step.evaluate(xi, v)
        assert_close(y_kernel, y_numpy)
        for step in (numpy_step, compiled):
            step.advance(h)
        assert_close(flat(compiled.get_state()), flat(numpy_step.get_state()))
        jams = compiled.get_state()["jam"]["jams"]
    assert (jams > 0) == (gait_mode == 1)       # the jam resolution was exercised


def test_states_carry_over_between_the_two(lib):
    """A state taken from one continues in the other as in itself (one state format)."""
    rng = np.random.default_rng(3)
    numpy_step, compiled, y_numpy, y_kernel, phi, phi_dot, _ = pair(lib, 5, random_settings(rng, True, 1))
    for step in (numpy_step, compiled):
        for _ in range(3):
            step.evaluate(0.4, 0.7)
            step.advance(0.01)
    numpy_step.set_state(compiled.get_state())
    compiled.set_state(numpy_step.get_state())
    for step in (numpy_step, compiled):
        step.evaluate(0.5, 0.6)
    assert_close(y_kernel, y_numpy)
    compiled.reset()
    assert not flat(compiled.get_state())[~np.isnan(flat(compiled.get_state()))].any()


def test_without_the_library_or_with_another_heading_law_the_numpy_controller_runs(tmp_path, lib):
    out_layout = layout(TABLE, sizes(3), "output")
    y = np.zeros(max(s.stop for s in out_layout.values()))

    class OtherHeading(PIDHeading):
        name = "other"
    for controller, folder, expected in (
            (HierarchicalController(3), tmp_path, kernel.LIBRARY + " is not in the FMU"),
            (HierarchicalController(3, heading_law=OtherHeading), None, "OtherHeading has no C version")):
        step, reason = kernel.select_controller(controller, out_layout, y, np.zeros(3), np.zeros(3),
                                                (np.zeros(4), np.zeros(4)), folder=folder)
        assert step.name == "numpy" and expected in reason


def test_the_fmu_says_which_step_it_runs(built, numpy_built):
    """The read-only ``kernel`` and the log of the pythonfmu flavour: 1 and "compiled C kernel"
    in the default build, 0 and "numpy model (... built with kernel=numpy)" where the numpy
    controller was forced; same u."""
    runs = []
    for fmu, code, said in ((built["pythonfmu_controller"], KERNEL_CODES["c"],
                             "controller step: compiled C kernel"),
                            (numpy_built["controller"], KERNEL_CODES["numpy"],
                             "controller step: numpy model (libsnake_controller.so is not in the "
                             "FMU: built with kernel=numpy)")):
        logs = []
        r = fmpy.simulate_fmu(str(fmu), stop_time=0.5, output=["kernel", "u[1]", "omega"],
                              start_values={"v": 0.3, "phi[2]": 0.1}, debug_logging=True,
                              logger=lambda *a, logs=logs: logs.append(a[-1].decode()))
        assert r["kernel"][-1] == code
        assert any(said in m for m in logs), logs
        runs.append(r)
    for name in ("u[1]", "omega"):
        assert_close(runs[0][name], runs[1][name])


def test_the_settings_layout_comes_from_the_variable_table():
    """The packed settings are the table's controller parameters that are ControllerSettings
    fields, in table order; kernel.c indexes them through the generated enum."""
    from dataclasses import fields

    from controller_fmu.snake_controller.controller import ControllerSettings
    from controller_fmu.snake_controller.variables import TABLE
    table_order = [row.name for row in TABLE if row.causality == "parameter"]
    assert set(kernel.SETTINGS) == {f.name for f in fields(ControllerSettings)}
    assert list(kernel.SETTINGS) == [n for n in table_order if n in kernel.SETTINGS]
    assert '#include "kernel_layout.h"' in kernel.SOURCE.read_text()
    assert "enum { ALPHA, BETA" in layout_header()
    assert ("CURVATURE_PER_GAMMA, GAIT_MODE, LINK_LENGTH, CONTACT_RELIEF, CONTACT_FORCE_LIMIT, "
            "REFLEX_MAX, JAM_SPEED, JAM_TIME, JAM_OFFSET, JAM_TURN_TIME, PHASE_FOLLOWING, SETTINGS };\n"
            "#define SETTING_ROWS(X) X(ALPHA) X(BETA)") in layout_header()
