"""Pure modules of the snake controller (no FMI): gait (eq. 9-15), PID, hierarchical controller."""
from .controller import HEADING_SIGN, ControllerSettings, HierarchicalController, wrap_angle
from .gait import discrete_shape_parameters, gait_reference, serpenoid_curve, serpenoid_segments
from .pid import PID

__all__ = ["HEADING_SIGN", "ControllerSettings", "HierarchicalController", "PID",
           "discrete_shape_parameters", "gait_reference", "serpenoid_curve",
           "serpenoid_segments", "wrap_angle"]
