"""Hierarchical controller of Fig. 10/11: gait generator T, inner loop C_phi, outer loops C_v, C_xi.

Pure numpy, no FMI. One instance holds the controller state: the gait phase Phi and the PID
memories. Outputs are a function of the current inputs and that state (direct feedthrough),
so a master that sets the plant's outputs and then reads u gets u(t_k) = C(y(t_k)) without
delay; ``advance`` moves the state from t_k to t_k + h with every signal held over the step.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from .contact_gait import CONTACT_GAIT, JamResolution, phase_rate, relief
from .gait import gait_reference
from .heading import HEADING_SIGN, PIDHeading, curvature_feedforward, limit_gamma, wrap_angle
from .pid import PID

__all__ = ["HEADING_SIGN", "ControllerSettings", "HierarchicalController", "wrap_angle"]

#: the turning gait of the paper (Fig. 9: open loop, omega0 = 3 rad/s, gamma = 10 deg) circles
#: on R = 12.16 m (the report measures it; tests/controller_fmu/test_feedforward.py re-measures
#: it and the relation's linearity in gamma and its independence of the speed)
TURNING_RADIUS_AT_10_DEG = 12.16

@dataclass
class ControllerSettings:
    """Tunable parameters; defaults are the paper's (Section IV/V)."""

    alpha: float = np.pi / 6          # gait amplitude [rad]
    beta: float = np.pi / 3           # phase lag between joints [rad]
    omega0: float = 3.0               # nominal gait frequency [rad/s]
    gamma0: float = 0.0               # nominal offset [rad]
    v_ref: float = 1.0                # speed set-point v* [m/s]
    xi_ref: float = np.pi / 4         # heading set-point xi* [rad]
    Kp_phi: float = 39.5789           # C_phi, Kp1 [N.m/rad]
    Ki_phi: float = 0.0               # [N.m/(rad.s)]
    Kd_phi: float = 9.1405            # Kd1 [N.m.s/rad]
    Kp_v: float = 25.9837             # C_v, Kp2 [(rad/s)/(m/s)]
    Ki_v: float = 0.0
    Kd_v: float = 10.1197             # Kd2
    Kp_xi: float = 0.79193            # C_xi, Kp3 [rad/rad]
    Ki_xi: float = 0.0
    Kd_xi: float = 0.3998             # Kd3
    T_f: float = 0.01                 # outer-loop derivative filter [s] (Simulink PID default N = 100)
    outer_loop: bool = True           # False: open-loop gait omega = omega0, gamma = gamma0
    #: the largest turning offset |gamma| of the closed loop [rad]: pi/3 lets the joints reach
    #: alpha + pi/3 = 90 deg and stays above the paper's closed loop's largest |gamma| (0.90 rad)
    gamma_max: float = math.pi / 3
    curvature_feedforward: bool = True    # add gamma_ff(kappa) of the input curvature_in
    #: curvature of the snake's steady turn per rad of gait offset [1/(m.rad)] (heading.py):
    #: 1 / (R gamma) of the turning gait
    curvature_per_gamma: float = 1.0 / (TURNING_RADIUS_AT_10_DEG * math.radians(10.0))
    #: the gait (contact_gait.GAIT_MODES): 0 the paper's serpenoid, 1 the contact-aware gait
    gait_mode: int = 0
    #: the contact-aware gait (contact_gait.py): the arc length between neighbouring joints
    #: [m] (the plant's 2 l), the relief reflex's gain [rad/N], the force past which every
    #: contact is relieved [N], the reflex's largest bend [rad]
    link_length: float = 2.0
    contact_relief: float = 0.01
    contact_force_limit: float = 50.0
    reflex_max: float = 1.0
    #: its jam resolution: below jam_speed [m/s] (filtered) for jam_time [s], turn by
    #: jam_offset [rad] for jam_turn_time [s]
    jam_speed: float = 0.05
    jam_time: float = 1.5
    jam_offset: float = 0.5
    jam_turn_time: float = 6.0
    #: rule 1 on (the phase follows the body); off: omega = omega0, the paper's fixed rate (the
    #: ablation of rule 1, with the other two rules kept)
    phase_following: bool = True

    @classmethod
    def names(cls):
        """The names of the settings (the controller's parameters), in declaration order."""
        return [f.name for f in fields(cls)]


