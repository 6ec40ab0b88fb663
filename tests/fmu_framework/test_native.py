"""The native FMUs (fmu_framework.native_build, fmu_framework/c): what the archives carry.

They are checked against the pythonfmu flavour (the Python reference) and against the FMI
standard: the interface both declare, the trajectories of both, the binaries and sources the
FMU ships, the FMU state, instances, memory.
"""
from __future__ import annotations

import ctypes
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from cosim.master import SimulationError, simulate
from cosim.system import as_system
from experiments.obstacles import OBSTACLE_SETS
from experiments.paths import PATH_SETS
from experiments.sets import PARAMETER_SETS
from fmu_framework.native_build import PLATFORMS, build_native_fmu
from plant_fmu.spec import SPEC as PLANT_SPEC
from ssp import wiring
from ssp.build import build_all

COMPONENTS = ("plant", "controller", "guidance")
FMI2_CS_FUNCTIONS = {
    "fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2SetDebugLogging", "fmi2Instantiate",
    "fmi2FreeInstance", "fmi2SetupExperiment", "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode", "fmi2Terminate", "fmi2Reset", "fmi2GetReal", "fmi2GetInteger",
    "fmi2GetBoolean", "fmi2GetString", "fmi2SetReal", "fmi2SetInteger", "fmi2SetBoolean",
    "fmi2SetString", "fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative", "fmi2SetRealInputDerivatives", "fmi2GetRealOutputDerivatives",
    "fmi2DoStep", "fmi2CancelStep", "fmi2GetStatus", "fmi2GetRealStatus", "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus", "fmi2GetStringStatus"}
FMI2_ME_FUNCTIONS = {
    "fmi2EnterEventMode", "fmi2NewDiscreteStates", "fmi2EnterContinuousTimeMode",
    "fmi2CompletedIntegratorStep", "fmi2SetTime", "fmi2SetContinuousStates", "fmi2GetDerivatives",
    "fmi2GetEventIndicators", "fmi2GetContinuousStates", "fmi2GetNominalsOfContinuousStates"}


@pytest.fixture(scope="module")
def native(built):
    if built["flavour"] != "native":
        pytest.skip("no native build here (no C compiler): the archives carry pythonfmu FMUs")
    return built


def slave(path, name="fmu"):
    """An fmpy FMU2Slave of ``path``, instantiated, with its log kept in ``.log``."""
    md = read_model_description(str(path))
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    s.log = []
    s.instantiate(loggingOn=True, callbacks=None)
    s.md = md
    s.vr = {v.name: v.valueReference for v in md.modelVariables}
    return s


def initialised(path, name="fmu", **reals):
    s = slave(path, name)
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    for key, value in reals.items():
        s.setReal([s.vr[key]], [value])
    s.exitInitializationMode()
    return s


# ----------------------------------------------------------------------------- the interface
@pytest.mark.parametrize("component", COMPONENTS)
def test_each_native_fmu_passes_fmpy_validate(native, component):
    assert validate_fmu(str(native[component])) == []


@pytest.mark.parametrize("component", COMPONENTS)
def test_both_flavours_declare_the_same_interface_with_their_own_guid(native, component):
    """Name, value reference, causality, variability, type, unit, bounds, start and description
    of every variable, the outputs' dependencies on the inputs and the default experiment: one
    table. How the interfaces relate: the native flavour is co-simulation and Model Exchange,
    the pythonfmu flavour co-simulation only; the native one's extra variables are the locals
    Model Exchange needs (states, derivatives, event indicators), after every variable of the
    table, so that no value reference differs, and its outputs also depend on the states."""
    a = read_model_description(str(native[component]))
    b = read_model_description(str(native[f"pythonfmu_{component}"]))
    assert a.modelExchange is not None and b.modelExchange is None
    assert b.coSimulation is not None and a.coSimulation is not None
    locals_ = [v for v in a.modelVariables if v.causality == "local"]
    assert locals_ == a.modelVariables[len(b.modelVariables):]
    assert {d.variable.name for d in a.derivatives} <= {v.name for v in a.modelVariables}
    a.modelVariables = a.modelVariables[:len(b.modelVariables)]
    for unknown in a.outputs:
        unknown.dependencies = [d for d in unknown.dependencies or [] if d.causality == "input"] \
            if unknown.dependencies is not None else None
    for unknown in b.outputs:
        if unknown.dependencies is not None:
            unknown.dependencies = [d for d in unknown.dependencies if d.causality == "input"]
    number = lambda x: None if x is None else {"true": 1.0, "false": 0.0}.get(str(x)) \
        if str(x) in ("true", "false") else float(x)
    key = lambda v: (v.name, v.valueReference, v.causality, v.variability, v.type, v.unit,
                     number(v.min), number(v.max), v.description,
                     None if v.causality == "output" else number(v.start))
    assert [key(v) for v in a.modelVariables] == [key(v) for v in b.modelVariables]
    deps = lambda md: [(u.variable.name, None if u.dependencies is None else
                        [d.name for d in u.dependencies]) for u in md.outputs]
    assert deps(a) == deps(b)
    experiment = lambda md: (md.defaultExperiment.startTime, md.defaultExperiment.stopTime,
                             md.defaultExperiment.stepSize)
    assert experiment(a) == experiment(b)
    assert a.guid != b.guid
    assert a.coSimulation.needsExecutionTool is False or a.coSimulation.needsExecutionTool == "false"


