"""The systems, declared once: system.ssp (Fig. 11: plant and controller) and
path_following.ssp (plant, LOS guidance, controller): components, connections, parameter sets,
experiment.

Everything else (the SSD, the .ssv files, the master's transfer order, the docs' scenario
table) is generated from these declarations.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from controller_fmu.spec import SPEC as CONTROLLER_SPEC
from experiments.obstacles import OBSTACLE_DESCRIPTIONS, OBSTACLE_SETS, OBSTACLE_STOP_TIME
from experiments.paths import PATH_DESCRIPTIONS, PATH_SETS
from experiments.sets import PARAMETER_SETS, SCENARIO_DESCRIPTIONS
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
        plant's table sized by the links), then the FMU's start value of every variable another
        set of the system names and this one does not: each set is whole, so a tool that applies
        a set over the default set's values (fmpy's container) runs the same as one that applies
        it over the FMUs' starts."""
        values = self._named_values(name, n_links)
        for other in self.parameter_sets:
            for comp, named in self._named_values(other, n_links).items():
                for var in named:          # in the other set's order: the same archive every build
                    if var not in values[comp]:
                        values[comp][var] = _start_value(self.components[comp], var)
        return values

    def _named_values(self, name: str, n_links: int) -> dict[str, dict[str, object]]:
        """The values the set itself gives (see :meth:`parameter_set_values`)."""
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


def _start_value(spec, var: str) -> object:
    """The start value the FMU declares for ``var`` (``name`` or ``name[i]``: its table row's)."""
    name, _, index = var.partition("[")
    row = next(r for r in spec.table if r.name == name)
    return row.start_of(int(index.rstrip("]")) - 1) if index else row.start


SNAKE_ROBOT = System("system", SYSTEM_NAME, "Snake robot with hierarchical PID control (paper Fig. 11)",
                     COMPONENTS, connections, PARAMETER_SETS, SCENARIO_DESCRIPTIONS)


def parameter_set_values(name: str, n_links: int) -> dict[str, dict[str, object]]:
    """The values of a set of system.ssp (see :meth:`System.parameter_set_values`)."""
    return SNAKE_ROBOT.parameter_set_values(name, n_links)


# ---- path following: plant, guidance, controller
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


PATH_FOLLOWING = System("path_following", "SnakePathFollowing",
                        "Snake robot following a path: plant, LOS guidance, hierarchical controller",
                        {"plant": PLANT_SPEC, "guidance": GUIDANCE_SPEC, "controller": CONTROLLER_SPEC},
                        path_following_connections, PATH_SETS,
                        PATH_DESCRIPTIONS, stop_time=80.0)


# ---- obstacle-aided locomotion: Fig. 11 and the contact forces
#: the plant's contact sensing the contact gait reads (the controller's inputs of the same names)
CONTACT_SIGNALS = ("contact_force_t", "contact_force_n")


def obstacle_aided_connections(n_links: int) -> list[Connection]:
    """Fig. 11, and the pegs' force on each link from the plant to the controller's contact
    inputs (the contact-aware gait's). Signal-flow order."""
    plant_out = [w for w in connections(n_links) if w.start_element == "plant"]
    contact = [Connection("plant", f"{key}[{i}]", "controller", f"{key}[{i}]")
               for key in CONTACT_SIGNALS for i in range(1, n_links + 1)]
    torques = [w for w in connections(n_links) if w.start_element == "controller"]
    return plant_out + contact + torques


OBSTACLE_AIDED = System("obstacle_aided", "SnakeObstacleAided",
                        "Snake robot pushing off pegs: plant with contact sensing, controller with "
                        "the contact-aware gait", COMPONENTS, obstacle_aided_connections,
                        OBSTACLE_SETS, OBSTACLE_DESCRIPTIONS, stop_time=OBSTACLE_STOP_TIME)

#: every system the build packages, by archive stem
SYSTEMS = {s.archive: s for s in (SNAKE_ROBOT, PATH_FOLLOWING, OBSTACLE_AIDED)}

#: every FMU's build spec, by model identifier (the archive's resources/<identifier>.fmu)
SPECS = {spec.identifier: spec for spec in (PLANT_SPEC, CONTROLLER_SPEC, GUIDANCE_SPEC)}
