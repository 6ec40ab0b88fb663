"""The systems, declared once: system.ssp (Fig. 11: plant and controller) and
path_following.ssp (plant, LOS guidance, controller): components, connections, parameter sets,
experiment.

Everything else (the SSD, the .ssv files, the master's transfer order, the docs' scenario
table) is generated from these declarations.
"""
from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from controller_fmu.snake_controller.controller import ControllerSettings
from controller_fmu.spec import SPEC as CONTROLLER_SPEC
from guidance_fmu.spec import SPEC as GUIDANCE_SPEC
from plant_fmu.snake_plant.model import SnakeParameters
from plant_fmu.spec import SPEC as PLANT_SPEC

SYSTEM_NAME = "SnakeRobot"
START_TIME = 0.0
STOP_TIME = 20.0
STEP_SIZE = 0.01   # communication step [s]; tests/ssp show < 0.5 % change when halved

#: DefaultExperiment written into both FMUs (pythonfmu's DefaultExperiment) and the SSD
DEFAULT_EXPERIMENT = {"start_time": START_TIME, "stop_time": STOP_TIME, "step_size": STEP_SIZE}

#: component name -> build spec of its FMU (resources/<spec.identifier>.fmu), in SSD order
COMPONENTS = {"plant": PLANT_SPEC, "controller": CONTROLLER_SPEC}


@dataclass(frozen=True)
class Connection:
    start_element: str
    start_connector: str
    end_element: str
    end_connector: str


def connections(n_links: int) -> list[Connection]:
    """Fig. 11: phi, phi_dot, xi, v from the plant to the controller; u from C_phi to the plant.

    Listed in signal-flow order (plant outputs first): a master that transfers connections one
    by one in this order (fmpy's container does) gives u = C(y) of the same instant."""
    joints = range(1, n_links)
    wires = []
    for key in ("phi", "phi_dot"):
        wires += [Connection("plant", f"{key}[{i}]", "controller", f"{key}[{i}]") for i in joints]
    wires += [Connection("plant", "xi", "controller", "xi"), Connection("plant", "v", "controller", "v")]
    wires += [Connection("controller", f"u[{i}]", "plant", f"u[{i}]") for i in joints]
    return wires


#: The paper's plant (Section III-V): applies to every scenario.
PAPER_PLANT = SnakeParameters.DEFAULTS
#: the plant's per-link parameters (its table's rows sized by the links): a set names them
#: without an index for every link
PER_LINK = {row.name for row in PLANT_SPEC.table if row.causality == "parameter" and row.size == "n"}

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


# ----------------------------------------------------------------------------- systems
@dataclass(frozen=True)
class System:
    """One SSP package's system: its components (SSD order), wiring, experiment and sets."""
    archive: str                 # file stem: <archive>.ssp, and the container <name>.fmu
    name: str                    # the SSD's system name
    description: str
    components: dict             # component -> FmuSpec
    wire: Callable[[int], list[Connection]]   # n_links -> [Connection], in signal-flow order
    parameter_sets: dict         # set -> {"[component.]variable": value}; first = default
    descriptions: dict
    stop_time: float = STOP_TIME
    default_component: str = "controller"   # of set values without a component prefix

    def connections(self, n_links: int) -> list[Connection]:
        """The system's connections for a snake of ``n_links`` links, in signal-flow order."""
        return self.wire(n_links)

    def experiment(self) -> dict:
        """The DefaultExperiment of the system's SSD."""
        return {"start_time": START_TIME, "stop_time": self.stop_time, "step_size": STEP_SIZE}

    def parameter_set_values(self, name: str, n_links: int) -> dict[str, dict[str, object]]:
        """{component: {variable: value}} of a set: the paper's plant per link, then the set's
        values (``component.variable``, or the default component's; a per-link plant parameter
        without an index, e.g. ``plant.c_n`` or ``plant.mu_n``, sets every link: any row of the
        plant's table sized by the links)."""
        if name not in self.parameter_sets:
            raise KeyError(f"parameter set {name!r} is unknown; known: {', '.join(self.parameter_sets)}")
        links = range(1, n_links + 1)
        values: dict[str, dict[str, object]] = {comp: {} for comp in self.components}
        values["plant"] = {f"{key}[{i}]": value for key, value in PAPER_PLANT.items() for i in links}
        for key, value in self.parameter_sets[name].items():
            comp, _, var = key.rpartition(".")
            comp = comp or self.default_component
            if comp == "plant" and var in PER_LINK:
                values["plant"].update({f"{var}[{i}]": value for i in links})
            else:
                values[comp][var] = value
        return values


SNAKE_ROBOT = System("system", SYSTEM_NAME, "Snake robot with hierarchical PID control (paper Fig. 11)",
                     COMPONENTS, connections, PARAMETER_SETS, SCENARIO_DESCRIPTIONS)


def parameter_set_values(name: str, n_links: int) -> dict[str, dict[str, object]]:
    """The values of a set of system.ssp (see :meth:`System.parameter_set_values`)."""
    return SNAKE_ROBOT.parameter_set_values(name, n_links)


