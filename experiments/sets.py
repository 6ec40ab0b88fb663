"""The experiments of system.ssp: its parameter sets (the paper's three runs, the controller
designed by ``snake-cosim design``, the grounds beyond the paper), their descriptions and the
constants they are made of. ssp.wiring binds them into the archive; the docs' table of sets is
generated from them.

Values are for the controller unless the name says ``plant.``; a per-link plant parameter named
without an index sets every link."""
from __future__ import annotations

import json
import math
from pathlib import Path

from controller_fmu.snake_controller.controller import ControllerSettings

_PAPER = ControllerSettings()
_PAPER_GAIT = {"alpha": _PAPER.alpha, "beta": _PAPER.beta, "omega0": _PAPER.omega0}

#: Parameter sets, bound in the SSD in this order (the first is the default, as in libcosim).
#: Values are for the controller unless the name says ``plant.``.
#: the paper's closed loop (Fig. 12-15): what the closed-loop scenarios and the path following
#: build on
_CLOSED_LOOP = {"outer_loop": True, "v_ref": _PAPER.v_ref, "xi_ref": _PAPER.xi_ref, **_PAPER_GAIT,
                "gamma0": 0.0}
PARAMETER_SETS = {
    "closed_loop": dict(_CLOSED_LOOP),
    "straight_gait": {"outer_loop": False, **_PAPER_GAIT, "gamma0": 0.0},
    "turning_gait": {"outer_loop": False, **_PAPER_GAIT, "gamma0": math.radians(10.0)},
}


#: where ``python -m ssp design --write-gains`` stores the gains of the ``tuned`` set
TUNED_GAINS = Path(__file__).with_name("tuned_gains.json")


def _tuned_gains() -> dict:
    return json.loads(TUNED_GAINS.read_text())["gains"] if TUNED_GAINS.exists() else {}


if _tuned_gains():
    PARAMETER_SETS["tuned"] = {**PARAMETER_SETS["closed_loop"], **_tuned_gains()}

# ---- beyond the paper (plant_fmu/snake_plant/ground.py); docs/beyond.md
#: RK4 sub-step the Coulomb law's default smoothing needs (tests/plant_fmu/test_ground.py)
COULOMB_MAX_STEP = 0.001
#: contact slip smoothing and RK4 sub-step of the peg field (tests/plant_fmu/test_ground.py)
PEG_V_EPS, PEG_MAX_STEP = 0.05, 0.0005
PEG_LATTICE = {"plant.lattice_spacing": 2.0, "plant.lattice_x_min": -30.0,
               "plant.lattice_x_max": 30.0, "plant.lattice_y_min": -3.0,
               "plant.lattice_y_max": 3.0, "plant.lattice_r": 0.2}
#: the slope_traverse set's plane: 5 degrees, downhill towards -y (across the closed loop's
#: heading pi/4)
SLOPE = math.radians(5.0)
#: the slope_rest set's plane: 5 degrees downhill along the snake (+x), inside the default
#: friction angles atan(mu_t = 0.1) = 5.7 deg and atan(mu_s_t = 0.15) = 8.5 deg, where the
#: regularised Coulomb law creeps (tests/plant_fmu/test_stiction.py)
REST_SLOPE = math.radians(5.0)
PARAMETER_SETS.update({
    "coulomb_gait": {**PARAMETER_SETS["straight_gait"], "plant.friction_law": 1,
                     "plant.max_step": COULOMB_MAX_STEP},
    "friction_patch": {**PARAMETER_SETS["closed_loop"], "plant.patch_count": 1,
                       "plant.patch_x_min[1]": 6.0, "plant.patch_x_max[1]": 1000.0,
                       "plant.patch_y_min[1]": -1000.0, "plant.patch_y_max[1]": 1000.0,
                       "plant.patch_c_t[1]": 0.4, "plant.patch_c_n[1]": 4.0},
    "peg_field": {**PARAMETER_SETS["straight_gait"], "plant.c_t": 1.0, "plant.c_n": 1.0,
                  **PEG_LATTICE, "plant.v_eps": PEG_V_EPS, "plant.max_step": PEG_MAX_STEP},
    "slope_traverse": {**PARAMETER_SETS["closed_loop"], "plant.slope": SLOPE,
                       "plant.slope_direction": -math.pi / 2},
})
#: the snakeskin set's coefficients: Hu et al., PNAS 106 (2009), milk snakes: forward, backward,
#: transverse (this project's normal)
SNAKESKIN = {"plant.mu_f": 0.11, "plant.mu_b": 0.14, "plant.mu_n": 0.20}
PARAMETER_SETS.update({
    "stick_slip_gait": {**PARAMETER_SETS["coulomb_gait"], "plant.friction_law": 3},
    "snakeskin_gait": {**PARAMETER_SETS["coulomb_gait"], "plant.friction_law": 5, **SNAKESKIN},
    "slope_rest": {**PARAMETER_SETS["coulomb_gait"], "plant.friction_law": 3, "controller.alpha": 0.0,
                   "plant.slope": REST_SLOPE, "plant.slope_direction": 0.0},
})

#: the paper's three runs keep the paper's integration, fixed-step RK4 (their data in tests/data
#: is the regression anchor); every other set runs the plant's default, the adaptive dopri5,
#: and says so: a tool that starts from the default set's values and applies a set over them
#: (fmpy's container FMU) would else run it with the default set's RK4
PAPER_SETS = ("closed_loop", "straight_gait", "turning_gait")
for _name, _values in PARAMETER_SETS.items():
    _values["plant.integrator"] = 0 if _name in PAPER_SETS else 1

SCENARIO_DESCRIPTIONS = {
    "closed_loop": "paper Fig. 12-15: speed and heading loops on, v* = 1 m/s, xi* = pi/4",
    "straight_gait": "paper Fig. 8: open-loop gait, omega = 3 rad/s, gamma = 0 (straight line)",
    "turning_gait": "paper Fig. 9: open-loop gait, omega = 3 rad/s, gamma = 10 deg (circle)",
    "tuned": "closed loop as closed_loop with the gains designed by python -m ssp design",
    "coulomb_gait": "the paper's open-loop gait on dry ground: anisotropic Coulomb friction "
                    "mu_t = 0.1, mu_n = 0.5 (plant max_step 1 ms)",
    "friction_patch": "closed loop crossing, at x = 6 m, onto ground with c_t = 0.4, c_n = 4",
    "peg_field": "the paper's open-loop gait on isotropic ground (c_t = c_n = 1) among a 2 m "
                 "lattice of pegs (radius 0.2 m) in rows y = -3, -1, 1, 3 m (plant max_step "
                 "0.5 ms, v_eps 0.05 m/s)",
    "slope_traverse": "the closed loop crossing a 5 deg slope whose downhill points to -y",
    "stick_slip_gait": "coulomb_gait's gait and ground with stiction: Karnopp's stick-slip law, "
                       "static mu_s_t = 0.15, mu_s_n = 0.6 below v_stick = 1 mm/s",
    "snakeskin_gait": "the paper's open-loop gait on snakeskin: dry friction forward mu_f = 0.11, backward "
                      "mu_b = 0.14, sideways mu_n = 0.20 (Hu et al., PNAS 2009; plant max_step 1 ms)",
    "slope_rest": "the snake at rest (gait amplitude 0) on stick_slip_gait's ground tilted 5 deg "
                  "along its axis: it stays put (friction_law = 1, the regularised Coulomb law, "
                  "creeps downhill at 13 mm/s)",
}


