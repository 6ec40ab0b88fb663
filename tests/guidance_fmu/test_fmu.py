"""SnakeGuidance.fmu alone: validation, outputs against the geometry, bad input."""
from __future__ import annotations

import math
import re

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from cosim.master import SimulationError, simulate
from tests.helpers import errors, fmu_instance, get, set_refused

LINE = {"wp_count": 2, "wp_x[1]": 0.0, "wp_y[1]": 0.0, "wp_x[2]": 10.0, "wp_y[2]": 0.0,
        "lookahead": 4.0}


def test_the_guidance_fmu_validates(built):
    assert validate_fmu(str(built["guidance"])) == []


def test_outputs_follow_the_inputs(built):
    with fmu_instance(built["guidance"], parameters=LINE) as inst:
        vr = [inst.variables[n].valueReference for n in ("w_x", "w_y", "xi")]
        inst.fmu.setReal(vr, [3.0, 2.0, 0.1])
        xi_ref, e, along, seg = get(inst, "xi_ref", "cross_track_error", "along_track", "segment")
        assert e == 2.0 and along == 3.0 and seg == 1.0
        assert xi_ref == pytest.approx(-math.atan(0.5), rel=1e-15)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_nan_or_inf_input_is_an_fmi_error_naming_it(flavoured, bad):
    flavour, fmus = flavoured
    with fmu_instance(fmus["guidance"], parameters=LINE) as inst:
        step_refusal = set_refused(inst, flavour, inst.variables["w_y"].valueReference, bad)
        assert any(f"w_y={bad!r} is invalid: it must be finite" in m for m in errors(inst))
        with pytest.raises(Exception, match=step_refusal):
            inst.fmu.doStep(0.0, 0.01)
        assert np.all(np.isfinite(get(inst, "xi_ref", "cross_track_error")))


@pytest.mark.parametrize("values,message", [
    ({"guidance.wp_x[2]": 0.0, "guidance.wp_y[2]": 0.0, "guidance.wp_x[1]": 0.0,
      "guidance.wp_y[1]": 0.0}, "wp_x[2], wp_y[2] = (0.0, 0.0) equals waypoint 1"),
    ({"guidance.wp_count": 1}, "wp_count=1.0 is invalid: it must be >= 2"),
    ({"guidance.wp_count": 17}, "wp_count=17.0 is invalid: it must be <= 16"),
    ({"guidance.lookahead": 0.0}, "lookahead=0.0 is invalid: it must be > 0.0"),
    ({"guidance.path_type": 1, "guidance.circle_radius": -1.0},
     "circle_radius=-1.0 is invalid: it must be > 0.0"),
])
def test_degenerate_paths_in_the_system_are_fmi_errors(path_ssp, values, message):
    with pytest.raises((SimulationError, ValueError), match=re.escape(message)):
        simulate(path_ssp, "line", start_values=values, stop_time=0.1)


_ZIGZAG_VALUES = {"guidance.wp_count": 3, "guidance.wp_x[1]": 0.0, "guidance.wp_y[1]": 0.0,
                  "guidance.wp_x[2]": 10.0, "guidance.wp_y[2]": 0.0, "guidance.wp_x[3]": 10.0,
                  "guidance.wp_y[3]": 10.0}


@pytest.mark.parametrize("values,message", [
    ({"guidance.corner_radius": -1.0}, "corner_radius=-1.0 is invalid: it must be >= 0.0"),
    ({"guidance.corner_radius": 11.0},
     "corner_radius=11.0 is too large: the segment from waypoint 1 to 2 is 10 m long, its fillets "
     "need 0 m at waypoint 1 and 11 m at waypoint 2 (R tan(turn / 2))"),
    ({"guidance.wp_x[3]": 0.0, "guidance.wp_y[3]": 0.0, "guidance.corner_radius": 1.0},
     "corner_radius=1.0 is impossible at waypoint 2: the path turns back on itself there (180 deg)"),
    ({"guidance.wp_count": 2, "guidance.closed": True},
     "wp_count=2 is invalid: a closed path needs at least 3 waypoints"),
    ({"guidance.ilos_gain": -0.1}, "ilos_gain=-0.1 is invalid: it must be >= 0.0"),
    ({"guidance.ilos_band": 0.0}, "ilos_band=0.0 is invalid: it must be > 0.0"),
])
def test_bad_paths_and_laws_are_refused_by_both_flavours_naming_the_variable(flavoured, values, message):
    """bad input: a negative corner radius, a fillet that does not fit in its
    segments (a segment shares its length between the fillets at its two ends), a turn back
    that no arc can join, a closed path of two waypoints, a negative sigma; the same words in
    both flavours (SimulationError carries the FMU's log)."""
    _, fmus = flavoured
    with pytest.raises((SimulationError, ValueError), match=re.escape(message)):
        simulate(fmus["path_following_ssp"], "zigzag", start_values={**_ZIGZAG_VALUES, **values},
                 stop_time=0.1)


def test_a_nan_curvature_input_is_refused_naming_it(flavoured):
    flavour, fmus = flavoured
    with fmu_instance(fmus["controller"]) as inst:
        step_refusal = set_refused(inst, flavour, inst.variables["curvature_in"].valueReference,
                                   float("nan"))
        assert any("curvature_in=nan is invalid: it must be finite" in m for m in errors(inst))
        with pytest.raises(Exception, match=step_refusal):
            inst.fmu.doStep(0.0, 0.01)
