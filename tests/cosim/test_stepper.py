"""The master's stepping loop in C (cosim.stepper) against its Python loop: for systems of
native FMUs the two must give the same rows bit for bit, and fail the same way."""
from __future__ import annotations

import shutil

import numpy as np
import pytest

from cosim import loop, stepper
from cosim.master import SimulationError, release_loaded, simulate
from cosim.system import as_system


@pytest.fixture(scope="module")
def native(built):
    if built["flavour"] != "native":
        pytest.skip("no native build here (no C compiler)")
    return built


def both_loops(monkeypatch, run):
    """(run() with the C loop, run() with the Python loop), each on freshly loaded FMUs."""
    release_loaded()
    with_c = run()
    monkeypatch.setenv("COSIM_PYTHON_LOOP", "1")
    release_loaded()
    with_python = run()
    monkeypatch.delenv("COSIM_PYTHON_LOOP")
    release_loaded()
    return with_c, with_python


def test_the_c_loop_builds_and_steps_native_systems(native, monkeypatch):
    """Where a C compiler works the loop is built, and the master uses it for native FMUs (a
    broken stepper.c must not pass unseen as the Python fallback)."""
    assert shutil.which("cc") is not None and stepper.library() is not None
    used = []
    original = loop.native_loop
    monkeypatch.setattr(loop, "native_loop", lambda *a: used.append(original(*a)) or used[-1])
    simulate(native["ssp"], "closed_loop", stop_time=0.1)
    simulate(native["pythonfmu_ssp"], "closed_loop", stop_time=0.1)
    assert isinstance(used[0], stepper.NativeLoop) and used[1] is None   # pythonfmu: Python loop


@pytest.mark.slow
@pytest.mark.parametrize("archive", ["ssp", "path_following_ssp"])
def test_every_set_gives_the_python_loops_rows_bit_for_bit(native, monkeypatch, archive):
    for pset in as_system(native[archive]).parameter_set_names:
        a, b = both_loops(monkeypatch, lambda pset=pset: simulate(native[archive], pset, stop_time=5.0))
        assert a.dtype.names == b.dtype.names
        for name in a.dtype.names:
            assert np.array_equal(a[name], b[name]), (pset, name)


def test_a_blow_up_is_reported_as_the_python_loop_reports_it(native, monkeypatch):
    """The same message, component, time and rows computed so far."""
    def run():
        with pytest.raises(SimulationError) as info:
            simulate(native["ssp"], "closed_loop", start_values={"controller.Kp_phi": 1e9})
        return info.value
    a, b = both_loops(monkeypatch, run)
    assert str(a) == str(b) and a.component == b.component == "plant" and a.time == b.time
    assert len(a.partial) == len(b.partial) > 0
    for name in a.partial.dtype.names:
        assert np.array_equal(a.partial[name], b.partial[name])


def test_a_wall_time_limit_stops_the_c_loop_between_chunks(native):
    """time_limit = 0: the first check after a chunk stops the run, keeping its rows."""
    with pytest.raises(SimulationError, match="wall-time limit reached") as info:
        simulate(native["ssp"], "peg_field", time_limit=1e-9, stop_time=20.0)
    assert info.value.timed_out and 0 < len(info.value.partial) <= stepper.CHUNK + 1
