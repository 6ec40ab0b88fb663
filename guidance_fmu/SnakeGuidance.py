"""SnakeGuidance.fmu: the FMI 2.0 co-simulation shell of ``snake_guidance.los`` (line-of-sight
path following). The interface is ``snake_guidance.variables.TABLE``; the outputs follow from the
current inputs (direct feedthrough), ``do_step`` commits the active segment / the path covered."""
from snake_guidance import fmu_runtime as rt
from snake_guidance.los import GUIDANCE_LAWS, PATH_TYPES, SWITCH_RULES, Circle, LineOfSight, PathError, Polyline
from snake_guidance.variables import TABLE


class SnakeGuidance(rt.TableSlave):
    description = ("Line-of-sight path-following guidance of a snake robot: heading reference "
                   "xi_ref = gamma_p - arctan(e / Delta) (or integral LOS) along a polyline, "
                   "filleted or not, or a circle, and the path's curvature for a feed-forward")
    TABLE = TABLE

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        lay = self.input_layout
        self._x, self._y, self._xi = lay["w_x"].start, lay["w_y"].start, lay["xi"].start
        self._out = {name: self.output_layout[name].start for name in (
            "xi_ref", "v_ref", "cross_track_error", "along_track", "segment", "done", "curvature")}
        self._los = None            # built from the parameters at initialisation
        self._dirty = True

    def _build(self):
        p = {k: v[0] for k, v in self.parameters.items() if v.size == 1}
        if PATH_TYPES[int(p["path_type"])] == "circle":
            path = Circle((float(p["circle_x"]), float(p["circle_y"])), float(p["circle_radius"]),
                          int(p["circle_direction"]))
        else:
            n = int(p["wp_count"])
            path = Polyline(tuple(zip(self.parameters["wp_x"][:n].tolist(),
                                      self.parameters["wp_y"][:n].tolist())), bool(p["closed"]),
                            float(p["corner_radius"]))
        self._los = LineOfSight(path, float(p["lookahead"]), SWITCH_RULES[int(p["switch_rule"])],
                                float(p["acceptance_radius"]), GUIDANCE_LAWS[int(p["guidance_law"])],
                                float(p["ilos_gain"]), float(p["ilos_bound"]), float(p["ilos_band"]))

    def inputs_changed(self):
        """A new position or heading: the outputs are recomputed when next read."""
        self._dirty = True

    def parameter_changed(self, name):
        """A path or law parameter changed: the guidance is rebuilt when next needed."""
        self._los = None            # rebuilt from the new parameters when next needed
        self._dirty = True

    def current_outputs(self):
        """Outputs for the current inputs; in initialisation mode too (a master may read them
        as initial unknowns before the first step), from the parameters set so far."""
        if self._los is None:
            try:
                self._build()
            except PathError:
                return self.outputs  # refused at exit_initialization_mode, with the reason
        if self._dirty:
            out = self._los.evaluate(self.inputs[self._x], self.inputs[self._y], self.inputs[self._xi])
            y, at = self.outputs, self._out
            y[at["xi_ref"]] = out.xi_ref
            y[at["v_ref"]] = self.parameters["speed"][0]
            y[at["cross_track_error"]] = out.cross_track_error
            y[at["along_track"]] = out.along_track
            y[at["segment"]] = out.segment
            y[at["done"]] = 1.0 if out.done else 0.0
            y[at["curvature"]] = out.curvature
            self._dirty = False
        return self.outputs

    @rt.never_raise
    def exit_initialization_mode(self):
        """Build the path and the LOS law; False (fmi2Error) with the reason logged where the
        path is refused."""
        if not self.initialise_model(self._build, PathError):
            return False
        self._dirty = True
        return True

    @rt.never_raise
    def do_step(self, current_time, step_size):
        """Commit the sample (active segment, path covered); False (fmi2Discard) on invalid
        settings."""
        if not self.check_step(current_time, step_size):
            return False
        if self._los is None:
            rt.report_error(self, "doStep before initialisation")
            return False
        self._los.advance(self.inputs[self._x], self.inputs[self._y], self.inputs[self._xi], step_size)
        self._dirty = True
        return True

    def get_model_state(self):
        """The active segment and the path covered, for the FMU state."""
        return None if self._los is None else self._los.get_state()

    def set_model_state(self, state):
        """Restore the guidance of a saved FMU state."""
        if state is None:
            self._los = None
        else:
            self._build()
            self._los.set_state(state)
        self._dirty = True