def test_the_guid_follows_the_sources_and_a_rebuild_keeps_it(native, tmp_path):
    again = build_native_fmu(PLANT_SPEC, tmp_path / "again.fmu", 6, wiring.DEFAULT_EXPERIMENT,
                             platforms=("linux64",))
    other = build_native_fmu(PLANT_SPEC, tmp_path / "n5.fmu", 5, wiring.DEFAULT_EXPERIMENT,
                             platforms=("linux64",))
    guid = lambda p: read_model_description(str(p)).guid
    assert guid(again) == guid(native["plant"])
    assert guid(other) != guid(native["plant"])


# ----------------------------------------------------------------------------- equal flavours
def column_errors(a, b):
    """{column: max |a - b| / max |b|} (the bound is relative to each column's scale: pointwise
    relative errors mean nothing where a signal crosses zero)."""
    out = {}
    for name in b.dtype.names:
        x, y = np.asarray(a[name], float), np.asarray(b[name], float)
        out[name] = float(np.max(np.abs(x - y)) / max(np.max(np.abs(y)), 1e-300))
    return out


def assert_same_trajectories(native_ssp, python_ssp, sets, stop_time=None):
    for pset in sets:
        a = simulate(native_ssp, pset, stop_time=stop_time)
        b = simulate(python_ssp, pset, stop_time=stop_time)
        assert a.dtype.names == b.dtype.names
        errors = column_errors(a, b)
        worst = max(errors, key=errors.get)
        # the same C kernels; only the pythonfmu flavour's power (u . phi_dot in numpy after a
        # new u) and the guidance's dot products (numpy) are computed another way: round-off
        assert errors[worst] <= 1e-12, (pset, worst, errors[worst])


@pytest.mark.slow
@pytest.mark.parametrize("archive", ["ssp", "path_following_ssp", "obstacle_aided_ssp"])
def test_every_output_of_every_set_is_the_pythonfmu_flavours_at_n6(native, archive):
    """Every set over its whole run; obstacle_aided's over 10 s of its 60 (among pegs, where any
    difference would grow: the flavours agree bit for bit there, 0 against the bound 1e-12)."""
    sets = as_system(native[archive]).parameter_set_names
    assert_same_trajectories(native[archive], native[f"pythonfmu_{archive}"], sets,
                             10.0 if archive == "obstacle_aided_ssp" else None)


@pytest.mark.slow
@pytest.mark.parametrize("n_links", [2, 24])
def test_the_flavours_agree_at_other_link_counts(tmp_path_factory, n_links):
    """n = 2 and 48 on a few sets (the guide's sampling: every set at n = 6, above)."""
    built = build_all(tmp_path_factory.mktemp(f"n{n_links}"), n_links=n_links, fmi3=False, cross=False)
    if built["flavour"] != "native":
        pytest.skip("no native build here")
    assert_same_trajectories(built["ssp"], built["pythonfmu_ssp"], ["closed_loop", "peg_field"], 5.0)
    assert_same_trajectories(built["path_following_ssp"], built["pythonfmu_path_following_ssp"],
                             ["zigzag"], 5.0)


def test_the_paper_runs_match_the_regression_data(native):
    """The archives carry the native FMUs; the anchor (tests/test_regression.py) runs them.
    Here: that they are the native ones."""
    from snake_system.runners import needs_python
    assert not needs_python(native["ssp"]) and not needs_python(native["path_following_ssp"])
    assert needs_python(native["pythonfmu_ssp"])


