"""One loaded description of an archive: read once per content, the only
resolver of names, taken by run, sweep, the runners and the report; never stale."""
from __future__ import annotations

import contextlib
import io
import os
import shutil

import pytest

import cosim.system
from cosim.master import simulate
from cosim.system import cached_system
from snake_cli.main import main


def test_a_run_reads_the_archive_once(ssp_path, tmp_path, monkeypatch):
    archive = tmp_path / "fresh.ssp"                    # a content no cache has seen
    shutil.copy(ssp_path, archive)
    with open(archive, "ab") as f:
        f.write(b"\0" * 16)                             # same entries, other bytes
    reads = []
    real = cosim.system.read_system
    monkeypatch.setattr(cosim.system, "read_system", lambda path: reads.append(path) or real(path))
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["run", str(archive), "--stop", "0.1", "-v", "v_ref=0.5", "--out",
                     str(tmp_path / "r.csv"), "--plot", str(tmp_path / "r.png")]) == 0
    assert len(reads) == 1


def test_a_rebuilt_archive_is_read_again_even_with_the_same_size_and_time(ssp_path, path_ssp, tmp_path):
    archive = tmp_path / "a.ssp"
    shutil.copy(ssp_path, archive)
    first = cached_system(archive)
    stat = archive.stat()
    shutil.copy(path_ssp, archive)                      # rebuilt in place ...
    os.utime(archive, ns=(stat.st_atime_ns, stat.st_mtime_ns))   # ... with the old time
    second = cached_system(archive)
    assert set(first.components) == {"plant", "controller"}
    assert set(second.components) == {"plant", "guidance", "controller"}
    assert second.default_set == "line"


def test_the_description_holds_variables_sets_and_link_count(ssp_path):
    system = cached_system(ssp_path)
    from snake_system.body import links_in_system
    assert links_in_system(system) == 6 and system.default_set == "closed_loop"
    v = system.variables["plant"]["m[2]"]
    assert (v.causality, v.type, v.unit, v.min) == ("parameter", "Real", "kg", 5e-324)   # > 0: the least double
    assert float(system.variables["controller"]["v_ref_in"].start) == 1.0
    assert system.units()["plant.v"] == "m/s"
    assert system.set_values("turning_gait")["controller.gamma0"] == repr(0.17453292519943295)
    assert system.resolve({"alpha": 0.4, "plant.c_n": 2})["controller.alpha"] == 0.4
    with pytest.raises(ValueError, match="'wingspan': no such parameter"):
        system.resolve({"wingspan": 1})


def test_simulate_takes_the_description_or_the_path(ssp_path):
    a = simulate(cached_system(ssp_path), stop_time=0.5)
    b = simulate(ssp_path, stop_time=0.5)
    assert a.dtype.names == b.dtype.names and all((a[n] == b[n]).all() for n in a.dtype.names)
