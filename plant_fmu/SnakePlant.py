"""SnakePlant.fmu: the FMI 2.0 co-simulation shell of ``snake_plant.model``.

The interface is the variable table ``snake_plant.variables.TABLE``; the equations, defaults and
outputs are the model's. This shell only moves values between the two: the parameters into a
SnakeModel at initialisation, the torques u into the model's step, the state into the outputs.
Integration inside ``do_step``, the torques u held over the communication step (zero-order
hold): Dormand-Prince 5(4) under error control (``integrator`` = 1, the default) or classical
RK4 with ceil(h / max_step) equal sub-steps (``integrator`` = 0). The step and the outputs are
computed by the compiled kernel (``snake_plant/kernel.c``) where it was built, loads and covers
the model, else by the numpy model; the read-only variable ``kernel`` and the log say which.
"""
import math
import os

import numpy as np

from snake_plant import fmu_runtime as rt
from snake_plant.ground import FRICTION_LAWS, STICTION_LAWS, stiction_with_rk4
from snake_plant.kernel import select_plant
from snake_plant.messages import say
from snake_plant.model import INTEGRATORS, MAX_ADAPTIVE_STEPS, ModelInputError, OutputMap, SnakeModel, SnakeParameters
from snake_plant.scenery import ground_settings
from snake_plant.stability import peg_overlap, rk4_warnings
from snake_plant.variables import MODEL_PARAMETERS, TABLE


def gave_up(before, after, t, h, p) -> str:
    """Why the adaptive integrator gave up on the step from t (h), from what it measured:
    its step budget spent, or its step vanished (the counters before and after the step)."""
    taken, rejected = int(after[1] - before[1]), int(after[2] - before[2])
    common = dict(t=t, h=h, rtol=p["rtol"][0], atol=p["atol"][0], taken=taken, rejected=rejected)
    if taken + rejected >= MAX_ADAPTIVE_STEPS:
        return say("adaptive_budget_spent", limit=MAX_ADAPTIVE_STEPS, size=h / max(taken, 1),
                   max_step=p["max_step"][0], **common)
    return say("adaptive_step_vanished", **common)