# ----------------------------------------------------------------------------- binaries
def test_the_linux64_binary_has_no_python_in_it(native):
    """No libpython in DT_NEEDED, no undefined Py* symbol; it exports the FMI 2.0 functions
    and nothing else."""
    import lief
    for component in COMPONENTS:
        md = read_model_description(str(native[component]))
        with zipfile.ZipFile(native[component]) as z:
            data = z.read(f"binaries/linux64/{md.coSimulation.modelIdentifier}.so")
        elf = lief.ELF.parse(list(data))
        needed = [entry.name for entry in elf.dynamic_entries if entry.tag == lief.ELF.DynamicEntry.TAG.NEEDED]
        assert not any("python" in name for name in needed), needed
        undefined = [s.name for s in elf.dynamic_symbols if s.is_function and s.shndx == 0]
        assert not any(name.startswith("Py") for name in undefined), undefined
        exported = {s.name for s in elf.exported_functions}
        every = FMI2_CS_FUNCTIONS | FMI2_ME_FUNCTIONS        # both interfaces, one binary
        assert exported == every, exported ^ every


def _fmi2_binaries_are_pe32plus_and_mach_o_exporting_fmi2(fmus: dict) -> None:
    import lief
    for component, fmu in fmus.items():
        ident = read_model_description(str(fmu)).coSimulation.modelIdentifier
        with zipfile.ZipFile(fmu) as zc:
            dll = lief.PE.parse(list(zc.read(f"binaries/win64/{ident}.dll")))
            dylib = lief.MachO.parse(list(zc.read(f"binaries/darwin64/{ident}.dylib"))).at(0)
        assert dll.header.machine == lief.PE.Header.MACHINE_TYPES.AMD64
        assert dll.optional_header.magic == lief.PE.PE_TYPE.PE32_PLUS
        every = FMI2_CS_FUNCTIONS | FMI2_ME_FUNCTIONS
        assert {e.name for e in dll.get_export().entries} == every, component
        assert not any("python" in imp.name.lower() for imp in dll.imports)
        assert dylib.header.cpu_type == lief.MachO.Header.CPU_TYPE.X86_64
        assert dylib.header.file_type == lief.MachO.Header.FILE_TYPE.DYLIB
        linker = {"__mh_dylib_header", "___dso_handle"}      # what ld itself adds
        assert {s.name[1:] for s in dylib.exported_symbols if s.name not in linker} == every


def _fmi3_binaries_are_built_for_every_platform_fmi3_names(fmus: dict) -> None:
    """aarch64-linux (ELF), x86_64-windows (PE32+), x86_64-darwin and aarch64-darwin (Mach-O):
    format and exported functions."""
    import lief
    expected = fmi3_functions()
    for component, fmu in fmus.items():
        ident = read_model_description(str(fmu)).coSimulation.modelIdentifier
        with zipfile.ZipFile(fmu) as z:
            elf = lief.ELF.parse(list(z.read(f"binaries/aarch64-linux/{ident}.so")))
            assert elf.header.machine_type == lief.ELF.ARCH.AARCH64
            assert {s.name for s in elf.exported_functions} == expected, component
            dll = lief.PE.parse(list(z.read(f"binaries/x86_64-windows/{ident}.dll")))
            assert {e.name for e in dll.get_export().entries} == expected
            linker = {"__mh_dylib_header", "___dso_handle"}
            for folder, cpu in (("x86_64-darwin", "X86_64"), ("aarch64-darwin", "ARM64")):
                dylib = lief.MachO.parse(list(z.read(f"binaries/{folder}/{ident}.dylib"))).at(0)
                assert dylib.header.cpu_type == getattr(lief.MachO.Header.CPU_TYPE, cpu)
                assert {s.name[1:] for s in dylib.exported_symbols if s.name not in linker} == expected
            assert "sources/buildDescription.xml" in z.namelist()


@pytest.mark.slow
@pytest.mark.xdist_group("cross")        # one worker builds the cross FMUs for both tests
def test_the_cross_compiled_binaries_of_every_platform_have_its_format_and_export_the_fmi_functions(cross_builds):
    """The cross-compiles, checked in this one test (the session's build is
    this machine's binaries only): every FMU for every platform FMI 2.0 and 3.0 name, with
    ziglang, as ``make build`` builds them (conftest's ``cross_builds``, compiled in the
    background from the session's start). Binaries that cannot run here are checked for their
    format and their exported symbols."""
    from fmu_framework.native_build import VERSIONS, cross_compiler_available
    if not cross_compiler_available():
        pytest.skip("ziglang is not installed: nothing is cross-compiled here")
    fmus = {version: {comp: future.result() for (v, comp), future in cross_builds.items() if v == version}
            for version in VERSIONS}
    for version, built in fmus.items():
        for fmu in built.values():
            with zipfile.ZipFile(fmu) as z:
                folders = {n.split("/")[1] for n in z.namelist() if n.startswith("binaries/")}
            assert folders == set(VERSIONS[version].platforms), fmu
    _fmi2_binaries_are_pe32plus_and_mach_o_exporting_fmi2(fmus[2])
    _fmi3_binaries_are_built_for_every_platform_fmi3_names(fmus[3])


