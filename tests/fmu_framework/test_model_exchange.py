"""Model Exchange of the native FMUs (fmu_framework/c, docs/tools.md "Model Exchange"): both
interfaces from one binary, the importer's solver (fmpy's CVode and Euler) integrating the same
derivative function the co-simulation integrators step.

The numbers are checked against the co-simulation twin, which is an independent integration of
the same equations: the plant's Dormand-Prince at rtol 1e-12 (its error far below CVode's), the
controller's and guidance's forward-Euler samplers, which converge to the continuous model at
first order in h.
"""
from __future__ import annotations

import ctypes
import functools
import re

import fmpy
import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Model, FMU2Slave
from fmpy.validation import validate_fmu

from cosim.master import simulate
from cosim.system import as_system
from fmu_framework.native_description import native_table
from fmu_framework.table import expand
from fmu_framework.units import UNITS
from ssp.wiring import SPECS

COMPONENTS = {"plant": "SnakePlant", "controller": "SnakeController", "guidance": "SnakeGuidance"}
N_LINKS, H = 6, 0.01


@pytest.fixture(scope="module")
def native(built):
    if built["flavour"] != "native":
        pytest.skip("no native build here (no C compiler): the pythonfmu flavour is co-simulation only")
    return built


def fmu_of(native, component, version):
    return native[component] if version == 2 else native[f"fmi3_{component}"]


# ----------------------------------------------------------------------------- the interface
@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("component", COMPONENTS)
def test_both_interfaces_are_declared_from_the_table_and_validate(native, component, version):
    """One binary, both interfaces; the states, their derivatives and the event indicators
    as the FMU's ModelExchange declaration counts them; each derivative's unit is its
    state's per second (base-unit exponents)."""
    path = fmu_of(native, component, version)
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    assert md.modelExchange.modelIdentifier == md.coSimulation.modelIdentifier == COMPONENTS[component]
    spec = SPECS[COMPONENTS[component]]
    table, sizes = native_table(spec, spec.sizes(N_LINKS))
    states = [name for s in spec.model_exchange.states for name in
              next(r for r in table if r.name == s.row).names(sizes)]
    assert [d.variable.derivative.name for d in md.derivatives] == states
    assert md.numberOfContinuousStates == len(states)
    assert md.numberOfEventIndicators == spec.model_exchange.event_indicators(sizes)
    for d in md.derivatives:
        state, der = UNITS[d.variable.derivative.unit], UNITS[d.variable.unit]
        assert {**state, "s": state.get("s", 0) - 1} == {**der, "s": der.get("s", 0)} or \
            {k: v for k, v in {**state, "s": state.get("s", 0) - 1}.items() if v} == der, d.variable.name
    assert [name for name, _, _ in expand(table, sizes)] == [v.name for v in md.modelVariables
                                                            if v.name != "time"]


def test_the_plants_states_are_its_q_with_names_and_units(native):
    """(theta, theta_dot, w, w_dot) of eq. (4)-(6), held by the outputs of those names."""
    md = read_model_description(str(native["plant"]))
    n = N_LINKS
    expected = ([(f"theta[{i}]", "rad", f"theta_dot[{i}]", "rad/s") for i in range(1, n + 1)]
                + [(f"theta_dot[{i}]", "rad/s", f"der(theta_dot[{i}])", "rad/s2") for i in range(1, n + 1)]
                + [("w_x", "m", "w_x_dot", "m/s"), ("w_y", "m", "w_y_dot", "m/s"),
                   ("w_x_dot", "m/s", "der(w_x_dot)", "m/s2"), ("w_y_dot", "m/s", "der(w_y_dot)", "m/s2")])
    got = [(d.variable.derivative.name, d.variable.derivative.unit, d.variable.name, d.variable.unit)
           for d in md.derivatives]
    assert got == expected
    assert md.modelExchange.providesDirectionalDerivative in (False, "false")


