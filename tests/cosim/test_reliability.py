"""Reliability: a corrupted or inconsistent system.ssp, numerical blow-up, interrupted runs and
threaded foreign masters each end in a clear error (or identical results), never a crash, a
hang or NaN outputs without an error. (More bad inputs: tests/*/test_fmu.py, test_cli.py.)"""
from __future__ import annotations

import re
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cosim.master import SimulationError, simulate
from cosim.results import read_csv
from snake_system import runners
from tests.helpers import FLAVOURS, flavour_build

pytestmark = pytest.mark.slow


def mutate(src, dst, edits=None, drop=()):
    """Copy an SSP archive, replacing entries by edits[name](bytes) -> bytes, dropping others."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            if item.filename in drop:
                continue
            data = zin.read(item.filename)
            if edits and item.filename in edits:
                data = edits[item.filename](data)
            zout.writestr(item, data)
    return dst


def sub(old, new):
    return lambda data: data.replace(old.encode(), new.encode(), 1)


SSD, CTRL_SSV = "SystemStructure.ssd", "resources/closed_loop_controller.ssv"
EXTRA_PARAM = '<ssv:Parameter name="{name}"><ssv:{typ} value="{value}"/></ssv:Parameter></ssv:Parameters>'


@pytest.mark.parametrize("edits,drop,message", [
    ({CTRL_SSV: sub("</ssv:Parameters>", EXTRA_PARAM.format(name="Kp_nope", typ="Real", value="1"))},
     (), "controller.Kp_nope: SnakeController has no variable 'Kp_nope'"),
    ({CTRL_SSV: sub("</ssv:Parameters>", EXTRA_PARAM.format(name="outer_loop", typ="Real", value="0.5"))},
     (), "outer_loop=0.5 is not a Boolean"),
    ({CTRL_SSV: sub("</ssv:Parameters>", EXTRA_PARAM.format(name="v_ref", typ="Real", value="INF"))},
     (), "v_ref=inf is invalid: it must be finite"),
    ({CTRL_SSV: sub("</ssv:Parameters>", EXTRA_PARAM.format(name="xi_ref", typ="Real", value="NaN"))},
     (), "xi_ref=nan is invalid: it must be finite"),
    ({CTRL_SSV: sub("</ssv:Parameters>", EXTRA_PARAM.format(name="v_ref", typ="Real", value="fast"))},
     (), "resources/closed_loop_controller.ssv is not a valid SSP parameter set"),
    ({}, ("resources/SnakeController.fmu",),
     "component 'controller': its FMU 'resources/SnakeController.fmu' is missing"),
    ({"resources/SnakePlant.fmu": lambda d: d[: len(d) // 3]}, (),
     "component 'plant': cannot load its FMU 'resources/SnakePlant.fmu'"),
    ({SSD: lambda d: re.sub(rb'<ssd:Connection startElement="controller" startConnector="u\[3\]"[^>]*/>', b"", d)},
     (), "input connector plant.u[3] is not connected"),
    ({SSD: sub('endConnector="u[3]"', 'endConnector="u[9]"')},
     (), "'plant' declares no input connector 'u[9]'"),
    ({SSD: sub('startElement="plant" startConnector="xi"', 'startElement="robot" startConnector="xi"')},
     (), "no component 'robot'"),
    ({}, (SSD,), "has no SystemStructure.ssd at its root"),
    ({SSD: sub("<ssd:System ", "<ssd:Sistem ")}, (),
     "SystemStructure.ssd is not well-formed XML: Opening and ending tag mismatch"),
])
def test_broken_archives_give_a_clear_error(ssp_path, tmp_path, edits, drop, message):
    bad = mutate(ssp_path, tmp_path / "bad.ssp", edits, drop)
    with pytest.raises((ValueError, SimulationError)) as info:
        simulate(bad, "closed_loop", stop_time=0.1)
    assert message in str(info.value)
    proc = subprocess.run([sys.executable, "-m", "ssp", "run", str(bad), "--stop", "0.1"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and proc.stderr.startswith("error: ")


def test_truncated_archive(ssp_path, tmp_path):
    bad = tmp_path / "half.ssp"
    bad.write_bytes(Path(ssp_path).read_bytes()[:50000])
    with pytest.raises(ValueError, match="not an SSP archive|SystemStructure"):
        simulate(bad)


@pytest.mark.parametrize("gain", ["Kp_phi=1e9", "Kd_phi=1e7", "Kp_v=1e12"])
def test_numerical_blow_up_is_reported_with_component_time_and_state(ssp_path, tmp_path, gain):
    """Absurd gains make the sampled loop diverge: the plant refuses the step (the native FMU
    with fmi2Error, the pythonfmu one with fmi2Discard) naming the state that overflowed; the
    master reports component and time and keeps the rows computed so far; the CLI writes them
    to <out>.partial.csv."""
    name, value = gain.split("=")
    with pytest.raises(SimulationError) as info:
        simulate(ssp_path, "closed_loop", start_values={f"controller.{name}": float(value)})
    exc = info.value
    assert exc.component == "plant" and exc.time is not None and 0 < exc.time < 20
    # either the state overflows in doStep, or u . phi_dot overflows once u is set (the plant
    # computes the power when it is next read or stepped)
    assert re.search(r"plant at t=\S+: (fmi2DoStep failed \((discard|error)\): \[plant\] numerical "
                     r"blow-up: state (theta|theta_dot|w_x|w_y)\S*=|(setting inputs|fmi2GetReal)"
                     r"( failed \(error\))?: \[plant\] numerical blow-up: power=)", str(exc)), str(exc)
    assert len(exc.partial) >= 1 and np.all(np.isfinite(exc.partial["plant.w_x"]))
    # complete rows only: up to the last communication point before the failing one
    assert exc.time - 0.01 - 1e-12 <= exc.partial["time"][-1] <= exc.time
    out = tmp_path / "r.csv"
    proc = subprocess.run([sys.executable, "-m", "ssp", "run", str(ssp_path), "-v",
                           f"controller.{gain}", "--out", str(out)], capture_output=True, text=True)
    assert proc.returncode == 2 and "numerical blow-up" in proc.stderr
    kept = read_csv(tmp_path / "r.partial.csv")
    assert len(kept) == len(exc.partial) and not out.exists()


def test_killed_run_leaves_no_half_written_csv(ssp_path, tmp_path):
    """SIGKILL in the middle of a run: the CSV is written only complete (temp file + rename)."""
    out = tmp_path / "r.csv"
    # peg_field: 2000 s of it take well over the 2 s before the kill, also with native FMUs
    proc = subprocess.Popen([sys.executable, "-m", "ssp", "run", str(ssp_path), "--set", "peg_field",
                             "--stop", "2000", "--out", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    time.sleep(2.0)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert not out.exists()
    for leftover in tmp_path.iterdir():        # a killed writer may leave its temp file only
        assert leftover.name.endswith(".part"), leftover


def test_failed_write_keeps_the_previous_file(ssp_path, tmp_path, monkeypatch):
    from cosim import results
    out = tmp_path / "r.csv"
    first = simulate(ssp_path, "straight_gait", stop_time=0.5, output=out)
    before = out.read_bytes()

    real = results.write_text

    def broken(path, write, **kwargs):          # the disk fills after the header
        def half(f):
            f.write("time,plant.w_x\n")
            raise OSError("disk full")
        return real(path, half, **kwargs)
    monkeypatch.setattr(results, "write_text", broken)
    with pytest.raises(OSError, match="disk full"):
        results.write_csv(first, out)
    assert out.read_bytes() == before and not list(tmp_path.glob("*.part"))


def test_threaded_foreign_masters_give_identical_results(ssp_path):
    """ecos steps the components in parallel threads, libcosim's fixed-step algorithm uses a
    worker-thread pool: 20 runs each, no crash, identical final states."""
    try:
        ecos = {tuple(np.round([r["plant.w_x"][-1], r["plant.w_y"][-1]], 12))
                for r in (runners.RUNNERS["ecos"].run(ssp_path, "closed_loop", stop_time=2.0) for _ in range(20))}
    except runners.ToolUnavailable as exc:
        pytest.skip(str(exc))
    cosim = {tuple(np.round([r["plant.w_x"][-1], r["plant.w_y"][-1]], 12))
             for r in (runners.RUNNERS["libcosim"].run(ssp_path, "closed_loop", stop_time=2.0) for _ in range(20))}
    assert len(ecos) == 1 and len(cosim) == 1
    ours = simulate(ssp_path, "closed_loop", stop_time=2.0, algorithm="jacobi")
    # ecos writes 6 decimals
    np.testing.assert_allclose(next(iter(ecos)), [ours["plant.w_x"][-1], ours["plant.w_y"][-1]], rtol=0, atol=1e-6)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(kp=st.floats(0.0, 500.0), kd=st.floats(0.0, 60.0), kpv=st.floats(0.0, 80.0),
       alpha=st.floats(-1.5, 1.5), beta=st.floats(0.0, 3.2), omega0=st.floats(-5.0, 10.0),
       c_t=st.floats(0.0, 2.0), c_n=st.floats(0.0, 50.0), m=st.floats(0.05, 20.0),
       step=st.sampled_from([0.002, 0.005, 0.01, 0.02, 0.05]))
@pytest.mark.parametrize("flavour", FLAVOURS)
def test_fuzz_runs_end_finite_or_with_a_clear_error(built, flavour, kp, kd, kpv, alpha, beta, omega0,
                                                   c_t, c_n, m, step):
    """Both flavours: the run ends with finite signals, or with the plant's blow-up message and
    finite rows so far."""
    ssp_path = flavour_build(built, flavour)["ssp"]
    start = {"controller.Kp_phi": kp, "controller.Kd_phi": kd, "controller.Kp_v": kpv,
             "controller.alpha": alpha, "controller.beta": beta, "controller.omega0": omega0,
             "plant.c_t[2]": c_t, "plant.c_n[3]": c_n, "plant.m[4]": m}
    try:
        r = simulate(ssp_path, "closed_loop", start_values=start, stop_time=1.0, step_size=step)
    except SimulationError as exc:
        assert "numerical blow-up" in str(exc) and exc.component == "plant"
        assert all(np.all(np.isfinite(exc.partial[n])) for n in exc.partial.dtype.names)
        return
    assert r["time"][-1] == pytest.approx(1.0)
    assert all(np.all(np.isfinite(r[n])) for n in r.dtype.names)