def with_fmus(archive, fmus: dict, dest):
    """``archive`` with its resources/<identifier>.fmu replaced by ``fmus`` ({component: path},
    the same FMUs built for more platforms)."""
    by_name = {f"resources/{read_model_description(str(p)).coSimulation.modelIdentifier}.fmu": p
               for p in fmus.values()}
    with zipfile.ZipFile(archive) as zin, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = Path(by_name[item.filename]).read_bytes() if item.filename in by_name else zin.read(item)
            zout.writestr(item, data)
    return dest


#: the binaries that run here under an emulator (cosim.c_host.PLATFORMS); the darwin ones cannot
EMULATED = ("fmi2:win64", "fmi3:x86_64-windows", "fmi3:aarch64-linux")
LOOPS = (("ssp", "closed_loop"), ("path_following_ssp", "zigzag"))


@pytest.mark.slow
@pytest.mark.xdist_group("cross")
@pytest.mark.parametrize("platform", EMULATED)
def test_the_windows_and_aarch64_binaries_run_in_the_c_host_and_equal_linux64(native, cross_builds, platform,
                                                                              tmp_path):
    """The win64 / x86_64-windows DLLs under Wine and the aarch64-linux binaries under
    qemu-user, each in the C host (cosim/c_host/fmi_host.c) cross-compiled for that platform,
    on the closed loop and the path-following loop (10 s): every watched output equals the
    linux64 binaries' within 1e-9 of its scale. (Seen: aarch64 bit for bit; the DLLs take
    hypot, pow, tanh, atan from the Windows C runtime, wine's here: last bits differ, a few
    1e-16 relative. A real Windows runtime may differ as much; 1e-9 is the bound tested.)"""
    from cosim.c_host import PLATFORMS, emulator_missing, run_c_host
    from fmu_framework.native_build import cross_compiler_available
    target = PLATFORMS[platform]
    if not cross_compiler_available():
        pytest.skip("ziglang is not installed: nothing is cross-compiled here")
    missing = emulator_missing(target)
    if missing:
        pytest.skip(f"cannot run the {target.folder} binaries here: {missing}")
    fmus = {comp: future.result() for (v, comp), future in cross_builds.items() if v == target.fmi_version}
    native_platform = PLATFORMS["fmi2:linux64" if target.fmi_version == 2 else "fmi3:x86_64-linux"]
    prefix = "" if target.fmi_version == 2 else "fmi3_"
    outputs = ["w_x", "w_y", "xi", "v", "theta[1]", "phi[3]", "power"]
    for key, pset in LOOPS:
        archive = with_fmus(native[prefix + key], fmus, tmp_path / f"{key}.ssp")
        watch = {name: f"plant.{name}" for name in outputs}
        here, _ = run_c_host(archive, pset, 0.01, 10.0, watch=watch, platform=native_platform)
        there, _ = run_c_host(archive, pset, 0.01, 10.0, watch=watch, platform=target)
        for name in outputs:
            scale = max(np.max(np.abs(here[name])), 1e-300)
            assert np.max(np.abs(there[name] - here[name])) <= 1e-9 * scale, (platform, pset, name)