def test_the_fmi3_fmus_declare_what_they_do(native):
    """hasEventMode, providesIntermediateUpdate and mightReturnEarlyFromDoStep stated (all
    false: co-simulation without event mode); Model Exchange needs fmi3CompletedIntegratorStep."""
    import zipfile
    for component in COMPONENTS:
        with zipfile.ZipFile(native[f"fmi3_{component}"]) as z:
            xml = z.read("modelDescription.xml").decode()
        for attribute in ('hasEventMode="false"', 'providesIntermediateUpdate="false"',
                          'mightReturnEarlyFromDoStep="false"', 'needsCompletedIntegratorStep="true"'):
            assert attribute in xml, (component, attribute)


# ----------------------------------------------------------------------------- helpers
def step_signal(times, values: dict) -> np.ndarray:
    """fmpy's input for values held from each time to the next (a time repeated at each jump)."""
    tt = np.repeat(times, 2)[1:]
    signal = np.zeros(len(tt), dtype=[("time", float)] + [(name, float) for name in values])
    signal["time"] = tt
    for name, v in values.items():
        signal[name] = np.repeat(np.asarray(v, dtype=float), 2)[:-1]
    return signal


def typed_starts(md, values: dict) -> dict:
    """A set's values (SSV text) as the FMU's types."""
    types = {v.name: v.type for v in md.modelVariables}
    convert = {"Real": float, "Integer": int, "Boolean": lambda x: str(x).lower() == "true"}
    return {k: convert[types[k]](v) for k, v in values.items()}


def cs_slave(path, start: dict):
    """An initialised FMU2Slave of ``path`` with ``start`` values (by type)."""
    md = read_model_description(str(path))
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                  modelIdentifier=md.coSimulation.modelIdentifier)
    s.vr = {v.name: v.valueReference for v in md.modelVariables}
    types = {v.name: v.type for v in md.modelVariables}
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    for name, value in start.items():
        {"Real": s.setReal, "Integer": s.setInteger, "Boolean": s.setBoolean}[types[name]]([s.vr[name]], [value])
    s.exitInitializationMode()
    return s


def recorded_torques(native, pset: str, stop_time: float):
    """The torques of the co-simulated closed loop of ``pset`` at each 10 ms step, and the
    plant's values of the set."""
    r = simulate(native["ssp"], pset, stop_time=stop_time)
    torques = {f"u[{k}]": r[f"plant.u[{k}]"] for k in range(1, N_LINKS)}
    md = read_model_description(str(native["plant"]))
    values = {k[len("plant."):]: v for k, v in as_system(native["ssp"]).set_values(pset).items()
              if k.startswith("plant.")}
    return r["time"], torques, typed_starts(md, values)


def plant_cs(native, times, torques, start, substeps=1, read=()):
    """The co-simulated plant alone, fed ``torques`` held over each 10 ms: ``read`` after
    every (sub)step."""
    s = cs_slave(native["plant"], start)
    refs = [s.vr[name] for name in read]
    rows = [s.getReal(refs)]
    for k in range(len(times) - 1):
        s.setReal([s.vr[name] for name in torques], [float(v[k]) for v in torques.values()])
        for j in range(substeps):
            s.doStep(times[k] + j * H / substeps, H / substeps)
            rows.append(s.getReal(refs))
    s.terminate()
    s.freeInstance()
    return np.array(rows)


# ----------------------------------------------------------------------------- numbers
def test_the_me_plant_under_cvode_equals_the_cs_plant_within_1e_7_of_each_signals_scale(native):
    """The plant fed a recorded torque (the closed loop's, a step signal): fmpy's CVode at rtol
    1e-10 on the ME interface against the CS plant's Dormand-Prince at rtol 1e-12. CVode's
    global error at rtol 1e-10 over 3 s is of order 1e-9..1e-8 of each signal (measured:
    <= 1.7e-8); the bound is 1e-7 of each signal's largest magnitude."""
    stop = 3.0
    times, torques, _ = recorded_torques(native, "closed_loop", stop)
    states = ([f"theta[{i}]" for i in range(1, N_LINKS + 1)] + [f"theta_dot[{i}]" for i in range(1, N_LINKS + 1)]
              + ["w_x", "w_y", "w_x_dot", "w_y_dot", "x[3]", "y[3]", "xi"])
    me = fmpy.simulate_fmu(str(native["plant"]), fmi_type="ModelExchange", solver="CVode",
                           relative_tolerance=1e-10, stop_time=stop, output_interval=H,
                           record_events=False, input=step_signal(times, torques), output=states)
    cs = plant_cs(native, times, torques, {"integrator": 1, "rtol": 1e-12, "atol": 1e-14}, read=states)
    assert len(me) == len(cs) == len(times)
    for j, name in enumerate(states):
        scale = np.max(np.abs(cs[:, j]))
        assert scale > 0.05, name                   # a signal that moves
        assert np.max(np.abs(me[name] - cs[:, j])) <= 1e-7 * scale, name


