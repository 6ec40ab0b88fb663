"""FMI 2.0 co-simulation slave of the hierarchical snake controller (Fig. 10/11): a thin shell
over ``snake_controller.controller``.

Built by ``controller_fmu/build.py`` (pythonfmu); the number of joints n-1 is fixed at build time
and read from ``resources/snake_controller_build.json``. The outputs are computed from the
current inputs (direct feedthrough, declared in ModelStructure); ``do_step`` advances the gait
phase and the PID memories over the communication step with the inputs held.
"""
import json
import os

import numpy as np
from pythonfmu import Fmi2Slave

from snake_controller import fmu_runtime as rt
from snake_controller.controller import ControllerSettings, HierarchicalController

BUILD_CONFIG = "snake_controller_build.json"

#: name -> (unit, description) of the tunable parameters; defaults from ControllerSettings.
PARAMETERS = {
    "alpha": ("rad", "gait amplitude alpha of eq. (14)"),
    "beta": ("rad", "phase lag beta between neighbouring joints, eq. (14)"),
    "omega0": ("rad/s", "nominal gait frequency; with the outer loop omega = omega0 + C_v(v* - v)"),
    "gamma0": ("rad", "nominal gait offset; with the outer loop gamma = gamma0 - C_xi(xi* - xi)"),
    "v_ref": ("m/s", "speed set-point v*"),
    "xi_ref": ("rad", "heading set-point xi*"),
    "Kp_phi": ("N.m/rad", "C_phi proportional gain (paper Kp1)"),
    "Ki_phi": ("N.m/(rad.s)", "C_phi integral gain"),
    "Kd_phi": ("N.m.s/rad", "C_phi derivative gain on phi_dot* - phi_dot (paper Kd1)"),
    "Kp_v": ("s-1.m-1", "C_v proportional gain, (rad/s) per (m/s) (paper Kp2)"),
    "Ki_v": ("s-1.m-1", "C_v integral gain, (rad/s) per m"),
    "Kd_v": ("rad.s-1/(m.s-1)", "C_v derivative gain, rad per (m/s) (paper Kd2)"),
    "Kp_xi": ("1", "C_xi proportional gain, rad of gamma per rad of heading error (paper Kp3)"),
    "Ki_xi": ("1/s", "C_xi integral gain"),
    "Kd_xi": ("s", "C_xi derivative gain (paper Kd3)"),
    "T_f": ("s", "time constant of the outer loops' derivative filter (0: plain difference)"),
}
NONNEGATIVE = {"T_f"}


