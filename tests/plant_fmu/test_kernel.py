"""The compiled plant step (plant_fmu/snake_plant/kernel.c) against the numpy model it mirrors.

The kernel evaluates the same equations in double precision but in another order: O(n) sweeps
of the tridiagonal T = D M^-1 D^T and a block-tridiagonal solve of the joint-force system
(Woodbury identity) where numpy forms the dense N, H and F and solves F by LU. Results differ
by round-off times the conditioning of the problem: largest seen 5e-13 relative (n = 48, every
ground law, pegs included), 1e-13 without contacts; the bound 1e-12 is the portability bound.

The peg contact is a stiff penalty law: its force moves by contact_k per metre of a link's
position, so the round-off of the positions (held to 1e-13 relative below) reaches the contact
force outputs amplified by contact_k; those are held to that propagated bound.
"""
from __future__ import annotations

import re
import warnings

import numpy as np
import pytest
from fmpy import simulate_fmu

from controller_fmu.snake_controller.kernel import SOURCE as CONTROLLER_SOURCE
from fmu_framework.build import build_fmu, compile_library
from fmu_framework.compiler import NativeBuildError
from fmu_framework.table import KERNEL_CODES, layout
from plant_fmu.snake_plant import kernel
from plant_fmu.snake_plant.ground import GroundSettings, Patch
from plant_fmu.snake_plant.model import OutputMap, SnakeModel, SnakeParameters
from plant_fmu.snake_plant.variables import TABLE, sizes
from plant_fmu.spec import SPEC
from ssp.wiring import DEFAULT_EXPERIMENT
from tests.helpers import compiled_kernel

TOL = 1e-12
GROUNDS = ("paper", "viscous+coulomb", "coulomb+patches", "pegs", "everything", "slope", "distributed",
           "stick-slip", "snakeskin")


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    from plant_fmu import spec
    return compiled_kernel(tmp_path_factory, kernel, spec)


def random_case(rng, n, ground):
    params = SnakeParameters(m=rng.uniform(0.5, 2, n), l=rng.uniform(0.3, 1.5, n),
                             c_t=rng.uniform(0, 1, n), c_n=rng.uniform(1, 20, n))
    patches = (Patch(-1, 2, -3, 3, 1, 5, 0.3, 0.9), Patch(0, 1, -1, 1, 0.2, 2, 0.0, 0.1))
    pegs = tuple((x, y, 0.2) for x, y in rng.uniform(-3, 3, (20, 2)))
    settings = {"paper": GroundSettings(),
                "viscous+coulomb": GroundSettings(law="viscous+coulomb", mu_t=tuple(rng.uniform(0, .3, n)),
                                                  mu_n=tuple(rng.uniform(0, 1, n))),
                "coulomb+patches": GroundSettings(law="coulomb", mu_t=0.1, mu_n=0.5, patches=patches),
                "pegs": GroundSettings(pegs=pegs, body_radius=0.3),
                "everything": GroundSettings(law="viscous+coulomb", mu_t=0.1, mu_n=0.5,
                                             patches=patches, transition=0.0, pegs=pegs,
                                             body_radius=0.3),
                "slope": GroundSettings(law="viscous+coulomb", mu_t=0.1, mu_n=0.5, slope=0.2,
                                        slope_direction=2.5),
                "distributed": GroundSettings(law="viscous+coulomb", mu_t=0.1, mu_n=0.5, patches=patches,
                                              slope=0.1, coulomb_points=7),
                # a stick band as wide as the random velocities: most components are held
                "stick-slip": GroundSettings(law="viscous+stick-slip", mu_t=0.1, mu_n=0.5,
                                             mu_s_t=tuple(rng.uniform(0.5, 4.0, n)), mu_s_n=4.0,
                                             v_stick=1.0, stick_time=0.5, slope=0.3, slope_direction=1.0,
                                             patches=(Patch(-1, 2, -3, 3, 1, 5, 0.3, 0.9, 0.5, 3.0),)),
                "snakeskin": GroundSettings(law="snakeskin", mu_f=tuple(rng.uniform(0, .2, n)), mu_b=0.3, mu_n=0.5,
                                            patches=(Patch(-1, 2, -3, 3, 1, 5, 0.3, 0.9, mu_f=0.05, mu_b=0.4),),
                                            slope=0.1, coulomb_points=5),
                }[ground]
    model = SnakeModel(params, ground=settings.law_class())
    q = model.initial_state(rng.uniform(-1, 1, n), rng.normal(0, 1, n), rng.normal(0, 1, 2),
                            rng.normal(0, 0.5, 2))
    return model, q, rng.normal(0, 3, n - 1)