def test_euler_on_the_me_plant_converges_at_first_order(native):
    """fmpy's forward Euler on the ME interface (it steps from one output point to the next):
    halving its step halves the error against the CS plant's Dormand-Prince (order 1)."""
    stop, names = 1.0, ["w_x", "theta[1]"]
    times, torques, _ = recorded_torques(native, "closed_loop", stop)
    cs = plant_cs(native, times, torques, {"integrator": 1, "rtol": 1e-12, "atol": 1e-14}, read=names)
    errors = []
    for step in (1e-3, 5e-4):
        me = fmpy.simulate_fmu(str(native["plant"]), fmi_type="ModelExchange", solver="Euler", step_size=step,
                               stop_time=stop, output_interval=step, input=step_signal(times, torques),
                               record_events=False, output=names)
        at = [int(round(t / step)) for t in times]
        errors.append(max(float(np.max(np.abs(me[name][at] - cs[:, j]))) for j, name in enumerate(names)))
    assert 1.7 < errors[0] / errors[1] < 2.3, errors


def held(fn, cell=H):
    """``fn`` sampled at the start of each ``cell``: the inputs both interfaces see alike."""
    return lambda t: fn(np.floor(np.asarray(t, dtype=float) / cell + 1e-9) * cell)


def controller_inputs(t):
    d = {f"phi[{i}]": 0.3 * np.sin(2.0 * t + i) for i in range(1, N_LINKS)}
    d.update({f"phi_dot[{i}]": 0.6 * np.cos(2.0 * t + i) for i in range(1, N_LINKS)})
    return {**d, "v": 0.1 + 0.05 * np.sin(1.5 * t), "xi": 0.4 * np.sin(0.7 * t)}


def guidance_inputs(t):
    return {"w_x": 0.2 * t, "w_y": 0.4 + 0.3 * np.sin(0.8 * t), "xi": 0.3 * np.cos(0.5 * t)}


def sampled_twin(path, inputs, h, outputs, stop, start):
    """The CS FMU stepped at h with ``inputs(t)`` set at each step: ``outputs`` at each t_k."""
    s = cs_slave(path, start)
    rows = []
    for k in range(int(round(stop / h)) + 1):
        t = k * h
        values = inputs(t)
        s.setReal([s.vr[n] for n in values], [float(v) for v in values.values()])
        rows.append(s.getReal([s.vr[n] for n in outputs]))
        if t < stop - h / 2:
            s.doStep(t, h)
    s.terminate()
    s.freeInstance()
    return np.array(rows)


@pytest.mark.parametrize("component,inputs,outputs,start", [
    ("controller", controller_inputs, ["u[1]", "u[3]", "omega", "gamma"], {}),
    ("guidance", guidance_inputs, ["xi_ref"], {"guidance_law": 1, "ilos_gain": 1.0}),
])
def test_the_me_controller_and_guidance_are_the_limit_of_their_sampled_twins_at_first_order(
        native, component, inputs, outputs, start):
    """doStep is forward Euler of the ME model (with the derivative filter discretised
    backward): against the ME model under CVode (rtol 1e-10, inputs held over 10 ms as the
    twin sees them), the twin's error at h = 10, 1, 0.1 ms falls with h, by 10x per decade
    once h is below the filter's T_f = 10 ms (order 1: 0.85 <= log10 ratio <= 1.15)."""
    stop, inputs = 4.0, held(inputs)
    grid = np.arange(0.0, stop + 1e-9, H)
    values = inputs(grid)
    me = fmpy.simulate_fmu(str(native[component]), fmi_type="ModelExchange", solver="CVode",
                           relative_tolerance=1e-10, stop_time=stop, output_interval=0.1,
                           record_events=False, input=step_signal(grid, values), output=outputs,
                           start_values=start)
    errors = []
    for h in (1e-2, 1e-3, 1e-4):
        twin = sampled_twin(native[component], inputs, h, outputs, stop, start)
        at = [int(round(t / h)) for t in me["time"]]
        errors.append(max(np.max(np.abs(twin[at, j] - me[name])) for j, name in enumerate(outputs)))
    assert errors[0] > errors[1] > errors[2] > 0, errors
    assert 0.85 <= np.log10(errors[1] / errors[2]) <= 1.15, errors


