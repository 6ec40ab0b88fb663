"""Seeded Poisson-disc peg fields: field.py and field.c make the same pegs
from a seed, peg by peg, bit for bit; the field is a Poisson-disc sample (every two centres at
least the spacing apart, every peg inside the region) and maximal (no point of the region is
farther than twice the spacing from a peg: Bridson's stopping rule); a refused field is named."""
from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from plant_fmu.snake_plant import field
from plant_fmu.snake_plant.errors import ModelInputError

STUDY = dict(spacing=2.0, x_min=-20.0, x_max=40.0, y_min=-10.0, y_max=10.0)


@pytest.fixture(scope="module")
def c_field():
    """field.c compiled alone (the compile cache) and loaded through ctypes."""
    from fmu_framework.compiler import compile_c, source_files
    from plant_fmu import spec
    here = spec.HERE / "snake_plant"
    files = source_files(here / "field.c", here / "field.h", **spec.kernel_headers())
    lib = ctypes.CDLL(str(compile_c(files, ["field.c"], "field", "kernel")))
    lib.poisson_disc.restype = ctypes.c_int
    lib.poisson_disc.argtypes = [ctypes.c_uint64] + [ctypes.c_double] * 5 + [ctypes.POINTER(ctypes.c_double)]
    lib.turn_points.restype = None
    lib.turn_points.argtypes = [ctypes.POINTER(ctypes.c_double), ctypes.c_int, ctypes.c_double]
    return lib


def c_points(lib, seed, spacing, x_min, x_max, y_min, y_max):
    gx, gy = field.field_cells(spacing, x_min, x_max, y_min, y_max)
    out = (ctypes.c_double * (2 * gx * gy))()
    count = lib.poisson_disc(seed, spacing, x_min, x_max, y_min, y_max, out)
    return [(out[2 * k], out[2 * k + 1]) for k in range(count)]


@pytest.mark.parametrize("seed", range(1, 11))
def test_both_flavours_make_the_study_fields_peg_by_peg(c_field, seed):
    python = field.poisson_disc(seed, **STUDY)
    assert c_points(c_field, seed, **STUDY) == python
    assert 150 <= len(python) <= 250               # about 0.6 of the hexagonal packing's 346


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2 ** 64 - 1), spacing=st.floats(0.3, 5.0),
       x=st.floats(-50, 50), y=st.floats(-50, 50), across=st.floats(4.0, 12.0), along=st.floats(4.0, 12.0))
def test_any_field_is_the_same_in_c_and_a_maximal_poisson_disc_sample(c_field, seed, spacing, x, y, across, along):
    """Regions of 4 to 12 spacings a side (in a strip narrower than the annulus, Bridson's
    candidates miss the strip and it stops early: not a field to walk among)."""
    w, h = across * spacing, along * spacing
    region = dict(spacing=spacing, x_min=x, x_max=x + w, y_min=y, y_max=y + h)
    gx, gy = field.field_cells(**region)
    if gx * gy > field.MAX_FIELD_CELLS:
        return
    points = field.poisson_disc(seed, **region)
    assert c_points(c_field, seed, **region) == points
    p = np.array(points)
    assert np.all((p[:, 0] >= x) & (p[:, 0] <= x + w) & (p[:, 1] >= y) & (p[:, 1] <= y + h))
    d = np.hypot(p[:, None, 0] - p[None, :, 0], p[:, None, 1] - p[None, :, 1]) + np.eye(len(p)) * 1e9
    assert d.min() >= spacing
    probe = np.random.default_rng(seed % 2 ** 32).uniform((x, y), (x + w, y + h), (200, 2))
    gaps = np.min(np.hypot(probe[:, None, 0] - p[None, :, 0], probe[:, None, 1] - p[None, :, 1]), axis=1)
    assert gaps.max() <= 2.0 * spacing              # saturated: no disc of radius 2 d left empty


@settings(max_examples=300, deadline=None)
@given(angle=st.floats(-math.pi, math.pi))
def test_the_fields_cosine_and_sine_are_within_1e_15_of_the_c_librarys(angle):
    """field.cos_sin (+, -, *, / alone) against math.cos, math.sin: the Taylor remainder of
    angle / 16 (below 1e-19) and the round-off of four doublings (16 x 1e-16)."""
    c, s = field.cos_sin(angle)
    assert abs(c - math.cos(angle)) <= 2e-15 and abs(s - math.sin(angle)) <= 2e-15
    assert abs(c * c + s * s - 1.0) <= 4e-15


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(1, 2 ** 32), angle=st.floats(-math.pi, math.pi))
def test_a_turned_field_is_the_same_in_c_bit_for_bit_and_the_field_turned(c_field, seed, angle):
    """The study's region turned by any angle: field.c's pegs are field.py's bit for bit, and
    each is the unturned peg turned about the origin (its distance from it kept)."""
    flat = field.poisson_disc(seed, **STUDY)
    pegs = field.field(seed, STUDY["spacing"], STUDY["x_min"], STUDY["x_max"], STUDY["y_min"], STUDY["y_max"],
                       0.2, angle)
    out = (ctypes.c_double * (2 * len(flat)))(*[u for p in flat for u in p])
    c_field.turn_points(out, len(flat), angle)
    assert [(out[2 * k], out[2 * k + 1]) for k in range(len(flat))] == [(x, y) for x, y, _ in pegs]
    for (x, y), (u, v, r) in zip(flat, pegs):
        assert math.hypot(u, v) == pytest.approx(math.hypot(x, y), rel=1e-14, abs=1e-14) and r == 0.2
        assert u == pytest.approx(x * math.cos(angle) - y * math.sin(angle), abs=1e-13)


