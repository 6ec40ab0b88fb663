"""SnakeController.fmu: the FMI 2.0 co-simulation shell of ``snake_controller.controller``
(the hierarchical controller of Fig. 10/11).

The interface is the variable table ``snake_controller.variables.TABLE``. The outputs are
computed from the current inputs (direct feedthrough, declared in ModelStructure), once per
change; ``do_step`` advances the gait phase and the loop memories over the communication step
with the inputs held. Both are computed by the compiled kernel (``snake_controller/kernel.c``)
where it was built, loads and covers the controller, else by the numpy controller; the
read-only variable ``kernel`` and the log say which.
"""
import os

from snake_controller import fmu_runtime as rt
from snake_controller.controller import ControllerSettings, HierarchicalController
from snake_controller.heading import PIDHeading, unreachable_curvature
from snake_controller.kernel import select_controller
from snake_controller.variables import TABLE

#: the settings that are Boolean parameters (the table's type says so, not a list here)
BOOLEAN_SETTINGS = frozenset(row.name for row in TABLE if row.type == "Boolean")


class SnakeController(rt.TableSlave):
    description = ("Hierarchical PID controller of a serpenoid snake gait: inner joint loop "
                   "C_phi, outer speed loop C_v and heading loop C_xi (Fig. 10/11)")
    TABLE = TABLE

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        k = self.n_joints = self.sizes["k"]
        self.settings = ControllerSettings()
        self.controller = HierarchicalController(
            k, self.settings, heading_law=rt.extension(self.build_config, "heading_law", PIDHeading))
        lay_in = self.input_layout
        self._phi, self._phi_dot = self.inputs[lay_in["phi"]], self.inputs[lay_in["phi_dot"]]
        self._xi, self._v = lay_in["xi"].start, lay_in["v"].start
        self._xi_ref_in, self._v_ref_in = lay_in["xi_ref_in"].start, lay_in["v_ref_in"].start
        self._kappa = lay_in["curvature_in"].start
        self._warned_curvature = False      # the unreachable curvature is logged once per run
        contact = (self.inputs[lay_in["contact_force_t"]], self.inputs[lay_in["contact_force_n"]])
        self._step, self._kernel_reason = select_controller(
            self.controller, self.output_layout, self.outputs, self._phi, self._phi_dot, contact,
            folder=os.path.join(self.resources, "snake_controller"),   # this FMU's, not the first
            why_not_built=self.build_config.get("native", {}).get("reason"))
        self.calculated["kernel"][0] = rt.KERNEL_CODES[self._step.name]
        self._dirty = True

    # ------------------------------------------------------------------ table hooks
    def inputs_changed(self):
        """New measurements or set-points: the outputs are recomputed when next read."""
        self._dirty = True

    def parameter_changed(self, name):
        """A gain, gait or set-point parameter changed: the controller takes the new settings."""
        if name != "reference_source":
            value = self.parameters[name][0]
            setattr(self.settings, name, bool(value) if name in BOOLEAN_SETTINGS else float(value))
            self._step.settings_changed()
        self._dirty = True

    def _references_from_inputs(self):
        """With reference_source = 1 the set-points come from the inputs (a guidance)."""
        if self.parameters["reference_source"][0] == 1:
            self.settings.xi_ref = float(self.inputs[self._xi_ref_in])
            self.settings.v_ref = float(self.inputs[self._v_ref_in])
            self._step.settings_changed()

    def current_outputs(self):
        """Outputs for the current inputs and state, computed once per change (feedthrough)."""
        if self._dirty:
            self._references_from_inputs()
            kappa = float(self.inputs[self._kappa])
            self._step.evaluate(self.inputs[self._xi], self.inputs[self._v], kappa)
            self._dirty = False
            self._check_curvature(kappa)
        return self.outputs

    def _check_curvature(self, kappa):
        """Log (once per run) a path curvature beyond the snake's reach at gamma_max."""
        warning = None if self._warned_curvature else unreachable_curvature(kappa, self.settings)
        if warning is not None:
            self.log(f"[{self.instance_name}] {warning}", rt.Fmi2Status.warning)
            self._warned_curvature = True

    # ------------------------------------------------------------------ FMI calls
    @rt.never_raise
    def exit_initialization_mode(self):
        """Reset the controller's phase and memories; False (fmi2Error) with the reason logged
        where a value is refused."""
        if self.invalid_settings("initialize"):
            return False
        self._step.reset()
        self._warned_curvature = False
        self._dirty = True
        self.log_kernel("controller step", self._kernel_reason)
        return True

    @rt.never_raise
    def do_step(self, current_time, step_size):
        """Advance the gait phase and the PID memories by ``step_size``; False (fmi2Discard) with
        the reason on invalid settings."""
        if not self.check_step(current_time, step_size):
            return False
        self.current_outputs()          # evaluates only if an input or parameter changed
        self._step.advance(step_size)   # from that evaluation, the inputs held over the step
        self._dirty = True
        return True

    # ------------------------------------------------------------------ FMU state
    def get_model_state(self):
        """The phase and the PID memories, for the FMU state."""
        return self._step.get_state()

    def set_model_state(self, state):
        """Restore the phase and the PID memories of a saved FMU state."""
        for name in self.parameters:
            self.parameter_changed(name)
        self._step.set_state(state)
        self._dirty = True