# ----------------------------------------------------------------------------- events
def me_events(native, times, torques, start, stop):
    """The ME plant under CVode with its log: the events it reports and the indicators each
    saw change sign."""
    log: list[str] = []

    def logger(env, name, status, category, message):
        log.append(message.decode() if isinstance(message, bytes) else str(message))

    fmpy.simulate_fmu(str(native["plant"]), fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-8,
                      stop_time=stop, output_interval=H, record_events=False, input=step_signal(times, torques),
                      start_values=start, debug_logging=True, logger=logger, output=["w_x"])
    events = [m for m in log if re.search(r"\] event \d+ at t=", m)]
    return events, sum(int(re.search(r": (\d+) event indicator", m).group(1)) for m in events)


@pytest.mark.slow
@pytest.mark.parametrize("pset", ["stick_slip_gait", "peg_field"])
def test_the_state_events_are_the_band_crossings_and_contact_changes_of_the_cs_run(native, pset):
    """The ME plant's events (stick band entries and exits; peg contact onsets and releases)
    against the sign changes of the same indicators along the CS plant's run at 1 ms (the
    set's torques and values): they fire, and their count is the CS run's within 10 % + 2
    (the runs differ by their integrators' errors; a crossing pair within 1 ms is seen by ME
    alone)."""
    stop = 3.0
    times, torques, start = recorded_torques(native, pset, stop)
    events, crossings = me_events(native, times, torques, start, stop)
    md = read_model_description(str(native["plant"]))
    indicators = [f"event_indicator[{k}]" for k in range(1, md.numberOfEventIndicators + 1)]
    z = plant_cs(native, times, torques, start, substeps=10, read=indicators)
    cs_crossings = int(np.sum((z[1:] > 0) != (z[:-1] > 0)))
    assert cs_crossings >= 20, cs_crossings
    assert abs(crossings - cs_crossings) <= 0.1 * cs_crossings + 2, (crossings, cs_crossings)
    state_events = [m for m in events if " 0 event indicator" not in m]
    assert len(state_events) >= 10


# ----------------------------------------------------------------------------- bad calls
@pytest.fixture
def logged():
    """A list the ME instances made by :func:`me_model` log into; fmpy's process-wide logger
    proxy is handed back to the project's master afterwards."""
    from cosim.instance import claim_logger_proxy
    log: list[str] = []
    yield log
    claim_logger_proxy()


@functools.lru_cache(maxsize=16)
def unzipped(path) -> str:
    """The FMU extracted once per test process."""
    return extract(str(path))


def me_model(path, log: list | None = None):
    """An instantiated fmpy FMU2Model of ``path`` (logging on; its messages appended to ``log``)."""
    from fmpy.fmi2 import defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
    from fmpy.logging import addLoggerProxy
    md = description(path)
    m = FMU2Model(guid=md.guid, unzipDirectory=unzipped(path), modelIdentifier=md.modelExchange.modelIdentifier)
    callbacks = None
    if log is not None:
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(
            lambda env, name, status, category, message: log.append(message.decode()))
        callbacks.allocateMemory, callbacks.freeMemory = defaultCallbacks.allocateMemory, defaultCallbacks.freeMemory
        addLoggerProxy(ctypes.byref(callbacks))
    m.instantiate(loggingOn=True, callbacks=callbacks)
    m.md, m.nx, m.nz = md, md.numberOfContinuousStates, md.numberOfEventIndicators
    return m


def raw(m, name):
    """The FMU's own function (fmpy's wrappers raise on fmi2Error before we see the status);
    its component argument typed as a pointer (fmpy types only the functions of its class)."""
    function = getattr(m.dll, name)
    if function.argtypes is None:
        function.argtypes = {"fmi2DoStep": [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int],
                             "fmi2GetDerivatives": [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t],
                             "fmi2SetFMUstate": [ctypes.c_void_p, ctypes.c_void_p]}[name]
    return function


