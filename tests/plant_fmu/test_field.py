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


@pytest.mark.parametrize("values,said", [
    (dict(radius=0.0), "field_r=0.0 is invalid: a field's pegs need a radius > 0"),
    (dict(radius=-1.0), "field_r=-1.0 is invalid"),
    (dict(spacing=0.3, radius=0.2), "field_spacing=0.3 is invalid with field_r=0.2"),
    (dict(x_max=-20.0), "field region x [-20.0, -20.0], y [-10.0, 10.0] is invalid: it is empty"),
    (dict(y_min=11.0), "is invalid: it is empty"),
    (dict(spacing=0.5), "is too dense: its grid has more than 4096 cells"),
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
def test_the_field_set_on_the_plant_gives_both_flavours_the_same_run(built):
    """peg_field with the seed-1 field instead of its lattice, 10 s: the snake touches pegs, and
    every plant output of the native and the pythonfmu flavour agree to 1e-12 of its scale
    (one peg placed otherwise would change the contact forces by their whole size); the field
    covers the body's start, which the plant would refuse for a peg set by hand, so the
    overlapping pegs were left out alike."""
    from cosim.master import simulate
    runs = [simulate(built[key], "peg_field", start_values=FIELD_VALUES, stop_time=10.0)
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
