"""Heading laws of the controller: how the gait offset gamma is chosen from the heading.

Extension point. A heading law is a class with

* ``__init__(self)``; ``reset(self)``;
* ``gamma(self, xi, settings) -> (gamma, memo)`` — the gait offset at the current sample from
  the measured heading ``xi`` and the ControllerSettings (``settings.outer_loop`` is on when it
  is called); ``memo`` is whatever :meth:`advance` needs of this sample (e.g. the error);
* ``advance(self, memo, h)`` — move the law's memory over the communication step;
* ``get_state(self)`` / ``set_state(self, state)`` — JSON-able memory, for the FMU state;
* ``name`` — the law's name.

``HierarchicalController(n_joints, settings, heading_law=PIDHeading)`` uses it; the paper's C_xi
(:class:`PIDHeading`) is the default and today's only implementation.
"""
from __future__ import annotations

import numpy as np

from .pid import PID

#: Sign of the heading loop. A positive offset gamma makes every phi_i = theta_i - theta_{i+1}
#: positive on average, so each link ahead points clockwise of the one behind: the body bends
#: clockwise toward the head and the snake turns clockwise, xi decreasing (the open-loop turning
#: gait of Fig. 9 with gamma = +10 deg circles clockwise; tests/ssp check it). To turn toward
#: xi* > xi we therefore need gamma < gamma0: gamma = gamma0 - C_xi(xi* - xi).
HEADING_SIGN = -1.0


def wrap_angle(a):
    """Map an angle to [-pi, pi): the heading error takes the short way round."""
    return (a + np.pi) % (2.0 * np.pi) - np.pi


class PIDHeading:
    """The paper's heading loop C_xi (Fig. 10): gamma = gamma0 - C_xi(wrap(xi* - xi)), a PID
    with gains Kp_xi, Ki_xi, Kd_xi and derivative filter T_f on the wrapped heading error."""

    name = "pid"

    def __init__(self):
        self.pid = PID()

    def reset(self):
        """Clear the PID's memories (integral and filtered derivative)."""
        self.pid.reset()

    def gamma(self, xi, settings):
        """(gamma, memo): the turning offset gamma = gamma0 - C_xi(wrap(xi* - xi)) and what
        ``advance`` needs."""
        pid = self.pid
        pid.Kp, pid.Ki, pid.Kd, pid.T_f = settings.Kp_xi, settings.Ki_xi, settings.Kd_xi, settings.T_f
        e_xi = wrap_angle(settings.xi_ref - xi)
        return settings.gamma0 + HEADING_SIGN * pid.output(e_xi), e_xi

    def advance(self, e_xi, h):
        """Commit the heading error ``e_xi`` of this sample over ``h`` seconds."""
        self.pid.advance(e_xi, h)

    def get_state(self):
        """The PID's memories, for the FMU state."""
        return self.pid.get_state()

    def set_state(self, state):
        """Restore memories made by ``get_state``."""
        self.pid.set_state(state)