def initialised_me(path, log=None):
    m = me_model(path, log)
    m.setupExperiment(startTime=0.0)
    m.enterInitializationMode()
    m.exitInitializationMode()
    return m


@pytest.mark.parametrize("component", COMPONENTS)
def test_every_me_call_in_the_wrong_state_is_an_fmi_error_naming_the_call_and_the_mode(native, component, logged):
    """The standard's state machine (FMI 2.0 section 3.2.3) and the counts of every ME call:
    fmi2Error and one logger message naming the call and the mode (or the counts)."""
    path = native[component]
    md = read_model_description(str(path))
    nx, nz = md.numberOfContinuousStates, md.numberOfEventIndicators
    x, z = (ctypes.c_double * (nx + 1))(), (ctypes.c_double * (nz + 1))()
    from fmpy.fmi2 import fmi2EventInfo
    info, no = ctypes.byref(fmi2EventInfo()), ctypes.c_int(0)

    def refused(m, call, *args, said):
        del logged[:]
        assert raw(m, call)(m.component, *args) == 3, call
        assert len(logged) == 1 and call in logged[0] and said in logged[0], (call, logged)

    fresh = me_model(path, logged)
    refused(fresh, "fmi2SetContinuousStates", x, nx, said="not allowed in Instantiated")
    refused(fresh, "fmi2GetDerivatives", x, nx, said="not allowed in Instantiated")
    m = initialised_me(path, logged)                                     # Event Mode
    refused(m, "fmi2GetDerivatives", x, nx + 1, said=f"{nx + 1} derivatives given, but {md.modelName} has {nx}")
    refused(m, "fmi2GetEventIndicators", z, nz + 1, said=f"{nz + 1} event indicators given")
    refused(m, "fmi2GetContinuousStates", x, nx - 1, said=f"{nx - 1} states given")
    refused(m, "fmi2CompletedIntegratorStep", 1, ctypes.byref(no), ctypes.byref(no), said="not allowed in Event Mode")
    refused(m, "fmi2DoStep", ctypes.c_double(0.0), ctypes.c_double(0.01), 1,
            said="instantiated for Model Exchange, not co-simulation")
    assert raw(m, "fmi2NewDiscreteStates")(m.component, info) == 0
    assert raw(m, "fmi2EnterContinuousTimeMode")(m.component) == 0
    refused(m, "fmi2NewDiscreteStates", info, said="not allowed in Continuous-Time Mode")
    refused(m, "fmi2EnterContinuousTimeMode", said="not allowed in Continuous-Time Mode")
    assert raw(m, "fmi2GetContinuousStates")(m.component, x, nx) == 0
    assert raw(m, "fmi2SetContinuousStates")(m.component, x, nx) == 0
    cs = cs_slave(path, {})                        # and the reverse: fmpy's logger, fmi2Error
    assert raw(cs, "fmi2GetDerivatives")(cs.component, x, nx) == 3


@pytest.mark.parametrize("component", COMPONENTS)
@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_a_state_that_is_not_finite_is_refused_naming_it_and_kept_out(native, component, bad, logged):
    m = initialised_me(native[component], logged)
    m.newDiscreteStates()
    m.enterContinuousTimeMode()
    nx = m.nx
    before = (ctypes.c_double * nx)()
    m.getContinuousStates(before, nx)
    x = (ctypes.c_double * nx)(*before)
    x[nx - 1] = bad
    del logged[:]
    assert raw(m, "fmi2SetContinuousStates")(m.component, x, nx) == 3
    name = m.md.derivatives[-1].variable.derivative.name
    assert f"fmi2SetContinuousStates: state {nx} ({name}) = {bad!r} is invalid: a state must be finite" in logged[0]
    after = (ctypes.c_double * nx)()
    m.getContinuousStates(after, nx)
    assert list(after) == list(before)


