"""The FMUs' FMI binary (fmu_framework/wrapper.py): the patched wrapper where a C++ compiler
works, pythonfmu's own where none does — and the FMU runs either way."""
from __future__ import annotations

import json
import zipfile

import pytest
from fmpy import simulate_fmu

from fmu_framework.build import build_fmu
from fmu_framework.wrapper import WrapperBuildError, choose_wrapper, compile_wrapper, platform_folder
from plant_fmu.spec import SPEC
from ssp.wiring import DEFAULT_EXPERIMENT

pytestmark = pytest.mark.skipif(platform_folder() is None, reason="the patched build is linux64 only")


def build_config(fmu) -> dict:
    with zipfile.ZipFile(fmu) as z:
        return json.loads(z.read("resources/fmu_build.json"))


def test_without_compilers_the_fmus_keep_pythonfmus_binary_and_run(tmp_path, monkeypatch):
    """No C or C++ compiler on PATH: the build warns twice and ships pythonfmu's wrapper and the
    numpy plant; the FMU gives the same trajectory as a build with both compiled."""
    full = build_fmu(SPEC, tmp_path / "full.fmu", 3, DEFAULT_EXPERIMENT)
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.delenv("CXX", raising=False)
    with pytest.warns(UserWarning) as warned:
        bare = build_fmu(SPEC, tmp_path / "bare.fmu", 3, DEFAULT_EXPERIMENT)
    monkeypatch.undo()
    messages = " ".join(str(w.message) for w in warned)
    assert "no C++ compiler" in messages and "no C compiler" in messages
    config = build_config(bare)
    assert config["wrapper"]["binary"] == "pythonfmu" and config["native"]["kernel"] == "numpy"
    assert build_config(full)["wrapper"]["binary"] == "patched"
    with zipfile.ZipFile(bare) as a, zipfile.ZipFile(full) as b:
        name = "binaries/linux64/SnakePlant.so"
        assert a.read(name) != b.read(name)
    runs = [simulate_fmu(str(f), stop_time=0.5, start_values={"w_x_dot_start": 0.8},
                         output=["w_x", "kernel"]) for f in (bare, full)]
    assert [r["kernel"][-1] for r in runs] == [0, 1]
    assert runs[0]["w_x"][-1] == pytest.approx(runs[1]["w_x"][-1], rel=1e-12)


def test_wrapper_choices(monkeypatch):
    assert choose_wrapper("pythonfmu") == (None, {"binary": "pythonfmu",
                                                  "reason": "built with wrapper=pythonfmu"})
    with pytest.raises(ValueError, match="wrapper='x' is invalid"):
        choose_wrapper("x")
    monkeypatch.setenv("PATH", "/nonexistent")
    monkeypatch.delenv("CXX", raising=False)
    with pytest.raises(WrapperBuildError, match="no C\\+\\+ compiler"):
        compile_wrapper()
    with pytest.raises(WrapperBuildError):
        choose_wrapper("patched")


def _call_sequence(fmu, workdir) -> list:
    """Every value read along a scripted sequence of FMI calls on the plant: block and single
    reads after each kind of call that can change a value (set of one input, of a block, of a
    parameter, a doStep, a refused non-finite block, fmi2Reset), as the snapshot of patch 11
    must serve them."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    from cosim.instance import claim_logger_proxy
    # fmpy's default callbacks log through its process-wide logger proxy, which still points at
    # the logger of the last fmpy.simulate_fmu(logger=...) call, freed since (a test before this
    # one's): point it at the project's, which lives as long as the process
    claim_logger_proxy()
    md = read_model_description(fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    u = [vr[f"u[{i}]"] for i in range(1, 3)]
    slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu, unzipdir=str(workdir)),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="p")
    seen = []
    try:
        slave.instantiate()
        for _ in range(2):                              # the second time after fmi2Reset
            slave.setupExperiment(startTime=0.0)
            slave.enterInitializationMode()
            slave.setReal([vr["w_x_dot_start"]], [0.8])
            slave.exitInitializationMode()
            seen.append(slave.getReal(outputs))
            slave.setReal(u, [1.5, -2.0])
            seen.append(slave.getReal([vr["power"]]) + slave.getReal(outputs))
            slave.doStep(0.0, 0.01)
            seen.append(slave.getReal(outputs[3:9]) + slave.getReal(outputs))
            slave.setReal(u[:1], [0.5])
            seen.append(slave.getReal([vr["power"], vr["phi_dot[1]"], vr["phi_dot[2]"]]))
            slave.setReal(u, [1.0, float("nan")])       # u[2] refused (logged), u[1] taken
            seen.append(slave.getReal(outputs) + slave.getReal(u))
            slave.setReal(u, [0.25, 0.75])
            slave.doStep(0.01, 0.01)
            seen.append(slave.getReal(outputs) + slave.getReal(u))
            slave.reset()
    finally:
        slave.freeInstance()
    return seen


def test_snapshot_reads_equal_pythonfmus_per_call_reads(tmp_path):
    """The shipped wrapper serves fmi2GetReal of outputs from a copy taken after the last call
    that could change a value, and hands blocks of inputs over as bytes (patch 11): along a
    sequence of every such call, each value read equals, bit for bit, what pythonfmu's own
    binary (one Python call per read, list arguments) returns from the same model."""
    options = dict(kernel="numpy")
    shipped = build_fmu(SPEC, tmp_path / "shipped.fmu", 3, DEFAULT_EXPERIMENT, **options)
    own = build_fmu(SPEC, tmp_path / "own.fmu", 3, DEFAULT_EXPERIMENT, wrapper="pythonfmu", **options)
    assert build_config(shipped)["wrapper"]["binary"] == "patched"
    a = _call_sequence(str(shipped), tmp_path / "a")
    b = _call_sequence(str(own), tmp_path / "b")
    assert len(a) == len(b) == 12
    for reads_a, reads_b in zip(a, b):
        assert reads_a == reads_b
    power, phi_dot_1, phi_dot_2 = a[3]                   # after u[1] = 0.5 alone was set
    assert phi_dot_1 != 0.0 and power == pytest.approx(0.5 * phi_dot_1 - 2.0 * phi_dot_2, rel=1e-12)