# ---- path following: plant, guidance, controller (issue #13)
def path_following_connections(n_links: int) -> list[Connection]:
    """Fig. 11, and the guidance between them: plant (w_x, w_y, xi) -> guidance; guidance
    (xi_ref, v_ref, curvature) -> controller's set-point and feed-forward inputs. Signal-flow
    order."""
    plant_out = [w for w in connections(n_links) if w.start_element == "plant"]
    to_guidance = [Connection("plant", k, "guidance", k) for k in ("w_x", "w_y", "xi")]
    set_points = [Connection("guidance", "xi_ref", "controller", "xi_ref_in"),
                  Connection("guidance", "v_ref", "controller", "v_ref_in"),
                  Connection("guidance", "curvature", "controller", "curvature_in")]
    torques = [w for w in connections(n_links) if w.start_element == "controller"]
    return plant_out + to_guidance + set_points + torques


def _waypoints(points) -> dict:
    out: dict[str, float] = {"guidance.path_type": 0, "guidance.wp_count": len(points)}
    for k, (x, y) in enumerate(points, start=1):
        out[f"guidance.wp_x[{k}]"], out[f"guidance.wp_y[{k}]"] = float(x), float(y)
    return out


_FOLLOW = {**_CLOSED_LOOP, "reference_source": 1, "guidance.lookahead": 5.0, "guidance.speed": 1.0}
#: plain LOS as it was before integral LOS and the curvature feed-forward (the *_los sets)
PLAIN_LOS = {"guidance.guidance_law": 0, "curvature_feedforward": False}
#: the best law: integral LOS (sigma 0.3 m/s, integrating within 0.75 m of the path) with the
#: controller's curvature feed-forward (docs/path-following.md, the report's comparison)
BEST_LAW = {"guidance.guidance_law": 1, "guidance.ilos_gain": 0.3, "guidance.ilos_band": 0.75,
            "curvature_feedforward": True}
#: the zig-zag's fillets: 10 m, five times the smallest turning radius at gamma_max (2.0 m) and
#: within its segments (tangent lengths 7.2 m and 10 m of 22.4 m and 28.3 m); the report's
#: comparison: 8 m and 12 m leave larger errors near the corners
ZIGZAG_CORNER_RADIUS = 10.0
_OFFSET = 2.0 * math.sqrt(2.0)      # the line y = x + 2 sqrt(2) passes 2 m from the origin
_LINE = _waypoints([(-10.0, -10.0 + _OFFSET), (150.0, 150.0 + _OFFSET)])
_ZIGZAG = _waypoints([(0, 0), (20, 10), (40, -10), (60, 10), (80, -10)])
_CIRCLE = {"guidance.path_type": 1, "guidance.circle_x": 0.0, "guidance.circle_y": 10.0,
           "guidance.circle_radius": 10.0, "guidance.circle_direction": 1}
#: the line's plane tilted 5 degrees, downhill to the right of the path (across it, -45 deg)
_ACROSS_SLOPE = {"plant.slope": SLOPE, "plant.slope_direction": -math.pi / 4}
PATH_SETS = {
    "line": {**_FOLLOW, **BEST_LAW, **_LINE},
    "zigzag": {**_FOLLOW, **BEST_LAW, **_ZIGZAG, "guidance.corner_radius": ZIGZAG_CORNER_RADIUS},
    "circle": {**_FOLLOW, **BEST_LAW, **_CIRCLE},
    "line_slope": {**_FOLLOW, **BEST_LAW, **_LINE, **_ACROSS_SLOPE},
    "line_los": {**_FOLLOW, **PLAIN_LOS, **_LINE},
    "zigzag_los": {**_FOLLOW, **PLAIN_LOS, **_ZIGZAG},
    "circle_los": {**_FOLLOW, **PLAIN_LOS, **_CIRCLE},
    "line_slope_los": {**_FOLLOW, **PLAIN_LOS, **_LINE, **_ACROSS_SLOPE},
}
_BEST = "integral LOS with curvature feed-forward"
PATH_DESCRIPTIONS = {
    "line": f"a straight line at 45 deg, 2 m to the left of the snake's start ({_BEST})",
    "zigzag": "an open zig-zag of 5 waypoints, 20 m apart in x, +-10 m in y, its corners "
              f"filleted with 10 m arcs ({_BEST})",
    "circle": f"a circle of radius 10 m around (0, 10), counter-clockwise, through the start ({_BEST})",
    "line_slope": f"the line across a 5 deg slope, downhill to the right of the path ({_BEST})",
    "line_los": "the line with plain LOS (no integral, no feed-forward)",
    "zigzag_los": "the zig-zag with sharp corners and plain LOS",
    "circle_los": "the circle with plain LOS",
    "line_slope_los": "the line across the 5 deg slope with plain LOS",
}


PATH_FOLLOWING = System("path_following", "SnakePathFollowing",
                        "Snake robot following a path: plant, LOS guidance, hierarchical controller",
                        {"plant": PLANT_SPEC, "guidance": GUIDANCE_SPEC, "controller": CONTROLLER_SPEC},
                        path_following_connections, PATH_SETS,
                        PATH_DESCRIPTIONS, stop_time=80.0)

#: every system the build packages, by archive stem
SYSTEMS = {s.archive: s for s in (SNAKE_ROBOT, PATH_FOLLOWING)}

#: every FMU's build spec, by model identifier (the archive's resources/<identifier>.fmu)
SPECS = {spec.identifier: spec for spec in (PLANT_SPEC, CONTROLLER_SPEC, GUIDANCE_SPEC)}