class HierarchicalController:
    """u = C_phi(phi* - phi), phi* from the gait with omega = omega0 + C_v(v* - v) and gamma
    from the heading law (the paper's: gamma = gamma0 + HEADING_SIGN * C_xi(wrap(xi* - xi)))
    when the outer loop is on; omega0 and gamma0 when it is off."""

    def __init__(self, n_joints: int, settings: ControllerSettings | None = None,
                 heading_law=PIDHeading):
        self.n_joints = n_joints
        self.settings = settings or ControllerSettings()
        self.inner = PID(size=n_joints)
        self.speed = PID()
        self.heading = heading_law()             # heading law (heading.py)
        self.jam = JamResolution()               # the contact gait's jam resolution
        self.reset()

    def reset(self):
        """Phase 0 and every PID and heading memory cleared (the initial state)."""
        self.phase = 0.0
        for part in (self.inner, self.speed, self.heading, self.jam):
            part.reset()
        self._phi_ref = np.zeros(self.n_joints)
        self._rho = np.zeros(self.n_joints)
        self._phi_dot_ref = np.zeros(self.n_joints)

    def _sync_gains(self):
        s = self.settings
        for pid, kp, ki, kd in ((self.inner, s.Kp_phi, s.Ki_phi, s.Kd_phi),
                                (self.speed, s.Kp_v, s.Ki_v, s.Kd_v)):
            pid.Kp, pid.Ki, pid.Kd = kp, ki, kd
        self.speed.T_f = s.T_f

    def outer(self, xi, v, kappa=0.0):
        """(omega, gamma, gamma_ff, e_v, heading memo) at the current sample: with the outer loop
        on, gamma = limit(heading law's gamma + gamma_ff(kappa), gamma_max) (heading.py). The
        contact gait's phase follows the body (contact_gait.phase_rate) and its jam offset adds
        to gamma (within the limit)."""
        s = self.settings
        e_v = s.v_ref - v
        contact = s.gait_mode == CONTACT_GAIT
        omega0 = phase_rate(s, v) if contact else s.omega0
        jam = self.jam.offset if contact else 0.0
        if not s.outer_loop:
            return omega0, s.gamma0 + jam if contact else s.gamma0, 0.0, e_v, None
        omega = omega0 + self.speed.output(e_v)
        gamma, memo = self.heading.gamma(xi, s)
        gamma_ff = curvature_feedforward(kappa, s)
        unlimited = gamma + gamma_ff + jam if contact else gamma + gamma_ff
        return omega, limit_gamma(unlimited, s.gamma_max), gamma_ff, e_v, memo

    def evaluate(self, phi, phi_dot, xi, v, kappa=0.0, contact=None):
        """Outputs at the current sample: (u, phi_ref, omega, gamma) and the errors used, with
        the path's curvature ``kappa`` [1/m] for the feed-forward and, for the contact gait,
        ``contact`` = (f_t, f_n), the pegs' force on each link in its frame [N] (None: none).

        Inner loop: e = phi* - phi, e_dot = phi_dot* - phi_dot (measured joint rates).
        """
        self._sync_gains()
        s = self.settings
        omega, gamma, gamma_ff, e_v, memo = self.outer(xi, v, kappa)
        phi_ref, phi_dot_ref = gait_reference(self.phase, s.alpha, s.beta, gamma, omega,
                                              self.n_joints, self._phi_ref, self._phi_dot_ref)
        if s.gait_mode == CONTACT_GAIT and contact is not None:
            phi_ref += relief(s, phi, contact[0], contact[1], self._rho)
        e = phi_ref - phi
        e_dot = phi_dot_ref - phi_dot
        u = self.inner.output(e, e_dot)
        return u, phi_ref, omega, gamma, (e, e_dot, e_v, memo, gamma_ff, v)

    def advance(self, phi, phi_dot, xi, v, h, evaluated=None):
        """Move the controller state over [t, t + h] with the inputs of time t held.

        ``evaluated``: the result of :meth:`evaluate` for these inputs and the current state,
        if the caller has it (the FMU does: it computed its outputs from it)."""
        if evaluated is None:
            evaluated = self.evaluate(phi, phi_dot, xi, v)
        self.advance_from(evaluated, h)

    def advance_from(self, evaluated, h):
        """:meth:`advance` from the result of :meth:`evaluate` at the current state."""
        _, _, omega, _, (e, e_dot, e_v, memo, _, v) = evaluated
        self.inner.advance(e, h, e_dot)
        if self.settings.outer_loop:
            self.speed.advance(e_v, h)
            self.heading.advance(memo, h)
        if self.settings.gait_mode == CONTACT_GAIT:
            self.jam.advance(self.settings, v, h)
        self.phase += omega * h      # dPhi/dt = omega, exact for omega held over the step

    # ------------------------------------------------------------------ state
    def get_state(self) -> dict:
        """Phase and loop memories, JSON-able (the FMU state)."""
        return {"phase": self.phase, "inner": self.inner.get_state(),
                "speed": self.speed.get_state(), "heading": self.heading.get_state(),
                "jam": self.jam.get_state()}

    def set_state(self, state: dict):
        """Restore a state made by ``get_state``."""
        self.phase = float(state["phase"])
        self.inner.set_state(state["inner"])
        self.speed.set_state(state["speed"])
        self.heading.set_state(state["heading"])
        self.jam.set_state(state["jam"])
