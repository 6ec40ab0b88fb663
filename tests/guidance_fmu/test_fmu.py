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
     "circle_radius=-1.0 is invalid: it must be >= 0.0 (its declared min)"),
])
def test_degenerate_paths_in_the_system_are_fmi_errors(path_ssp, values, message):
    with pytest.raises(SimulationError, match=re.escape(message)):
        simulate(path_ssp, "line", start_values=values, stop_time=0.1)
