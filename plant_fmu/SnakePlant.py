"""FMI 2.0 co-simulation slave of the snake plant: a thin shell over ``snake_plant.model``.

Built by ``plant_fmu/build.py`` (pythonfmu); the number of links n is fixed at build time and
read from ``resources/snake_plant_build.json``. Integration: classical RK4 inside ``do_step``
with ceil(h / max_step) equal sub-steps, the torques u held over the communication step.
"""
import json
import math
import os

import numpy as np
from pythonfmu import Fmi2Slave

from snake_plant import fmu_runtime as rt
from snake_plant.model import ModelInputError, SnakeModel, SnakeParameters, check_link_count

BUILD_CONFIG = "snake_plant_build.json"


class SnakePlant(Fmi2Slave):
    author = "snake-cosim developers"
    description = ("Planar n-link snake robot with anisotropic viscous ground friction "
                   "(Saito, Fukaya, Iwasaki 2002), eq. (1)-(8)")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.invalid = {}        # variable -> why its last value was refused (fmu_runtime)
        self.xml_extras = {}     # variable -> unit, min, max, dependencies (for the build)
        with open(os.path.join(self.resources, BUILD_CONFIG)) as f:
            config = json.load(f)
        n = self.n = check_link_count(config["n_links"])
        self.version = config.get("version")
        self._u = np.zeros(n - 1)
        self._par = {"m": np.full(n, 1.0), "l": np.full(n, 1.0),
                     "c_t": np.full(n, 0.1), "c_n": np.full(n, 10.0)}
        self._start = {"theta": np.zeros(n), "theta_dot": np.zeros(n),
                       "w": np.zeros(2), "w_dot": np.zeros(2)}
        self.max_step = 0.01
        # every output, in value-reference order (see _declare_variables and _update_outputs)
        self._layout = {}
        offset = 0
        for key, size in (("theta", n), ("theta_dot", n), ("phi", n - 1), ("phi_dot", n - 1),
                          ("xi", 1), ("v", 1), ("w_x", 1), ("w_y", 1), ("w_x_dot", 1),
                          ("w_y_dot", 1), ("x", n), ("y", n), ("power", 1)):
            self._layout[key] = slice(offset, offset + size)
            offset += size
        self._y = np.zeros(offset)
        self._build_linear_map()
        self._model = SnakeModel(SnakeParameters(**self._par))
        self._q = self._model.initial_state()
        self._update_outputs()
        self._declare_variables()
        first = self.vars[next(vr for vr, v in self.vars.items() if v.name == "theta[1]")]
        self._y_vr0 = first.value_reference
        self._u_vr0 = 0

    # ------------------------------------------------------------------ interface
    def _declare_variables(self):
        n, d = self.n, rt.declare
        for i in range(n - 1):
            d(self, "Real", f"u[{i + 1}]", "input", (lambda i=i: self._u[i]),
              (lambda v, i=i: self._set_input(i, v)), start=0.0, unit="N.m",
              description=f"motor torque of joint {i + 1} (+ on link {i + 1}, - on link {i + 2})")
        for key, unit, text in (("theta", "rad", "absolute angle of link {k} to the x axis"),
                                ("theta_dot", "rad/s", "angular velocity of link {k}")):
            for i in range(n):
                d(self, "Real", f"{key}[{i + 1}]", "output", self._output_getter(key, i),
                  unit=unit, description=text.format(k=i + 1), depends_on=[])
        for key, unit, text in (("phi", "rad", "relative angle theta_{k} - theta_{k1} of joint {k}"),
                                ("phi_dot", "rad/s", "relative angular velocity of joint {k}")):
            for i in range(n - 1):
                d(self, "Real", f"{key}[{i + 1}]", "output", self._output_getter(key, i),
                  unit=unit, description=text.format(k=i + 1, k1=i + 2), depends_on=[])
        for key, unit, text in (("xi", "rad", "heading xi = mean(theta)"),
                                ("v", "m/s", "forward speed v = w_x_dot cos(xi) + w_y_dot sin(xi)"),
                                ("w_x", "m", "x of the centre of mass"),
                                ("w_y", "m", "y of the centre of mass"),
                                ("w_x_dot", "m/s", "x velocity of the centre of mass"),
                                ("w_y_dot", "m/s", "y velocity of the centre of mass")):
            d(self, "Real", key, "output", self._output_getter(key, 0), unit=unit,
              description=text, depends_on=[])
        for key in ("x", "y"):
            for i in range(n):
                d(self, "Real", f"{key}[{i + 1}]", "output", self._output_getter(key, i),
                  unit="m", description=f"{key} of the centre of link {i + 1}", depends_on=[])
        d(self, "Real", "power", "output", self._output_getter("power", 0), unit="W",
          description="mechanical power of the motors, sum u_i phi_dot_i",
          depends_on=[f"u[{i + 1}]" for i in range(n - 1)])
        for key, unit, lo, strict, default, text in (
                ("m", "kg", 0.0, True, 1.0, "mass of link {k}"),
                ("l", "m", 0.0, True, 1.0, "HALF length of link {k}"),
                ("c_t", "1/s", 0.0, False, 0.1, "tangential viscous friction per unit mass, link {k}"),
                ("c_n", "1/s", 0.0, False, 10.0, "normal viscous friction per unit mass, link {k}")):
            for i in range(n):
                d(self, "Real", f"{key}[{i + 1}]", "parameter",
                  (lambda key=key, i=i: self._par[key][i]),
                  (lambda v, key=key, i=i, lo=lo, strict=strict: self._set_parameter(
                      key, i, v, lo, strict)),
                  start=default, unit=unit, min=lo, variability="fixed",
                  description=text.format(k=i + 1))
        for key, size, unit, text in (("theta", n, "rad", "initial theta[{k}]"),
                                      ("theta_dot", n, "rad/s", "initial theta_dot[{k}]")):
            for i in range(size):
                d(self, "Real", f"{key}_start[{i + 1}]", "parameter",
                  (lambda key=key, i=i: self._start[key][i]),
                  (lambda v, key=key, i=i: self._set_start(key, i, v)),
                  start=0.0, unit=unit, variability="fixed", description=text.format(k=i + 1))
        for key, j, unit, text in (("w", 0, "m", "initial x of the centre of mass"),
                                   ("w", 1, "m", "initial y of the centre of mass"),
                                   ("w_dot", 0, "m/s", "initial x velocity of the centre of mass"),
                                   ("w_dot", 1, "m/s", "initial y velocity of the centre of mass")):
            name = {"w": f"w_{'xy'[j]}_start", "w_dot": f"w_{'xy'[j]}_dot_start"}[key]
            d(self, "Real", name, "parameter", (lambda key=key, j=j: self._start[key][j]),
              (lambda v, key=key, j=j, name=name: self._set_start(key, j, v, name)),
              start=0.0, unit=unit, variability="fixed", description=text)
        d(self, "Real", "max_step", "parameter", lambda: self.max_step, self._set_max_step,
          start=0.01, unit="s", min=1e-6, variability="fixed",
          description="largest RK4 sub-step inside doStep; a step h takes ceil(h/max_step) sub-steps")

    # ------------------------------------------------------------------ setters (checked)
    def _set_input(self, i, value):
        self._u[i] = rt.checked_real(f"u[{i + 1}]", value)
        self._update_power()

    def _set_parameter(self, key, i, value, lower, strict):
        self._par[key][i] = rt.checked_real(f"{key}[{i + 1}]", value, lower=lower,
                                            lower_inclusive=not strict)

    def _set_start(self, key, j, value, name=None):
        self._start[key][j] = rt.checked_real(name or f"{key}_start[{j + 1}]", value)

    def _set_max_step(self, value):
        self.max_step = rt.checked_real("max_step", value, lower=0.0, lower_inclusive=False)

    # ------------------------------------------------------------------ FMI calls
    @rt.never_raise
    def exit_initialization_mode(self):
        if rt.invalid_settings(self, "initialize"):
            return False
        try:
            self._model = SnakeModel(SnakeParameters(**{k: v.copy() for k, v in self._par.items()}))
        except ModelInputError as exc:
            self.invalid["parameters"] = str(exc)
            rt.report_error(self, str(exc))
            return False
        s = self._start
        self._q = self._model.initial_state(s["theta"], s["theta_dot"], s["w"], s["w_dot"])
        self._update_outputs()
        return True

    @rt.never_raise
    def do_step(self, current_time, step_size):
        if not rt.check_step(self, current_time, step_size):
            return False
        substeps = max(1, math.ceil(step_size / self.max_step - 1e-9))
        with np.errstate(all="ignore"):        # overflow is detected below, not warned
            q = self._model.step(self._q, self._u, step_size, substeps)
        if not np.all(np.isfinite(q)):
            bad = int(np.flatnonzero(~np.isfinite(q))[0])
            rt.report_error(self, f"numerical blow-up: state {self._state_name(bad)}={float(q[bad])!r} "
                                  f"after the step from t={current_time!r} (h={step_size!r}) with "
                                  f"u={self._u.tolist()!r}; the state is kept at t={current_time!r}")
            return False
        self._q = q
        with np.errstate(all="ignore"):
            self._update_outputs()
        return True

    def _state_name(self, k):
        n = self.n
        names = ([f"theta[{i}]" for i in range(1, n + 1)] + [f"theta_dot[{i}]" for i in range(1, n + 1)]
                 + ["w_x", "w_y", "w_x_dot", "w_y_dot"])
        return names[k]

    # ------------------------------------------------------------------ FMU state
    # pythonfmu's default stores only registered variables; the state vector, the inputs and
    # the model built from the parameters live in numpy arrays, so they are saved here. JSON
    # (pythonfmu's serialisation) keeps floats exactly (shortest repr round-trips).
    def _get_fmu_state(self):
        return {"q": self._q.tolist(), "u": self._u.tolist(),
                "par": {k: v.tolist() for k, v in self._par.items()},
                "start": {k: v.tolist() for k, v in self._start.items()},
                "max_step": self.max_step, "invalid": dict(self.invalid)}

    def _set_fmu_state(self, state):
        try:
            par = {k: np.array(v, dtype=float) for k, v in state["par"].items()}
            if any(not np.array_equal(par[k], self._par[k]) for k in par):
                self._model = SnakeModel(SnakeParameters(**{k: v.copy() for k, v in par.items()}))
            self._par = par
            self._start = {k: np.array(v, dtype=float) for k, v in state["start"].items()}
            self._q = np.array(state["q"], dtype=float)
            self._u[:] = state["u"]
            self.max_step = float(state["max_step"])
            self.invalid = dict(state["invalid"])
            self._update_outputs()
        except Exception as exc:   # never raise into pythonfmu (it would be fatal)
            rt.report_error(self, f"cannot restore the FMU state: {exc!r}")

    # ------------------------------------------------------------------ outputs
    def _build_linear_map(self):
        """Rows of the output array that are linear in the state q, and their matrix."""
        n, lay = self.n, self._layout
        D = np.eye(n)[:-1] - np.eye(n, k=1)[:-1]
        blocks = {"theta": (slice(0, n), np.eye(n)), "theta_dot": (slice(n, 2 * n), np.eye(n)),
                  "phi": (slice(0, n), D), "phi_dot": (slice(n, 2 * n), D),
                  "xi": (slice(0, n), np.full((1, n), 1.0 / n)),
                  "w_x": (slice(2 * n, 2 * n + 1), np.eye(1)), "w_y": (slice(2 * n + 1, 2 * n + 2), np.eye(1)),
                  "w_x_dot": (slice(2 * n + 2, 2 * n + 3), np.eye(1)),
                  "w_y_dot": (slice(2 * n + 3, 2 * n + 4), np.eye(1))}
        rows, mats = [], []
        for key, (cols, block) in blocks.items():
            m = np.zeros((block.shape[0], 2 * n + 4))
            m[:, cols] = block
            rows.extend(range(lay[key].start, lay[key].stop))
            mats.append(m)
        self._linear_rows = np.array(rows)
        self._linear_map = np.vstack(mats)
        self._xi_index = lay["xi"].start
        self._v_index = lay["v"].start

    def _output_getter(self, key, i):
        k = self._layout[key].start + i
        return lambda: self._y[k]

    def _update_outputs(self):
        """Fill the output array from the state: the outputs linear in the state (theta,
        theta_dot, phi = D theta, phi_dot, xi = mean theta, w, w_dot) with one matrix product,
        then x = e w_x - N cos(theta), y = e w_y - N sin(theta) and v."""
        model, y, lay, q = self._model, self._y, self._layout, self._q
        y[self._linear_rows] = self._linear_map @ q
        n = self.n
        theta = q[:n]
        xi = y[self._xi_index]
        y[self._v_index] = q[2 * n + 2] * math.cos(xi) + q[2 * n + 3] * math.sin(xi)
        y[lay["x"]] = q[2 * n] - model.N @ np.cos(theta)
        y[lay["y"]] = q[2 * n + 1] - model.N @ np.sin(theta)
        self._update_power()

    def _update_power(self):
        with np.errstate(all="ignore"):
            power = float(self._u @ self._y[self._layout["phi_dot"]])
        self._y[self._layout["power"]] = power
        if not math.isfinite(power):   # torques so large that u . phi_dot overflows
            message = (f"numerical blow-up: power={power!r} from u={self._u.tolist()!r} and "
                       f"phi_dot={self._y[self._layout['phi_dot']].tolist()!r}")
            self.invalid["u"] = message
            rt.report_error(self, message)
        else:
            self.invalid.pop("u", None)

    # ------------------------------------------------------------------ block get/set
    def get_real(self, vrs):
        idx = rt.block_indices(vrs, self._y_vr0, self._y.size)
        if idx is not None:
            return self._y[idx].tolist()
        return super().get_real(vrs)

    def set_real(self, vrs, values):
        if not self.invalid:
            idx = rt.block_indices(vrs, self._u_vr0, self._u.size)
            v = rt.finite_values(values) if idx is not None else None
            if v is not None:
                self._u[idx] = v
                self._update_power()
                return
        super().set_real(vrs, values)