def test_a_state_that_blows_the_plant_up_is_an_error_naming_the_quantity_and_link_never_a_crash(native, logged):
    """theta_dot[3] = 1e200: its square overflows in the centripetal terms of eq. (4)."""
    m = initialised_me(native["plant"], logged)
    m.newDiscreteStates()
    m.enterContinuousTimeMode()
    nx = m.nx
    x = (ctypes.c_double * nx)()
    m.getContinuousStates(x, nx)
    x[N_LINKS + 2] = 1e200
    assert raw(m, "fmi2SetContinuousStates")(m.component, x, nx) == 0
    dx = (ctypes.c_double * nx)()
    del logged[:]
    assert raw(m, "fmi2GetDerivatives")(m.component, dx, nx) == 3
    assert re.search(r"fmi2GetDerivatives at t=0\.0: der\(theta_dot\[\d\]\) = -?(nan|inf) is not finite: "
                     "the state blows up", logged[-1]), logged


def test_asking_a_pythonfmu_fmu_for_model_exchange_gets_fmpys_own_message(native):
    """The pythonfmu flavour is co-simulation only and does not declare ME."""
    with pytest.raises(Exception, match='FMI type "ModelExchange" is not supported by the FMU'):
        fmpy.simulate_fmu(str(native["pythonfmu_controller"]), fmi_type="ModelExchange", stop_time=0.1)


# ----------------------------------------------------------------------------- fmpy's CLI
def write_csv(path, signal: np.ndarray) -> None:
    names = signal.dtype.names
    lines = [",".join(names)] + [",".join(repr(float(row[n])) for n in names) for row in signal]
    path.write_text("\n".join(lines) + "\n")


def fmpy_cli(fmu, tmp_path, signal, *options) -> np.ndarray:
    """``fmpy simulate <fmu> --interface-type ModelExchange ...`` with ``signal`` as its input
    CSV (fmpy 0.3.32's flag; docs/tools.md quotes the command): the result CSV."""
    import os
    import subprocess
    import sys
    write_csv(tmp_path / "input.csv", signal)
    out = tmp_path / "out.csv"
    fmpy_exe = os.path.join(os.path.dirname(sys.executable), "fmpy")
    proc = subprocess.run([fmpy_exe, "simulate", str(fmu), "--interface-type", "ModelExchange",
                           "--input-file", str(tmp_path / "input.csv"), "--output-file", str(out),
                           "--dont-record-events", *options], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-1000:] + proc.stderr[-1000:]
    return np.genfromtxt(out, delimiter=",", names=True, deletechars="")


@pytest.mark.slow
def test_fmpy_simulate_on_the_command_line_runs_the_plant_as_me_from_a_csv_of_torques(native, tmp_path):
    """CVode (rtol 1e-10) equals the CS plant's Dormand-Prince within 1e-7 of each signal's
    scale, as through the API; Euler at 1 ms within its first-order error (measured 2.7e-2 of
    w_x's scale at 1 ms over 1 s: bound 5e-2)."""
    stop = 1.0
    times, torques, _ = recorded_torques(native, "closed_loop", stop)
    signal = step_signal(times, torques)
    names = ["w_x", "w_y", "theta[1]"]
    cs = plant_cs(native, times, torques, {"integrator": 1, "rtol": 1e-12, "atol": 1e-14}, read=names)
    common = ["--stop-time", str(stop), "--output-variables", *names]
    cvode = fmpy_cli(native["plant"], tmp_path, signal, *common, "--solver", "CVode",
                     "--relative-tolerance", "1e-10", "--output-interval", str(H))
    euler = fmpy_cli(native["plant"], tmp_path, signal, *common, "--solver", "Euler", "--step-size", "1e-3",
                     "--output-interval", "1e-3")
    at = [int(round(t / 1e-3)) for t in times]
    for j, name in enumerate(names):
        scale = np.max(np.abs(cs[:, j]))
        assert np.max(np.abs(cvode[name] - cs[:, j])) <= 1e-7 * scale, name
        assert np.max(np.abs(euler[name][at] - cs[:, j])) <= 5e-2 * scale, name