#: outputs other than the contact forces (angles, positions, velocities, power), relative
POSITION_TOL = 1e-13


def relative(a, b):
    return np.max(np.abs(a - b)) / np.max(np.abs(b))


def assert_contact_forces_agree(model, out_layout, y_kernel, y_numpy):
    """Contact force outputs within 1e-12 relative plus the link positions' round-off
    (POSITION_TOL of the largest coordinate) times contact_k for each peg in contact."""
    count = y_numpy[out_layout["contact_count"]][0]
    assert y_kernel[out_layout["contact_count"]][0] == count
    k = getattr(model.ground, "k", 0.0)
    extent = max(1.0, np.max(np.abs(y_numpy[out_layout["x"]])), np.max(np.abs(y_numpy[out_layout["y"]])))
    for name in ("contact_force_x", "contact_force_y"):
        a, b = y_kernel[out_layout[name]][0], y_numpy[out_layout[name]][0]
        assert abs(a - b) <= TOL * abs(b) + count * k * POSITION_TOL * extent, (name, a, b)
    for name in ("contact_force_t", "contact_force_n"):    # per link: the same bound, its contacts
        a, b = y_kernel[out_layout[name]], y_numpy[out_layout[name]]
        assert np.all(np.abs(a - b) <= TOL * np.abs(b) + count * k * POSITION_TOL * extent), name
    # where the contacts are: points of the links' axes, with the links' positions' round-off
    a, b = y_kernel[out_layout["contact_position"]], y_numpy[out_layout["contact_position"]]
    assert np.all(np.abs(a - b) <= POSITION_TOL * extent), "contact_position"


@pytest.mark.parametrize("n", [2, 6, 13, 48])
@pytest.mark.parametrize("ground", GROUNDS)
def test_kernel_equals_numpy_model_on_random_states(lib, n, ground):
    """Right-hand side, an RK4 step of 1 ms in 2 sub-steps (inside the stable range of the
    stiff peg contact, omega dt ~ 0.05) and every output, at 5 random states each."""
    rng = np.random.default_rng(n * 100 + GROUNDS.index(ground))
    out_layout = layout(TABLE, sizes(n), "output")
    size = max(s.stop for s in out_layout.values())
    contacts = 0
    for _ in range(5):
        model, q, u = random_case(rng, n, ground)
        plant = kernel.CompiledPlant(lib, model, out_layout, u)
        assert relative(plant.rhs(q), model.rhs(q, u)) < TOL
        assert relative(plant.step(q, u, 1e-3, 2), model.step(q, u, 1e-3, 2)) < TOL
        y_numpy, y_kernel = np.zeros(size), np.zeros(size)
        OutputMap(model, out_layout).fill(y_numpy, q, u)
        plant.fill(y_kernel, q, u)
        smooth = [k for k in out_layout if not k.startswith("contact_")]
        for name in smooth:
            a, b = y_kernel[out_layout[name]], y_numpy[out_layout[name]]
            assert np.allclose(a, b, rtol=0.0, atol=POSITION_TOL * max(1.0, np.max(np.abs(b)))), name
        assert_contact_forces_agree(model, out_layout, y_kernel, y_numpy)
        contacts += y_numpy[out_layout["contact_count"]][0]
    if ground in ("pegs", "everything"):
        assert contacts > 0          # the peg branch was exercised


def test_kernel_reports_a_lost_mass_matrix_as_nan(lib):
    model, q, u = random_case(np.random.default_rng(0), 6, "paper")
    q[0] = np.nan
    plant = kernel.CompiledPlant(lib, model, layout(TABLE, sizes(6), "output"), u)
    assert np.isnan(plant.step(q, u, 0.01)).all()
    assert plant.checked_step(q, u, 0.01)[1] is False


def test_kernel_and_numpy_steps_say_when_the_state_overflows(lib):
    """A state whose step overflows (theta_dot^2 beyond the largest double) is reported as not
    finite by both checked steps, without a numpy warning."""
    model, q, u = random_case(np.random.default_rng(2), 6, "paper")
    q[model.i_theta_dot] = 1e200
    out_layout = layout(TABLE, sizes(6), "output")
    compiled = kernel.CompiledPlant(lib, model, out_layout, u)
    numpy_advance = kernel.NumpyPlant(model, OutputMap(model, out_layout)).advance
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for advance in (compiled.advance, numpy_advance):
            y = np.full(max(s.stop for s in out_layout.values()), 7.0)
            q_next, finite = advance(q, u, 0.01, 1, y)
            assert not finite and not np.all(np.isfinite(q_next))
            assert np.all(y == 7.0)            # outputs untouched: the FMU keeps the last good ones
        assert compiled.checked_step(model.initial_state(), u, 0.01)[1] is True