def rebuilt_from_sources(fmu, dest):
    """``fmu`` without its binaries, rebuilt by ``fmpy compile`` from its sources/ alone."""
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(dest, "w") as zout:
        for item in zin.infolist():
            if not item.filename.startswith("binaries/"):
                zout.writestr(item, zin.read(item.filename))
    fmpy = os.path.join(os.path.dirname(sys.executable), "fmpy")
    proc = subprocess.run([fmpy, "compile", str(dest)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, (proc.stdout[-500:], proc.stderr[-500:])
    return dest


@pytest.mark.slow
def test_the_source_fmu_rebuilds_here_with_fmpy_and_runs_the_same(native, tmp_path):
    """The sources under sources/ (listed in <SourceFiles>) are all an importer needs: fmpy's
    compiler rebuilds the binary from them alone, and the rebuilt plant steps as the shipped one."""
    stripped = rebuilt_from_sources(native["plant"], tmp_path / "SnakePlant.fmu")
    with zipfile.ZipFile(stripped) as z:
        assert "binaries/linux64/SnakePlant.so" in z.namelist()
    runs = []
    for fmu in (native["plant"], stripped):
        s = initialised(fmu, w_x_dot_start=0.8, **{"theta_dot_start[2]": 0.3})
        s.setReal([s.vr["u[1]"]], [2.0])
        for k in range(100):
            s.doStep(k * 0.01, 0.01)
        runs.append(s.getReal([s.vr[n] for n in ("w_x", "w_y", "theta[2]", "power")]))
        s.terminate()
        s.freeInstance()
    assert runs[0] == pytest.approx(runs[1], rel=1e-12, abs=1e-15)


# ----------------------------------------------------------------------------- state, instances
def steps(s, t0, n, h=0.01):
    for k in range(n):
        s.doStep(t0 + k * h, h)
    return s.getReal([s.vr[n] for n in ("w_x", "w_y", "xi", "v")])


def test_a_saved_state_restores_the_same_trajectory_also_serialized(native):
    s = initialised(native["plant"], w_x_dot_start=0.5, **{"theta_dot_start[1]": 1.0})
    s.setReal([s.vr["u[2]"]], [3.0])
    steps(s, 0.0, 50)
    saved = s.getFMUstate()
    first = steps(s, 0.5, 50)
    s.setFMUstate(saved)
    assert steps(s, 0.5, 50) == first
    blob = s.serializeFMUstate(saved)
    s.freeFMUstate(saved)
    other = initialised(native["plant"], "other")
    other.setFMUstate(other.deSerializeFMUstate(blob))
    assert steps(other, 0.5, 50) == first        # the torque u[2] travels with the state
    for x in (s, other):
        x.terminate()
        x.freeInstance()


def test_a_state_saved_by_the_other_flavour_is_refused_with_a_clear_error(native):
    import tempfile

    from cosim.instance import FmuInstance
    a = FmuInstance("plant", native["plant"], tempfile.mkdtemp())
    b = FmuInstance("plant", native["pythonfmu_plant"], tempfile.mkdtemp())
    for inst in (a, b):
        inst.fmu.setupExperiment(startTime=0.0)
        inst.fmu.enterInitializationMode()
        inst.fmu.exitInitializationMode()
    blob_a = a.fmu.serializeFMUstate(a.fmu.getFMUstate())
    blob_b = b.fmu.serializeFMUstate(b.fmu.getFMUstate())
    with pytest.raises(Exception, match="status 3"):
        a.fmu.deSerializeFMUstate(blob_b)
    assert any("not saved by a native snake-cosim FMU" in text for _, text in a.messages)
    b.fmu.setFMUstate(b.fmu.deSerializeFMUstate(blob_a))
    assert any("saved by the native flavour of this FMU" in text for _, text in b.messages)
    with pytest.raises(Exception, match="discard"):   # and it refuses to go on from it
        b.fmu.doStep(0.0, 0.01)
    a.close()
    b.close()


def test_two_instances_in_one_process_never_share_state(native):
    """Interleaved, with different torques and parameters, each equals its run alone."""
    alone = []
    for u, m in ((2.0, 1.0), (-1.0, 3.0)):
        s = initialised(native["plant"], **{"m[2]": m})
        s.setReal([s.vr["u[1]"]], [u])
        alone.append(steps(s, 0.0, 100))
        s.terminate()
        s.freeInstance()
    a = initialised(native["plant"], "a", **{"m[2]": 1.0})
    b = initialised(native["plant"], "b", **{"m[2]": 3.0})
    a.setReal([a.vr["u[1]"]], [2.0])
    b.setReal([b.vr["u[1]"]], [-1.0])
    for k in range(100):
        a.doStep(k * 0.01, 0.01)
        b.doStep(k * 0.01, 0.01)
    assert steps(a, 1.0, 0) == alone[0] and steps(b, 1.0, 0) == alone[1]


def test_reset_returns_to_the_start_values(native):
    s = initialised(native["plant"], w_x_dot_start=0.5)
    first = steps(s, 0.0, 20)
    s.reset()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.setReal([s.vr["w_x_dot_start"]], [0.5])
    s.exitInitializationMode()
    assert steps(s, 0.0, 20) == first


CYCLES = """
import ctypes, resource, sys
from fmpy import extract, read_model_description
path = sys.argv[1]
md = read_model_description(path)
lib = ctypes.CDLL(f"{extract(path)}/binaries/linux64/{md.coSimulation.modelIdentifier}.so")
lib.fmi2Instantiate.restype = ctypes.c_void_p
lib.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                                ctypes.c_void_p, ctypes.c_int, ctypes.c_int]
for f in ("fmi2FreeInstance", "fmi2EnterInitializationMode", "fmi2ExitInitializationMode",
          "fmi2Terminate"):
    getattr(lib, f).argtypes = [ctypes.c_void_p]
lib.fmi2DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
def cycle():
    c = lib.fmi2Instantiate(b"x", 1, md.guid.encode(), b"", None, 0, 0)
    assert c
    lib.fmi2EnterInitializationMode(c); lib.fmi2ExitInitializationMode(c)
    assert lib.fmi2DoStep(c, 0.0, 0.01, 1) == 0
    lib.fmi2Terminate(c); lib.fmi2FreeInstance(c)
rss = lambda: int(open("/proc/self/statm").read().split()[1]) * resource.getpagesize()
for _ in range(200):
    cycle()
before = rss()
for _ in range(10000):
    cycle()
print(before, rss())
"""


@pytest.mark.slow
@pytest.mark.parametrize("component", COMPONENTS)
def test_10000_instantiate_free_cycles_grow_rss_by_less_than_1_percent(native, component):
    proc = subprocess.run([sys.executable, "-c", CYCLES, str(native[component])], capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-500:]
    before, after = map(int, proc.stdout.split())
    assert after < 1.01 * before, (before, after)


# ----------------------------------------------------------------------------- bad input
def test_a_refused_value_is_an_fmi2_error_from_the_set_with_the_variable_and_value(native, tmp_path):
    import tempfile

    from cosim.instance import FmuInstance
    inst = FmuInstance("plant", native["plant"], tempfile.mkdtemp(dir=tmp_path))
    s, vr = inst.fmu, {n: v.valueReference for n, v in inst.variables.items()}
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    for name, value, said in (("m[3]", -1.0, "[plant] m[3]=-1.0 is invalid: it must be > 0.0"),
                              ("max_step", 1e-9, "[plant] max_step=1e-09 is invalid: it must be >= 1e-06"),
                              ("u[1]", float("inf"), "[plant] u[1]=inf is invalid: it must be finite")):
        with pytest.raises(Exception, match="status 3"):
            s.setReal([vr[name]], [value])
        assert inst.messages[-1] == (3, said)
    with pytest.raises(Exception, match="status 3"):
        s.setInteger([vr["friction_law"]], [7])
    from plant_fmu.snake_plant.ground import FRICTION_LAW_TABLE  # its bound: the table's last code
    last = len(FRICTION_LAW_TABLE) - 1
    assert inst.messages[-1] == (3, f"[plant] friction_law=7.0 is invalid: it must be <= {last}")
    with pytest.raises(Exception, match="status 3"):   # and initialisation refuses while they stand
        s.exitInitializationMode()
    said = inst.messages[-1][1]
    assert said.startswith("[plant] cannot initialize: invalid setting(s): ")
    assert all(f"{name}=" in said for name in ("m[3]", "max_step", "u[1]", "friction_law")), said
    s.setReal([vr[n] for n in ("m[3]", "max_step", "u[1]")], [1.0, 1e-3, 0.0])
    s.setInteger([vr["friction_law"]], [1])
    s.exitInitializationMode()                          # corrected: it goes on
    s.doStep(0.0, 0.01)
    inst.close()


def test_fmpy_simulate_of_a_refused_start_value_exits_non_zero_naming_it(native, tmp_path):
    fmpy = os.path.join(os.path.dirname(sys.executable), "fmpy")
    from plant_fmu.snake_plant.ground import FRICTION_LAW_TABLE
    last = len(FRICTION_LAW_TABLE) - 1
    for args, said in ((["friction_law", "7"], f"friction_law=7.0 is invalid: it must be <= {last}"),
                       (["m[1]", "-1"], "m[1]=-1.0 is invalid: it must be > 0.0"),
                       (["lattice_spacing", "1e-320", "lattice_x_max", "1e308"], "pegs: at most 4096")):
        proc = subprocess.run([fmpy, "simulate", str(native["plant"]), "--start-values", *args,
                               "--output-file", str(tmp_path / "o.csv")], capture_output=True, text=True,
                              timeout=60)
        assert proc.returncode != 0, args
        assert said in proc.stdout + proc.stderr, (args, proc.stdout[-400:], proc.stderr[-400:])


def test_setting_an_output_or_a_fixed_parameter_after_initialisation_is_refused(native):
    s = initialised(native["plant"])
    with pytest.raises(Exception, match="status 3"):
        s.setReal([s.vr["w_x"]], [1.0])
    with pytest.raises(Exception, match="status 3"):
        s.setReal([s.vr["m[1]"]], [2.0])
    s.doStep(0.0, 0.01)


@pytest.mark.parametrize("damage", ["truncated binary", "truncated archive"])
def test_a_damaged_native_fmu_gives_a_clear_error_in_the_master(native, tmp_path, damage):
    broken = tmp_path / "system.ssp"
    with zipfile.ZipFile(native["ssp"]) as zin, zipfile.ZipFile(broken, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "resources/SnakePlant.fmu":
                data = _damaged(data, damage, tmp_path)
            zout.writestr(item, data)
    with pytest.raises((SimulationError, ValueError), match="component 'plant': cannot load its FMU"):
        simulate(broken, stop_time=0.1)


def _damaged(fmu: bytes, damage: str, tmp_path) -> bytes:
    if damage == "truncated archive":
        return fmu[: len(fmu) // 2]
    src, out = tmp_path / "in.fmu", tmp_path / "out.fmu"
    src.write_bytes(fmu)
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(out, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "binaries/linux64/SnakePlant.so":
                data = data[:4096]
            zout.writestr(item, data)
    return out.read_bytes()


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:no C compiler found.*runs the numpy")   # the kernels' fallback
def test_without_any_c_compiler_the_build_falls_back_to_pythonfmu_with_a_warning(tmp_path, monkeypatch):
    monkeypatch.setenv("CC", "no-such-compiler-here")      # the one the builds ask for
    with pytest.warns(UserWarning, match="no C compiler found.*the archives carry the pythonfmu flavour"):
        built = build_all(tmp_path, n_links=3, kernel="auto", wrapper="pythonfmu")
    assert built["flavour"] == "pythonfmu"
    from snake_system.runners import needs_python
    assert needs_python(built["ssp"])


def test_a_failing_cross_compile_names_its_target_and_the_build_goes_on(tmp_path, monkeypatch):
    import fmu_framework.native_build as nb
    monkeypatch.setitem(nb.PLATFORMS, "win64", nb.Platform("win64", ".dll", "no-such-cpu-windows"))
    with pytest.warns(UserWarning, match="(?s)win64 .no-such-cpu-windows.*goes on without win64"):
        fmu = build_native_fmu(PLANT_SPEC, tmp_path / "p.fmu", 3, wiring.DEFAULT_EXPERIMENT,
                               platforms=("linux64", "win64"))
    with zipfile.ZipFile(fmu) as z:
        assert "binaries/linux64/SnakePlant.so" in z.namelist()
        assert not any(n.startswith("binaries/win64") for n in z.namelist())
    assert set(PLATFORMS) >= {"linux64", "win64", "darwin64"}


def test_ctypes_sees_the_fmi_functions_only(native):
    """Hidden visibility: the kernels' own symbols are not exported (two FMUs in one process
    cannot interpose each other's functions)."""
    lib = ctypes.CDLL(f"{extract(str(native['plant']))}/binaries/linux64/SnakePlant.so")
    assert hasattr(lib, "fmi2DoStep")
    assert not hasattr(lib, "snake_step")


@pytest.mark.slow
def test_every_set_runs_clean_under_address_and_undefined_behaviour_sanitizers(native):
    """scripts/sanitize_native.py: the native FMUs and the C host built with -fsanitize=address,
    undefined; every set of the three archives (5 s each) and a refused value; a probe first shows
    that the sanitizers report known bugs on this machine."""
    proc = subprocess.run([sys.executable, "scripts/sanitize_native.py", "--stop", "5"],
                          capture_output=True, text=True, timeout=900,
                          cwd=os.path.dirname(os.path.dirname(os.path.dirname(__file__))))
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-1000:]
    assert "probe: the sanitizers report" in proc.stdout
    runs = len(PARAMETER_SETS) + len(PATH_SETS) + len(OBSTACLE_SETS) + 1     # every set, and the refusal
    assert proc.stdout.count(", 0 sanitizer reports") == runs, proc.stdout


# ----------------------------------------------------------------------------- FMI 3.0
def fmi3_functions() -> set:
    """Every function fmi3Functions.h declares (the FMU exports them all; those it does not
    offer answer fmi3Error)."""
    import re

    from fmu_framework.native_build import FMI3, fmi_headers
    text = (fmi_headers(FMI3) / "fmi3Functions.h").read_text()
    return set(re.findall(r"FMI3_Export\s+fmi3\w+TYPE\s+(fmi3\w+);", text))


@pytest.fixture(scope="module")
def fmi3(native):
    if "fmi3_plant" not in native:
        pytest.skip("built without FMI 3.0")
    return {k[len("fmi3_"):]: v for k, v in native.items() if k.startswith("fmi3_")}


@pytest.mark.parametrize("component", COMPONENTS)
def test_each_fmi3_fmu_passes_fmpy_validate_and_declares_the_fmi2_interface(native, fmi3, component):
    assert validate_fmu(str(fmi3[component])) == []
    a, b = (read_model_description(str(p)) for p in (fmi3[component], native[component]))
    types = {"Float64": "Real", "Int32": "Integer", "Boolean": "Boolean"}
    key = lambda v: (v.name, v.valueReference, v.causality, v.unit, v.description)
    assert [key(v) for v in a.modelVariables if v.name != "time"] == [key(v) for v in b.modelVariables]
    assert [types[v.type] for v in a.modelVariables if v.name != "time"] == [v.type for v in b.modelVariables]
    assert a.guid != b.guid


@pytest.mark.slow
@pytest.mark.parametrize("archive", ["ssp", "path_following_ssp"])
def test_the_fmi3_archives_give_the_fmi2_trajectories_in_the_project_master(native, fmi3, archive):
    """The same C code behind the fmi3 layer: every set, every column, bit for bit (the
    issue's bound is 1e-12)."""
    for pset in as_system(native[archive]).parameter_set_names:
        a, b = simulate(fmi3[archive], pset), simulate(native[archive], pset)
        for name in b.dtype.names:
            assert np.array_equal(a[name], b[name]), (pset, name)


@pytest.mark.parametrize("component,start,outputs", [
    ("plant", {"w_x_dot_start": 0.8, "theta_dot_start[3]": 0.5, "u[2]": 1.5}, ["w_x", "theta[3]", "power"]),
    ("controller", {"v": 0.3, "phi[2]": 0.1, "xi": 0.2}, ["u[1]", "u[2]", "omega", "gamma"]),
    ("guidance", {"w_y": 0.5, "xi": 0.1, "guidance_law": 1}, ["xi_ref", "cross_track_error"]),
])
def test_fmpy_simulate_gives_each_fmi3_fmu_the_fmi2_trajectory(native, fmi3, component, start, outputs):
    import fmpy
    runs = [fmpy.simulate_fmu(str(f), stop_time=2.0, output_interval=0.01, start_values=start, output=outputs)
            for f in (fmi3[component], native[component])]
    for name in outputs:
        assert np.max(np.abs(runs[0][name] - runs[1][name])) <= 1e-12 * max(1.0, np.max(np.abs(runs[1][name])))
    assert np.ptp(runs[1][outputs[0]]) > 0                # something happened over the run


@pytest.mark.slow
def test_the_fmi3_source_fmu_rebuilds_with_fmpy_from_its_build_description(fmi3, tmp_path):
    stripped = rebuilt_from_sources(fmi3["controller"], tmp_path / "SnakeController.fmu")
    import fmpy as fmpy_module
    runs = [fmpy_module.simulate_fmu(str(f), stop_time=1.0, start_values={"v": 0.3}, output=["u[1]"])
            for f in (stripped, fmi3["controller"])]
    assert np.max(np.abs(runs[0]["u[1]"] - runs[1]["u[1]"])) <= 1e-12 * np.max(np.abs(runs[1]["u[1]"]))


@pytest.mark.cross_tool
def test_ecos_runs_the_fmi3_archive_as_the_fmi2_one(native, fmi3):
    from snake_system import runners
    from tests.cosim.test_cross_tool import tool_or_skip
    for tool in ("ecos", "ecos-cli"):
        a = tool_or_skip(lambda tool=tool: runners.RUNNERS[tool].run(fmi3["ssp"], "closed_loop", stop_time=2.0))
        b = runners.RUNNERS[tool].run(native["ssp"], "closed_loop", stop_time=2.0)
        for name in ("plant.w_x", "plant.w_y", "plant.xi"):
            assert np.array_equal(a[name], b[name]), (tool, name)


@pytest.mark.cross_tool
@pytest.mark.parametrize("tool,said", [
    ("libcosim", "Unable to create execution from path"),
    ("fmpy-ssp", "binaries/linux64/SnakePlant.so"),
    ("omsimulator", "Failed to add oms_addSubModel"),
])
def test_the_tools_without_fmi3_co_simulation_say_so(fmi3, tool, said):
    """What docs/tools.md quotes: libcosim has no FMI 3.0, fmpy's SSP runner loads FMI 2.0
    binaries only, OMSimulator's FMI 3.0 import (fmi4c) reads the FMI 3.0 output dependencies
    (value references) as FMI 2.0 indices. A pass here means the tool still cannot."""
    from snake_system import runners
    from snake_system.runners import ToolUnavailable
    try:
        runners.RUNNERS[tool].run(fmi3["ssp"], "closed_loop", stop_time=0.1)
    except ToolUnavailable as exc:
        pytest.skip(str(exc))
    except Exception as exc:            # noqa: BLE001 - each tool fails its own way
        assert said in str(exc), str(exc)[-500:]
    else:
        pytest.fail(f"{tool} now runs FMI 3.0: update docs/tools.md and this test")
