"""Discrete PID used by the inner joint loop C_phi and the outer loops C_v, C_xi. Pure numpy."""
from __future__ import annotations

import numpy as np


class PID:
    """Sampled PID on an error e (scalar or vector), sample time h = the communication step.

    output(e, e_dot)  = Kp e + Ki I + Kd D, evaluated at the sample (direct feedthrough);
    advance(e, h)     : I <- I + e h (forward Euler: e held over the step, zero-order hold),
                        and the derivative memory is updated.

    Derivative: if the caller supplies ``e_dot`` (the inner loop does: phi_dot* - phi_dot from
    the measured joint rates) it is used as is. Otherwise D is the backward difference of e,
    low-pass filtered with time constant ``T_f`` (backward Euler, stable for any h):
        D_k = (T_f D_{k-1} + (e_k - e_{k-1})) / (T_f + h_{k-1}),
    and D = 0 until a previous sample exists, so nothing is divided by zero at the first step.
    """

    def __init__(self, Kp=0.0, Ki=0.0, Kd=0.0, T_f=0.0, size=None):
        self.Kp, self.Ki, self.Kd, self.T_f = Kp, Ki, Kd, T_f
        self.size = size
        self.reset()

    def reset(self):
        """Clear the integral and the filtered derivative."""
        zero = 0.0 if self.size is None else np.zeros(self.size)
        self.integral = zero
        self.derivative = zero
        self._previous_error = None
        self._last_h = None

    def _difference_derivative(self, e):
        if self._previous_error is None:
            return self.derivative
        return (self.T_f * self.derivative + (e - self._previous_error)) / (self.T_f + self._last_h)

    def output(self, e, e_dot=None):
        """The PID's output for the error ``e`` (and its derivative ``e_dot`` where measured)."""
        d = self._difference_derivative(e) if e_dot is None else e_dot
        return self.Kp * e + self.Ki * self.integral + self.Kd * d

    def advance(self, e, h, e_dot=None):
        """End of a sample: commit the derivative state at e, then integrate e over h."""
        if e_dot is None:
            self.derivative = self._difference_derivative(e)
            self._previous_error = np.copy(e) if self.size is not None else e
            self._last_h = h
        self.integral = self.integral + e * h

    # ------------------------------------------------------------------ state
    def get_state(self) -> dict:
        """The memories (integral, filtered derivative, last error and step), JSON-able."""
        def plain(x):
            return None if x is None else np.asarray(x).tolist()
        return {"integral": plain(self.integral), "derivative": plain(self.derivative),
                "previous_error": plain(self._previous_error), "last_h": self._last_h}

    def set_state(self, state: dict):
        """Restore what :meth:`get_state` returned (exactly: floats round-trip through JSON)."""
        def value(x):
            if x is None:
                return None
            return float(x) if self.size is None else np.array(x, dtype=float)
        self.integral = value(state["integral"])
        self.derivative = value(state["derivative"])
        self._previous_error = value(state["previous_error"])
        self._last_h = None if state["last_h"] is None else float(state["last_h"])

