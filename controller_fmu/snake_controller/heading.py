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

from .messages import say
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


def curvature_feedforward(kappa, settings):
    """The turning offset that holds a path of curvature ``kappa`` [1/m, > 0 turning left]
    without a heading error: gamma_ff = HEADING_SIGN kappa / c, c = curvature_per_gamma (0 with
    ``settings.curvature_feedforward`` off).

    Derivation. In the averaged model of a snake robot on anisotropic viscous ground
    (Liljebäck, Pettersen, Stavdahl and Gravdahl, "Controllability and stability analysis of
    planar snake robot locomotion", IEEE Trans. Automatic Control 56(6), 2011; *Snake Robots*,
    Springer 2013, ch. 7, the averaged heading equation) the heading obeys
    theta'' = -lambda_1 theta' + (lambda_2 / (N - 1)) v_t sum(phi_i): with every
    joint offset by gamma, sum(phi_i) = (N - 1) gamma and the steady turning rate is
    theta' = (lambda_2 / lambda_1) v_t gamma, a curvature theta' / v_t = (lambda_2 / lambda_1)
    gamma that does not depend on the speed. So kappa = -HEADING_SIGN c gamma with one
    constant c, identified from the turning gait (R = 12.16 m at gamma = 10 deg: c = 0.471 per
    m and rad; re-measured by the tests, with its linearity in gamma and its independence of
    omega). It is the gamma(kappa, v) the heading loop would otherwise have to hold with a
    standing heading error."""
    if not settings.curvature_feedforward or kappa == 0.0:
        return 0.0                  # not -0.0: a straight path's feed-forward is plain zero
    return HEADING_SIGN * float(kappa) / settings.curvature_per_gamma


def unreachable_curvature(kappa, settings):
    """The log's warning where the path's curvature ``kappa`` asks for a tighter turn than
    gamma_max allows (|kappa| > curvature_per_gamma gamma_max), else None."""
    reach = settings.curvature_per_gamma * settings.gamma_max
    if not settings.outer_loop or abs(kappa) <= reach:
        return None
    return say("unreachable_curvature", kappa=kappa, radius=1.0 / abs(kappa), gamma_max=settings.gamma_max,
               smallest=1.0 / reach)


def limit_gamma(gamma, gamma_max):
    """gamma held within [-gamma_max, gamma_max] (the largest turning offset)."""
    return min(max(gamma, -gamma_max), gamma_max)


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