def test_missing_library_falls_back_to_numpy_with_the_reason(tmp_path):
    model, _, u = random_case(np.random.default_rng(1), 6, "paper")
    out_layout = layout(TABLE, sizes(6), "output")
    plant, reason = kernel.select_plant(model, OutputMap(model, out_layout), out_layout, u,
                                        folder=tmp_path)
    assert plant.name == "numpy" and kernel.LIBRARY in reason
    size = max(s.stop for s in out_layout.values())
    q, y, y_expected = model.initial_state(), np.zeros(size), np.zeros(size)
    q_next, finite = plant.advance(q, u, 0.01, 1, y)
    assert finite and np.array_equal(q_next, model.step(q, u, 0.01))
    OutputMap(model, out_layout).fill(y_expected, q_next, u)
    assert np.array_equal(y, y_expected)
    (tmp_path / kernel.LIBRARY).write_bytes(b"not a shared library")
    assert "does not load" in kernel.select_plant(model, OutputMap(model, out_layout), out_layout,
                                                  u, folder=tmp_path)[1]
    other = tmp_path / "other"                      # a library, but without the plant's functions
    other.mkdir()
    from controller_fmu.spec import kernel_headers
    compile_library(CONTROLLER_SOURCE, other / kernel.LIBRARY, headers=kernel_headers())
    reason = kernel.select_plant(model, OutputMap(model, out_layout), out_layout, u, folder=other)[1]
    assert "does not load" in reason and "snake_" in reason


def test_build_without_a_compiler_ships_the_numpy_model(tmp_path, monkeypatch):
    """kernel="auto" with no compiler: a warning, no library in the FMU, the FMU says numpy;
    kernel="c" refuses to build."""
    monkeypatch.setenv("CC", "no-such-compiler")
    with pytest.warns(UserWarning, match="no C compiler"):
        plant = build_fmu(SPEC, tmp_path / "auto.fmu", 3, DEFAULT_EXPERIMENT, kernel="auto")
    logs = []
    r = simulate_fmu(plant, stop_time=0.02, output=["kernel", "theta[1]"],
                     debug_logging=True, logger=lambda *a: logs.append(a[-1].decode()))
    assert r["kernel"][-1] == KERNEL_CODES["numpy"]
    assert any("plant step: numpy model" in m and "no C compiler" in m for m in logs), logs
    with pytest.raises(NativeBuildError, match="no-such-compiler"):
        build_fmu(SPEC, tmp_path / "c.fmu", 3, DEFAULT_EXPERIMENT, kernel="c")


def test_the_packed_layout_is_declared_once():
    """kernel.c reads the packed scalars through the enum the build generates from
    kernel.PACKED_SCALARS (no offset written by hand), and pack() writes them in that order."""
    source = kernel.SOURCE.read_text()
    assert '#include "kernel_layout.h"' in source and "#define HEADER" not in source
    assert not re.search(r"[^a-z_]p(arams)?\[[0-9]", source)            # no numeric offset
    from plant_fmu.spec import kernel_headers
    header = kernel_headers()["kernel_layout.h"]
    assert ("enum { " + ", ".join(f"P_{n.upper()}" for n in kernel.PACKED_SCALARS) + ", HEADER };\n") in header
    # the Gauss-Legendre tables kernel.c sums with are numpy's numbers, row q - 1 for q points
    from plant_fmu.snake_plant.ground import gauss_legendre
    nodes = re.search(r"#define GAUSS_NODES \{(.*?)\}\n", header, re.S).group(1)
    rows = re.findall(r"\{([^{}]*)\}", nodes)
    assert [float(x) for x in rows[4].split(",")][:5] == list(gauss_legendre(5)[0])
    model, _, _ = random_case(np.random.default_rng(3), 5, "pegs")
    packed = kernel.pack(model)
    at = {name: i for i, name in enumerate(kernel.PACKED_SCALARS)}
    assert packed[at["n"]] == 5 and packed[at["mass"]] == model.mass
    assert packed[at["contact_k"]] == model.ground.k and packed[at["v_eps"]] == model.ground.v_eps