class SnakePlant(rt.TableSlave):
    description = ("Planar n-link snake robot with anisotropic viscous ground friction "
                   "(Saito, Fukaya, Iwasaki 2002), eq. (1)-(8); optionally Coulomb friction "
                   "with or without stiction, ground patches, pegs to push against, a slope")
    TABLE = TABLE

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.n = self.sizes["n"]
        self._u = self.inputs[self.input_layout["u"]]
        self._power_at = self.output_layout["power"].start
        self._power_stale = False
        self._control = np.zeros(3)    # adaptive step proposal, steps taken, steps rejected
        self._trial = np.zeros(3)      # the same during a step, kept only if the step is
        taken = self.output_layout["steps_taken"].start
        self._counted = slice(taken, taken + 2)        # steps_taken, steps_rejected
        self._build_model()
        self._q = self._model.initial_state()
        self._update_outputs()

    def _build_model(self):
        p = self.parameters
        ground = rt.extension(self.build_config, "ground_law", None) or ground_settings(self.parameters).law_class()
        self._model = SnakeModel(SnakeParameters(**{k: p[k].copy() for k in MODEL_PARAMETERS}),
                                 ground=ground)
        self._output_map = OutputMap(self._model, self.output_layout)
        self._step, self._kernel_reason = select_plant(
            self._model, self._output_map, self.output_layout, self._u,
            folder=os.path.join(self.resources, "snake_plant"),   # this FMU's, not the first
            why_not_built=self.build_config.get("native", {}).get("reason"))
        self.calculated["kernel"][0] = rt.KERNEL_CODES[self._step.name]

    # ------------------------------------------------------------------ FMI calls
    @rt.never_raise
    def exit_initialization_mode(self):
        """Build the model from the parameters and the initial state from the start values; False
        (fmi2Error) with the reason logged where a value is refused."""
        self.invalid.pop("start", None)
        if not self.initialise_model(self._build_model, ModelInputError):
            return False
        p = self.parameters
        self._q = self._model.initial_state(
            p["theta_start"], p["theta_dot_start"], (p["w_x_start"][0], p["w_y_start"][0]),
            (p["w_x_dot_start"][0], p["w_y_dot_start"][0]))
        self._control[:] = 0.0
        self._update_outputs()
        if not self._check_start():
            return False
        self.log_kernel("plant step", self._kernel_reason)
        law = int(p["friction_law"][0])
        warnings = rk4_warnings(p)
        if FRICTION_LAWS[law] in STICTION_LAWS and INTEGRATORS[int(p["integrator"][0])] == "rk4":
            warnings.insert(0, stiction_with_rk4(law))
        for text in warnings:
            self.log(f"[{self.instance_name}] {text}", rt.Fmi2Status.warning)
        return True

    def _check_start(self) -> bool:
        """Refuse (logged; marks the instance invalid) a start with a link inside a peg."""
        y, layout = self.outputs, self.output_layout
        ground = self._model.ground
        pegs = [(px, py, reach) for (px, py, _r), reach in
                zip(getattr(ground, "pegs", np.zeros((0, 3))).tolist(), getattr(ground, "reach", np.zeros(0)).tolist())]
        found = peg_overlap(pegs, y[layout["x"]].tolist(), y[layout["y"]].tolist(),
                            y[layout["theta"]].tolist(), self._model.params.l.tolist())
        if found is None:
            return True
        k, i, (px, py, reach), d = found
        self.invalid["start"] = say("peg_overlap", k=k, x=px, y=py, reach=reach, i=i, d=d,
                                    depth=reach - d)
        rt.report_error(self, self.invalid["start"])
        return False

    @rt.never_raise
    def do_step(self, current_time, step_size):
        """Advance the plant by ``step_size`` with RK4 sub-steps, the torques held; False
        (fmi2Discard) with the reason on invalid settings or a blow-up."""
        self.current_outputs()         # the power of the torques held: refuses an overflow
        if not self.check_step(current_time, step_size):
            return False
        q, finite = self._advance(current_time, step_size)
        if finite is None:
            return False               # the adaptive integrator's step limit, reported
        if not finite:
            bad = int(np.flatnonzero(~np.isfinite(q))[0])
            rt.report_error(self, say("blow_up", name=self._model.state_names()[bad], value=q[bad],
                                      t=current_time, h=step_size, u=repr(self._u.tolist())))
            return False
        self._q = q                     # and the outputs at q are in self.outputs
        self._power_stale = False
        self._check_power(self.outputs[self._power_at])
        return True

    def _advance(self, t, h):
        """(the state after h, finite; None where the adaptive integrator gave up, reported) by
        the chosen integrator; the step counters move only with a step that is kept."""
        p = self.parameters
        control = self._trial
        control[:] = self._control
        if INTEGRATORS[int(p["integrator"][0])] == "dopri5":
            steps = h / p["max_step"][0]
            if not steps <= MAX_ADAPTIVE_STEPS:
                rt.report_error(self, say("adaptive_budget", h=h, max_step=p["max_step"][0], steps=steps,
                                          limit=MAX_ADAPTIVE_STEPS, needed=h / MAX_ADAPTIVE_STEPS))
                return self._q, None
            q, status = self._step.advance_adaptive(self._q, self._u, h, p["rtol"][0], p["atol"][0],
                                                    p["max_step"][0], control, self.outputs)
            if status == -1:
                rt.report_error(self, gave_up(self._control, control, t, h, p))
                return q, None
            finite = status == 1
        else:
            substeps = max(1, math.ceil(h / p["max_step"][0] - 1e-9))
            q, finite = self._step.advance(self._q, self._u, h, substeps, self.outputs)
            control[1] += substeps
        if finite:
            self._control[:] = control
            self.outputs[self._counted] = control[1:]
        return q, finite

    # ------------------------------------------------------------------ outputs
    def inputs_changed(self):
        """New torques: the power output is recomputed when next read."""
        self._power_stale = True       # power = u . phi_dot, refreshed when next read or stepped

    def current_outputs(self):
        """The outputs at the current state and torques (the power brought up to date)."""
        if self._power_stale:
            self._power_stale = False
            self._check_power(self._output_map.fill_power(self.outputs, self._u))
        return self.outputs

    def _update_outputs(self):
        self._power_stale = False
        self._check_power(self._step.fill(self.outputs, self._q, self._u))
        self.outputs[self._counted] = self._control[1:]

    def _check_power(self, power):
        if not math.isfinite(power):   # torques so large that u . phi_dot overflows
            message = (f"numerical blow-up: power={power!r} from u={self._u.tolist()!r} and "
                       f"phi_dot={self.outputs[self.output_layout['phi_dot']].tolist()!r}")
            self.invalid["u"] = message
            rt.report_error(self, message)
        else:
            self.invalid.pop("u", None)

    # ------------------------------------------------------------------ FMU state
    def get_model_state(self):
        """The state vector and the integrator's step proposal and counters, for the FMU state."""
        return {"q": self._q.tolist(), "control": self._control.tolist()}

    def set_model_state(self, state):
        """Restore the state vector and the integrator's memory of a saved FMU state."""
        self._build_model()
        self._q = np.array(state["q"], dtype=float)
        self._control[:] = state.get("control", [0.0, 0.0, 0.0])
        self._update_outputs()
