"""The contact-aware gait (``gait_mode = 1``): the serpenoid of eq. (14) made to push off pegs on
ground that gives no grip. Pure Python and numpy; kernel.c computes the same, operation for
operation (tests/controller_fmu/test_contact_gait.py compares them).

Three rules, each from the measurements only (joint angles, forward speed, heading and the
plant's per-link contact forces; never the pegs' positions):

1. Follow-the-leader phase (after Kano et al., "Local reflexive mechanisms essential for snakes'
   scaffold-based locomotion", Bioinspir. Biomim. 7, 046008, 2012: curvature passed from head to
   tail as the body advances). The serpenoid's wave runs backwards along the body one joint
   spacing ``link_length`` per ``beta`` of phase, so with

       dPhi/dt = omega = beta max(v, 0) / link_length + omega0   [+ C_v(v* - v), outer loop on]

   a bend moves back along the body exactly as fast as the body moves forward: it stays where it
   is on the ground, wrapped round the pegs it found, and the body slides past them as through a
   channel. ``omega0`` is now the wave's slip, the rate at which the bends press back on the
   pegs' rear sides (the thrust); the speed loop adds to it.
2. Relief reflex (after Kano's local reflex, and Liljebäck, Pettersen, Stavdahl and Gravdahl,
   "Snake Robots", Springer 2013, ch. 10, jam resolution). With delta_i = theta_i - xi the
   link's angle to the heading (from the joint angles: theta_{i+1} = theta_i - phi_i, xi the
   links' mean), the peg force F_i = (f_t, f_n) in link i's frame pushes it forward by
   T_i = f_t cos(delta_i) - f_n sin(delta_i). A link bends away from its contact by

       r_i = sigma f_n,i w_i,   w_i = clip(-T_i / |F_i|, 0, 1) + max(|F_i| - F_safe, 0) / |F_i|

   (``contact_relief`` sigma [rad/N], ``contact_force_limit`` F_safe): fully where the peg
   pushes straight back, not at all where it propels, and in any case past F_safe. A link is
   turned by its two joints, so joint j takes rho_j = clip(r_j + r_{j+1}, +-``reflex_max``):
   phi*_j = alpha sin(Phi + (j-1) beta) + gamma + rho_j. (phi_j grows as link j bulges to its
   left, +n, the side a force f_n < 0 comes from: r_i with the sign of f_n bends it away.)
3. Jam resolution. v_f, the forward speed low-passed over JAM_FILTER_TIME, below ``jam_speed``
   for ``jam_time`` seconds is a jam: the snake then turns by ``jam_offset`` (added to gamma,
   alternately left and right) for ``jam_turn_time`` seconds, and the heading loop brings it
   back afterwards. (A timer of discrete states: the contact gait has no Model Exchange form.)

The state is five numbers (:data:`JAM_STATE`), advanced once per communication step with the
sample's speed held (forward Euler, as every integral of the controller).
"""
from __future__ import annotations

import math

import numpy as np

#: gait_mode values (the variable table's ``gait_mode``)
GAIT_MODES = {0: "the paper's serpenoid (eq. 14)", 1: "the contact-aware gait (contact_gait.py)"}
CONTACT_GAIT = 1
#: time constant [s] of the speed filter the jam detector watches
JAM_FILTER_TIME = 2.0
#: the jam resolution's state, in kernel.c's order: filtered speed, time spent slow, turn time
#: left, jams so far (their parity picks the side), the turning offset in force
JAM_STATE = ("speed_filter", "slow_time", "turn_left", "jams", "offset")


def phase_rate(settings, v: float) -> float:
    """omega of rule 1 without the speed loop: beta max(v, 0) / link_length + omega0 (omega0
    alone with phase_following off)."""
    if not settings.phase_following:
        return settings.omega0
    return settings.beta * max(v, 0.0) / settings.link_length + settings.omega0


def link_headings(phi: np.ndarray) -> np.ndarray:
    """delta_i = theta_i - xi of each link from the joint angles (theta_{i+1} = theta_i - phi_i,
    xi = mean theta), summed in index order as kernel.c does."""
    a = np.zeros(len(phi) + 1)
    for i, p in enumerate(phi):
        a[i + 1] = a[i] - p
    total = 0.0
    for x in a:
        total += x
    return a - total / len(a)


def relief(settings, phi: np.ndarray, f_t: np.ndarray, f_n: np.ndarray, out: np.ndarray) -> np.ndarray:
    """rho_j of rule 2 into ``out`` (the joints): each link bends away from a contact that
    resists the motion or presses harder than contact_force_limit."""
    delta = link_headings(phi)
    r = np.zeros(len(f_t))
    for i, (ft, fn) in enumerate(zip(f_t.tolist(), f_n.tolist())):
        force = math.hypot(ft, fn)
        if force > 0.0:
            back = -(ft * math.cos(delta[i]) - fn * math.sin(delta[i])) / force
            w = min(max(back, 0.0), 1.0) + max(force - settings.contact_force_limit, 0.0) / force
            r[i] = settings.contact_relief * fn * w
    limit = settings.reflex_max
    for j in range(len(out)):
        out[j] = min(max(r[j] + r[j + 1], -limit), limit)
    return out


class JamResolution:
    """Rule 3: watch the filtered speed, turn aside by jam_offset after jam_time of jam."""

    def __init__(self):
        self.reset()

    def reset(self):
        """No speed, no jam yet."""
        self.state = dict.fromkeys(JAM_STATE, 0.0)

    @property
    def offset(self) -> float:
        """The turning offset in force [rad] (0 outside a turn)."""
        return self.state["offset"]

    def advance(self, settings, v: float, h: float):
        """Move the detector over a step of ``h`` seconds at the sample's speed ``v``."""
        q = self.state
        q["speed_filter"] = q["speed_filter"] + (v - q["speed_filter"]) * h / JAM_FILTER_TIME
        if q["turn_left"] > 0.0:
            q["turn_left"] = q["turn_left"] - h
            if q["turn_left"] <= 0.0:
                q["turn_left"] = q["slow_time"] = q["offset"] = 0.0
            return
        q["slow_time"] = q["slow_time"] + h if q["speed_filter"] < settings.jam_speed else 0.0
        if q["slow_time"] >= settings.jam_time:
            side = 1.0 if q["jams"] % 2.0 == 0.0 else -1.0
            q["turn_left"] = settings.jam_turn_time
            q["offset"] = side * settings.jam_offset
            q["jams"] = q["jams"] + 1.0

    def get_state(self) -> dict:
        """The five numbers, JSON-able."""
        return dict(self.state)

    def set_state(self, state: dict):
        """Restore what :meth:`get_state` returned."""
        self.state = {name: float(state[name]) for name in JAM_STATE}