@pytest.mark.slow
@pytest.mark.parametrize("component,inputs,outputs", [
    ("controller", controller_inputs, ["u[1]", "omega", "gamma"]),
    ("guidance", guidance_inputs, ["xi_ref", "cross_track_error"]),
])
@pytest.mark.parametrize("solver", ["CVode", "Euler"])
def test_fmpy_simulate_on_the_command_line_runs_the_controller_and_guidance_as_me(native, tmp_path, component,
                                                                                  inputs, outputs, solver):
    """From a CSV of held inputs: the command's result is the API's run of the same solver
    (the CSV's numbers are repr's: the same doubles), CVode within 1e-9, Euler exactly."""
    stop, held_inputs = 2.0, held(inputs)
    grid = np.arange(0.0, stop + 1e-9, H)
    signal = step_signal(grid, held_inputs(grid))
    options = ["--stop-time", str(stop), "--solver", solver, "--output-interval", "1e-3",
               "--output-variables", *outputs]
    if solver == "CVode":
        options += ["--relative-tolerance", "1e-8"]
    else:
        options += ["--step-size", "1e-3"]
    cli = fmpy_cli(native[component], tmp_path, signal, *options)
    api = fmpy.simulate_fmu(str(native[component]), fmi_type="ModelExchange", solver=solver, stop_time=stop,
                            output_interval=1e-3, step_size=1e-3 if solver == "Euler" else None,
                            relative_tolerance=1e-8 if solver == "CVode" else None,
                            record_events=False, input=signal, output=outputs)
    for name in outputs:
        assert np.all(np.isfinite(cli[name]))
        assert np.allclose(cli[name], api[name], rtol=1e-9 if solver == "CVode" else 0, atol=1e-12), name


# ----------------------------------------------------------------------------- FMI 3.0, states
@pytest.mark.parametrize("component,start", [
    ("plant", {"w_x_dot_start": 0.8, "theta_dot_start[3]": 0.5, "u[2]": 1.5}),
    ("controller", {"v": 0.3, "phi[2]": 0.1, "xi": 0.2}),
    ("guidance", {"w_y": 0.5, "xi": 0.1, "guidance_law": 1}),
])
def test_the_fmi3_me_interface_gives_the_fmi2_one_bit_for_bit(native, component, start):
    """The same model behind fmi3.c: fmpy's CVode on both ME interfaces, every output alike."""
    runs = [fmpy.simulate_fmu(str(fmu_of(native, component, version)), fmi_type="ModelExchange", solver="CVode",
                              relative_tolerance=1e-8, stop_time=2.0, output_interval=0.01, start_values=start)
            for version in (3, 2)]
    names = [n for n in runs[1].dtype.names if n != "time"]
    assert names
    for name in names:
        assert np.array_equal(runs[0][name], runs[1][name]), name


def test_an_fmu_state_of_the_other_interface_is_refused_and_the_instance_goes_on(native, logged):
    """A CS instance's state set into an ME instance: fmi2Error, a message naming both, and
    the ME instance as it was (it still integrates)."""
    cs = cs_slave(native["plant"], {})
    state = cs.getFMUstate()
    m = initialised_me(native["plant"], logged)
    raw_set = raw(m, "fmi2SetFMUstate")
    del logged[:]
    assert raw_set(m.component, state) == 3
    assert "saved by a co-simulation instance, this one is Model Exchange" in logged[-1]
    m.newDiscreteStates()
    m.enterContinuousTimeMode()
    dx = (ctypes.c_double * m.nx)()
    assert raw(m, "fmi2GetDerivatives")(m.component, dx, m.nx) == 0


# ----------------------------------------------------------------------------- the state machine
I, N, E, C, T = "Instantiated", "Initialization Mode", "Event Mode", "Continuous-Time Mode", "Terminated"
#: the modes each standard allows each Model Exchange call in (FMI 2.0.4 section 3.2.3, FMI 3.0
#: section 3.3.1), written here from the standards' tables, not from the C code
ALLOWED = {
    2: {"fmi2EnterEventMode": {E, C}, "fmi2NewDiscreteStates": {E}, "fmi2EnterContinuousTimeMode": {E},
        "fmi2CompletedIntegratorStep": {C}, "fmi2SetTime": {E, C}, "fmi2SetContinuousStates": {C},
        "fmi2GetDerivatives": {E, C, T}, "fmi2GetEventIndicators": {N, E, C, T},
        "fmi2GetContinuousStates": {N, E, C, T}, "fmi2GetNominalsOfContinuousStates": {I, E, C, T}},
    3: {"fmi3EnterEventMode": {C}, "fmi3UpdateDiscreteStates": {E}, "fmi3EnterContinuousTimeMode": {E},
        "fmi3CompletedIntegratorStep": {C}, "fmi3SetTime": {E, C}, "fmi3SetContinuousStates": {C},
        "fmi3GetContinuousStateDerivatives": {N, E, C, T}, "fmi3GetEventIndicators": {N, E, C, T},
        "fmi3GetContinuousStates": {N, E, C, T}, "fmi3GetNominalsOfContinuousStates": {N, E, C, T}},
}


