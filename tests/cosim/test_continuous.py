"""The closed loop as one ODE (cosim.continuous: every component through Model Exchange, one
event-locating DOP853) against the co-simulation, which samples the loop at h and must converge
to it at first order in h (zero-order hold of every signal over a step).

"Distance" is the path length of the centre of mass over the run; errors are the largest
distance between the two centres of mass at the output points."""
from __future__ import annotations

import numpy as np
import pytest

from cosim.continuous import NoModelExchange, continuous_run
from cosim.master import simulate
from studies.continuous import deviation as distance_to
from studies.continuous import path_length


@pytest.fixture(scope="module")
def native(built):
    if built["flavour"] != "native":
        pytest.skip("no native build here: the pythonfmu flavour has no Model Exchange")
    return built


def deviation(cosim, reference, h) -> float:
    """The largest distance between the two centres of mass (studies.continuous.deviation)."""
    return float(distance_to(cosim, reference, h).max())


def test_the_continuous_reference_is_converged_in_its_own_tolerance(native):
    """rtol 1e-9 against 1e-11: the reference's own error is far below the bounds below."""
    a = continuous_run(native["ssp"], "closed_loop", stop_time=3.0)
    b = continuous_run(native["ssp"], "closed_loop", stop_time=3.0, rtol=1e-11, atol=1e-13)
    assert deviation(a, b, 0.01) <= 1e-7 * path_length(b)


@pytest.mark.slow
@pytest.mark.parametrize("pset", ["closed_loop", "coulomb_gait", "stick_slip_gait"])
def test_the_cosimulation_converges_to_the_continuous_loop_at_first_order(native, pset):
    """h = 10, 1, 0.1 ms over 10 s: the error falls 10x per decade (order 1: ratio in [7, 13])
    and at h = 0.1 ms it is within 1e-3 of the distance travelled (measured over 20 s:
    2.4e-5, 3.2e-4, 3.1e-4; make report)."""
    reference = continuous_run(native["ssp"], pset, stop_time=10.0)
    errors = [deviation(simulate(native["ssp"], pset, stop_time=10.0, step_size=h), reference, h)
              for h in (1e-2, 1e-3, 1e-4)]
    assert 7 <= errors[0] / errors[1] <= 13 and 7 <= errors[1] / errors[2] <= 13, errors
    assert errors[2] <= 1e-3 * path_length(reference), (errors, path_length(reference))
    if pset == "stick_slip_gait":
        assert reference["events"][-1] >= 50         # the stick band is entered and left


@pytest.mark.slow
def test_the_peg_field_converges_too_over_the_horizon_its_contacts_allow(native):
    """Contacts make the peg field sensitive: a sampling error grows along the contact
    sequence (measured: at h = 0.1 ms the run stays within 1e-3 of the distance until
    t = 13.4 s, then departs; at 0.05 ms until 15.5 s). Over 5 s: order 1 (halving h halves
    the error, ratio in [1.7, 2.3]) and within 1e-3 of the distance at h = 0.05 ms (at
    0.1 ms: 1.01e-3, just over: docs/limits.md)."""
    reference = continuous_run(native["ssp"], "peg_field", stop_time=5.0)
    errors = [deviation(simulate(native["ssp"], "peg_field", stop_time=5.0, step_size=h), reference, h)
              for h in (1e-4, 5e-5)]
    assert 1.7 <= errors[0] / errors[1] <= 2.3, errors
    assert errors[1] <= 1e-3 * path_length(reference), (errors, path_length(reference))
    assert reference["events"][-1] >= 20             # contact onsets and releases


def test_an_archive_of_pythonfmu_fmus_is_refused_naming_the_component(native):
    with pytest.raises(NoModelExchange, match="component 'plant': SnakePlant.fmu has no Model Exchange"):
        continuous_run(native["pythonfmu_ssp"], "closed_loop", stop_time=0.1)


def omsimulator_or_skip():
    from snake_system.runners.common import ToolUnavailable
    from snake_system.runners.omsimulator import omsimulator_home
    try:
        omsimulator_home()
    except ToolUnavailable as exc:
        pytest.skip(str(exc))


@pytest.mark.slow
@pytest.mark.cross_tool
def test_omsimulator_runs_plant_and_controller_as_me_in_a_strongly_coupled_system(native):
    """OMSimulator's SC system with its Euler at 0.1 ms: within its first-order error of the
    continuous loop (measured 1.6e-4 m over 1.5 m in 2 s, and 2.1e-4 of the distance at 0.2 ms:
    first order; 5.7e-4 m over 4.8 m in 5 s: bound 1e-3 of the distance)."""
    from snake_system.runners.omsimulator import run_omsimulator_sc
    omsimulator_or_skip()
    reference = continuous_run(native["ssp"], "closed_loop", stop_time=2.0)
    sc = run_omsimulator_sc(native["ssp"], "closed_loop", 2.0, "euler", 1e-4)
    step = float(sc["time"][1] - sc["time"][0])
    assert abs(step - 1e-4) < 1e-12
    assert deviation(sc, reference, step) <= 1e-3 * path_length(reference)


@pytest.mark.slow
@pytest.mark.cross_tool
def test_omsimulator_sc_with_cvode_still_departs_from_the_continuous_loop(native):
    """What docs/tools.md reports: OMSimulator's SC system with CVODE (tolerance 1e-8) lands
    2 % (2 s) to 3 % (5 s) of the distance away from the continuous loop, which its Euler,
    fmpy's CVode on each FMU and our continuous loop agree on; it does not converge as its
    tolerance falls (1e-4: 0.28 m, 1e-8: 0.15 m, 1e-10: 0.12 m over 5 s). A failure here
    means OMSimulator now integrates the loop right: update docs/tools.md and this test."""
    from snake_system.runners.omsimulator import run_omsimulator_sc
    omsimulator_or_skip()
    reference = continuous_run(native["ssp"], "closed_loop", stop_time=2.0)
    sc = run_omsimulator_sc(native["ssp"], "closed_loop", 2.0, "cvode", 1e-8)
    at = np.searchsorted(sc["time"], reference["time"] - 1e-9)
    gap = np.max(np.hypot(sc["plant.w_x"][at] - reference["plant.w_x"], sc["plant.w_y"][at] - reference["plant.w_y"]))
    assert gap > 1e-2 * path_length(reference)


def test_a_set_value_the_fmu_type_cannot_take_is_refused_naming_it(native, tmp_path):
    """A Boolean spelt otherwise is an error naming the file and the value (the archive reader's
    schema check), not a silent false; what passes it, the FMUs get through cosim.values' parse."""
    import zipfile
    bad = tmp_path / "system.ssp"
    with zipfile.ZipFile(native["ssp"]) as zin, zipfile.ZipFile(bad, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == "resources/closed_loop_controller.ssv":
                data = data.replace(b'<ssv:Boolean value="true"', b'<ssv:Boolean value="yes"', 1)
            zout.writestr(item, data)
    with pytest.raises(ValueError, match="closed_loop_controller.ssv is not a valid SSP parameter set.*'yes'"):
        continuous_run(bad, "closed_loop", stop_time=0.1)