def test_a_field_of_angle_0_is_the_unturned_field():
    flat = field.poisson_disc(3, **STUDY)
    assert field.field(3, STUDY["spacing"], STUDY["x_min"], STUDY["x_max"], STUDY["y_min"], STUDY["y_max"],
                       0.2, 0.0) == [(x, y, 0.2) for x, y in flat]


@pytest.mark.parametrize("values,said", [
    (dict(radius=0.0), "field_r=0.0 is invalid: a field's pegs need a radius > 0"),
    (dict(radius=-1.0), "field_r=-1.0 is invalid"),
    (dict(spacing=0.3, radius=0.2), "field_spacing=0.3 is invalid with field_r=0.2"),
    (dict(x_max=-20.0), "field region x [-20.0, -20.0], y [-10.0, 10.0] is invalid: it is empty"),
    (dict(y_min=11.0), "is invalid: it is empty"),
    (dict(spacing=0.5), "is too dense: its grid has more than 4096 cells"),
    (dict(spacing=21.0), "field_spacing=21.0 is invalid over x [-20.0, 40.0], y [-10.0, 10.0]: the region must "
                         "be at least one spacing wide and long"),
    (dict(spacing=math.inf), "field_spacing=inf is invalid"),
    (dict(seed=-1), "field_seed=-1 is invalid: a seed is a whole number >= 0"),
])
def test_a_field_that_cannot_be_made_is_refused_from_the_arithmetic_naming_the_value(values, said):
    args = dict(seed=1, radius=0.2, **STUDY)
    args.update(values)
    with pytest.raises(ModelInputError, match=None) as caught:
        field.field(args["seed"], args["spacing"], args["x_min"], args["x_max"], args["y_min"], args["y_max"],
                    args["radius"])
    assert said in str(caught.value)


FIELD_VALUES = {"plant.lattice_spacing": 0.0, "plant.field_spacing": 2.0, "plant.field_r": 0.2,
                "plant.field_seed": 1, "plant.field_x_min": -20.0, "plant.field_x_max": 40.0,
                "plant.field_y_min": -10.0, "plant.field_y_max": 10.0}


@pytest.mark.slow
@pytest.mark.parametrize("angle", [0.0, 2.2])
def test_the_field_set_on_the_plant_gives_both_flavours_the_same_run(built, angle):
    """peg_field with the seed-1 field (turned by ``angle``) instead of its lattice, 10 s: the snake touches pegs, and
    every plant output of the native and the pythonfmu flavour agree to 1e-12 of its scale
    (one peg placed otherwise would change the contact forces by their whole size); the field
    covers the body's start, which the plant would refuse for a peg set by hand, so the
    overlapping pegs were left out alike."""
    from cosim.master import simulate
    values = {**FIELD_VALUES, "plant.field_angle": angle}
    runs = [simulate(built[key], "peg_field", start_values=values, stop_time=10.0)
            for key in ("ssp", "pythonfmu_ssp")]
    assert np.max(runs[0]["plant.contact_count"]) >= 1
    for name in runs[0].dtype.names:
        if name.startswith("plant."):
            a, b = runs[0][name], runs[1][name]
            assert np.max(np.abs(a - b)) <= 1e-12 * max(np.max(np.abs(b)), 1e-300), name


@pytest.mark.parametrize("flavour", ["plant", "pythonfmu_plant"])
@pytest.mark.parametrize("values,said", [
    ({"field_spacing": 2.0, "field_r": 0.0}, "field_r=0.0 is invalid"),
    ({"field_spacing": 0.3, "field_r": 0.2}, "field_spacing=0.3 is invalid with field_r=0.2"),
    ({"field_spacing": 2.0, "field_r": 0.2, "field_x_max": 0.0, "field_y_max": 5.0}, "it is empty"),
    ({"field_spacing": 2.0, "field_r": 0.2, "field_x_max": 30.0, "field_y_max": 1.5},
     "the region must be at least one spacing wide and long"),
    ({"field_spacing": 0.5, "field_r": 0.2, "field_x_min": -100.0, "field_x_max": 100.0, "field_y_max": 5.0},
     "is too dense"),
])
def test_a_field_the_plant_cannot_make_is_an_fmi_error_in_both_flavours(built, flavour, values, said):
    """The words of field.py's check in both flavours, from fmi2ExitInitializationMode."""
    import tempfile

    from cosim.instance import FmuInstance
    inst = FmuInstance("plant", built[flavour], tempfile.mkdtemp())
    s, vr = inst.fmu, {n: v.valueReference for n, v in inst.variables.items()}
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    for name, value in values.items():
        s.setReal([vr[name]], [value])
    with pytest.raises(Exception, match="status 3"):
        s.exitInitializationMode()
    assert said in inst.messages[-1][1], inst.messages
    inst.close()