@functools.lru_cache(maxsize=16)
def description(path):
    return read_model_description(str(path))


def instance_in(path, version, mode, log):
    """A fresh ME instance of ``path`` driven to ``mode`` along the standard's state machine."""
    md = description(path)
    if version == 2:
        m = me_model(path, log)
        steps = {N: [lambda: m.setupExperiment(startTime=0.0), m.enterInitializationMode],
                 E: [m.exitInitializationMode], C: [m.newDiscreteStates, m.enterContinuousTimeMode],
                 T: [m.terminate]}
    else:
        from fmpy.fmi3 import FMU3Model
        m = FMU3Model(guid=md.guid, unzipDirectory=unzipped(path), modelIdentifier=md.modelExchange.modelIdentifier)
        m.instantiate(loggingOn=True, logMessage=lambda env, status, category, message: log.append(message.decode()))
        m.nx, m.nz = md.numberOfContinuousStates, md.numberOfEventIndicators
        steps = {N: [m.enterInitializationMode], E: [m.exitInitializationMode],
                 C: [m.updateDiscreteStates, m.enterContinuousTimeMode], T: [m.terminate]}
    for stage in (N, E, C, T):
        if (I, N, E, C, T).index(stage) > (I, N, E, C, T).index(mode):
            break
        for step in steps[stage]:
            step()
    return m


def call_args(name, m):
    """The call's arguments, with buffers of the right sizes (states: those of a straight snake
    at rest, valid for every FMU)."""
    x, z = (ctypes.c_double * max(m.nx, 1))(), (ctypes.c_double * max(m.nz, 1))()
    flag = ctypes.c_int(0)
    if name == "fmi2NewDiscreteStates":
        from fmpy.fmi2 import fmi2EventInfo
        return [ctypes.byref(fmi2EventInfo())]
    if name == "fmi3UpdateDiscreteStates":
        return [ctypes.byref(ctypes.c_bool()) for _ in range(5)] + [ctypes.byref(ctypes.c_double())]
    if name.endswith("CompletedIntegratorStep"):
        return [1, ctypes.byref(flag), ctypes.byref(flag)] if name.startswith("fmi2") else \
            [True, ctypes.byref(ctypes.c_bool()), ctypes.byref(ctypes.c_bool())]
    if name.endswith("SetTime"):
        return [ctypes.c_double(0.0)]
    if name.endswith("EventIndicators"):
        return [z, m.nz]
    if "States" in name or "Derivatives" in name:
        return [x, m.nx]
    return []


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("component", COMPONENTS)
def test_every_me_call_in_every_mode_is_answered_as_the_standard_says(native, component, version, logged):
    """Every ME call x every mode (Instantiated, Initialization, Event, Continuous-Time,
    Terminated), each on a fresh instance: fmiOK where the standard allows the call, else
    fmiError with one logger message naming the call and the mode (in Initialization Mode the
    states, indicators (and FMI 3.0's derivatives) come from the values set so far)."""
    path = fmu_of(native, component, version)
    for call, allowed in ALLOWED[version].items():
        for mode in (I, N, E, C, T):
            m = instance_in(path, version, mode, logged)
            del logged[:]
            status = getattr(m.dll, call)(m.component, *call_args(call, m))
            if mode in allowed:
                assert status == 0, (call, mode, logged)
            else:
                assert status == 3, (call, mode)
                assert len(logged) == 1 and f"{call} is not allowed in {mode}" in logged[0], (call, mode, logged)
            m.freeInstance()