class SnakeController(Fmi2Slave):
    author = "snake-cosim developers"
    description = ("Hierarchical PID controller of a serpenoid snake gait: inner joint loop "
                   "C_phi, outer speed loop C_v and heading loop C_xi (Fig. 10/11)")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.invalid = {}        # variable -> why its last value was refused (fmu_runtime)
        self.xml_extras = {}     # variable -> unit, min, max, dependencies (for the build)
        with open(os.path.join(self.resources, BUILD_CONFIG)) as f:
            config = json.load(f)
        k = self.n_joints = int(config["n_joints"])
        self.settings = ControllerSettings()
        self.controller = HierarchicalController(k, self.settings)
        # inputs in value-reference order: phi[1..k], phi_dot[1..k], xi, v
        self._in = np.zeros(2 * k + 2)
        self._phi, self._phi_dot = self._in[:k], self._in[k:2 * k]
        self._dirty = True
        self._cache = np.zeros(2 * k + 2)      # outputs: u[1..k], phi_ref[1..k], omega, gamma
        self._declare_variables()
        self._y_vr0 = 2 * k + 2

    def _declare_variables(self):
        k, d = self.n_joints, rt.declare
        inputs = []
        for key, unit, text in (("phi", "rad", "measured relative angle of joint {j}"),
                                ("phi_dot", "rad/s", "measured relative angular velocity of joint {j}")):
            for i in range(k):
                name = f"{key}[{i + 1}]"
                inputs.append(name)
                d(self, "Real", name, "input", self._input_getter(len(inputs) - 1),
                  self._input_setter(len(inputs) - 1, name),
                  start=0.0, unit=unit, description=text.format(j=i + 1))
        for key, unit, text in (("xi", "rad", "measured heading xi of the snake"),
                                ("v", "m/s", "measured forward speed v of the snake")):
            inputs.append(key)
            d(self, "Real", key, "input", self._input_getter(len(inputs) - 1),
              self._input_setter(len(inputs) - 1, key), start=0.0, unit=unit, description=text)
        for i in range(k):
            d(self, "Real", f"u[{i + 1}]", "output", self._output_getter(i),
              unit="N.m", description=f"joint torque command u_{i + 1} = C_phi(phi*_{i + 1} - phi_{i + 1})",
              depends_on=inputs)
        for i in range(k):
            d(self, "Real", f"phi_ref[{i + 1}]", "output", self._output_getter(k + i),
              unit="rad", description=f"gait reference phi*_{i + 1} of eq. (15)",
              depends_on=["xi", "v"])
        d(self, "Real", "omega", "output", self._output_getter(2 * k), unit="rad/s",
          description="gait frequency omega (output of C_v around omega0)", depends_on=["v"])
        d(self, "Real", "gamma", "output", self._output_getter(2 * k + 1), unit="rad",
          description="gait offset gamma (output of C_xi around gamma0)", depends_on=["xi"])
        for name, (unit, text) in PARAMETERS.items():
            d(self, "Real", name, "parameter", (lambda name=name: getattr(self.settings, name)),
              (lambda v, name=name: self._set_parameter(name, v)),
              start=float(getattr(self.settings, name)), unit=unit, description=text,
              min=0.0 if name in NONNEGATIVE else None)
        d(self, "Boolean", "outer_loop", "parameter", lambda: self.settings.outer_loop,
          self._set_outer_loop, start=True,
          description="true: closed loop (C_v, C_xi active); false: open-loop gait omega0, gamma0")

    # ------------------------------------------------------------------ setters (checked)
    def _input_getter(self, j):
        return lambda: self._in[j]

    def _input_setter(self, j, name):
        def setter(value):
            self._in[j] = rt.checked_real(name, value)
            self._dirty = True
        return setter

    def _output_getter(self, j):
        return lambda: self._outputs()[j]

    def _set_parameter(self, name, value):
        setattr(self.settings, name,
                rt.checked_real(name, value, lower=0.0 if name in NONNEGATIVE else None))
        self._dirty = True

    def _set_outer_loop(self, value):
        self.settings.outer_loop = bool(value)
        self._dirty = True

    # ------------------------------------------------------------------ FMI calls
    def _outputs(self):
        """Outputs for the current inputs and state, computed once per change (feedthrough)."""
        if self._dirty:
            k = self.n_joints
            self._evaluated = self.controller.evaluate(
                self._phi, self._phi_dot, self._in[2 * k], self._in[2 * k + 1])
            u, phi_ref, omega, gamma, _ = self._evaluated
            c = self._cache
            c[:k], c[k:2 * k], c[2 * k], c[2 * k + 1] = u, phi_ref, omega, gamma
            self._dirty = False
        return self._cache

    # ------------------------------------------------------------------ block get/set
    def get_real(self, vrs):
        idx = rt.block_indices(vrs, self._y_vr0, self._cache.size)
        if idx is not None:
            return self._outputs()[idx].tolist()
        return super().get_real(vrs)

    def set_real(self, vrs, values):
        if not self.invalid:
            idx = rt.block_indices(vrs, 0, self._in.size)
            v = rt.finite_values(values) if idx is not None else None
            if v is not None:
                self._in[idx] = v
                self._dirty = True
                return
        super().set_real(vrs, values)

    # ------------------------------------------------------------------ FMU state
    def _get_fmu_state(self):
        c = self.controller
        pids = {}
        for key, pid in (("inner", c.inner), ("speed", c.speed), ("heading", c.heading)):
            pids[key] = {k: (None if getattr(pid, k) is None else np.asarray(getattr(pid, k)).tolist())
                         for k in ("integral", "derivative", "_previous_error", "_last_h")}
        return {"inputs": self._in.tolist(), "phase": c.phase, "pids": pids,
                "settings": {k: getattr(self.settings, k) for k in ControllerSettings.names()},
                "invalid": dict(self.invalid)}

    def _set_fmu_state(self, state):
        try:
            c = self.controller
            self._in[:] = state["inputs"]
            c.phase = float(state["phase"])
            for key, pid in (("inner", c.inner), ("speed", c.speed), ("heading", c.heading)):
                for k, value in state["pids"][key].items():
                    if value is None:
                        setattr(pid, k, None)
                    elif pid.size is None or k == "_last_h":
                        setattr(pid, k, float(value))
                    else:
                        setattr(pid, k, np.array(value, dtype=float))
            for k, value in state["settings"].items():
                setattr(self.settings, k, value)
            self.invalid = dict(state["invalid"])
            self._dirty = True
        except Exception as exc:   # never raise into pythonfmu (it would be fatal)
            rt.report_error(self, f"cannot restore the FMU state: {exc!r}")

    @rt.never_raise
    def exit_initialization_mode(self):
        if rt.invalid_settings(self, "initialize"):
            return False
        self.controller.reset()
        self._dirty = True
        return True

    @rt.never_raise
    def do_step(self, current_time, step_size):
        if not rt.check_step(self, current_time, step_size):
            return False
        k = self.n_joints
        self._outputs()                 # evaluates only if an input or parameter changed
        self.controller.advance(self._phi, self._phi_dot, self._in[2 * k], self._in[2 * k + 1],
                                step_size, self._evaluated)
        self._dirty = True
        return True
