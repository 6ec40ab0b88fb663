"""The compiled controller step: ``kernel.c`` (the equations of controller.py, pid.py, gait.py
and heading.py's PIDHeading in C) through ctypes, with the numpy controller as the reference
and the fallback, as the plant's kernel.

* the FMU build compiles ``SOURCE`` into ``LIBRARY`` (``controller_fmu.spec.compile_kernel``);
  :func:`load_kernel` loads it, or says why it cannot;
* :class:`CompiledController` and :class:`NumpyController` offer the FMU the same calls
  (``evaluate``, ``advance``, ``settings_changed``, ``reset``, ``get_state``, ``set_state``),
  writing the outputs straight into the FMU's output array; their states have one format;
* :func:`select_controller` returns the one the FMU uses, with the reason when it is numpy.
"""
from __future__ import annotations

import ctypes
from dataclasses import fields
from pathlib import Path

import numpy as np

from .contact_gait import JAM_STATE
from .controller import ControllerSettings, HierarchicalController
from .fmu_loader import DOUBLE_P, INT_P, double_pointer, library_name, load_library, select_kernel
from .heading import PIDHeading
from .variables import TABLE

SOURCE = Path(__file__).with_name("kernel.c")
LIBRARY = library_name("snake_controller")
#: ControllerSettings' fields, in the order of kernel.c's settings array
#: the packed settings, in the variable table's order: the controller's parameters that are
#: fields of ControllerSettings; kernel.c reads them through the generated kernel_layout.h
SETTINGS = tuple(row.name for row in TABLE if row.causality == "parameter"
                 and row.name in {f.name for f in fields(ControllerSettings)})


#: a PID's memory in the state array, in order (kernel.c's INTEGRAL ... LAST_H)
PID_MEMORY = ("integral", "derivative", "previous", "has_previous", "last_h")
#: state array of kernel.c: phase, speed PID, heading PID (PID_MEMORY each), the contact gait's
#: jam resolution (contact_gait.JAM_STATE), then the inner integrals (kernel.c's enum PHASE,
#: SPEED, HEADING, JAM, INNER: generated)
PHASE = 0
SPEED = slice(1, 1 + len(PID_MEMORY))
HEADING = slice(SPEED.stop, SPEED.stop + len(PID_MEMORY))
JAM = slice(HEADING.stop, HEADING.stop + len(JAM_STATE))
INNER = JAM.stop
#: the memo kernel.c keeps of an evaluation, beyond the 2 k joint errors: e_v, e_xi, omega,
#: gamma before the limit, v
MEMO_EXTRA = 5
#: the outputs kernel.c writes, in the order of its output offsets (OUT_*: generated)
OUTPUTS = ("u", "phi_ref", "omega", "gamma", "gamma_ff")

def _declare(lib):
    lib.controller_evaluate.argtypes = [DOUBLE_P, DOUBLE_P, ctypes.c_int, DOUBLE_P, DOUBLE_P,
                                        ctypes.c_double, ctypes.c_double, ctypes.c_double,
                                        DOUBLE_P, DOUBLE_P, INT_P, DOUBLE_P, DOUBLE_P]
    lib.controller_evaluate.restype = None
    lib.controller_advance.argtypes = [DOUBLE_P, DOUBLE_P, ctypes.c_int, DOUBLE_P,
                                       ctypes.c_double]
    lib.controller_advance.restype = None
    lib.controller_settings_size.restype = ctypes.c_int


def load_kernel(folder=None, why_not_built=None):
    """(library, None) if LIBRARY in ``folder`` (default: beside this module) loads and matches
    ControllerSettings, else (None, the reason)."""
    lib, reason = load_library(Path(folder or Path(__file__).parent) / LIBRARY, _declare,
                               why_not_built)
    if lib is not None and lib.controller_settings_size() != len(SETTINGS):
        return None, (f"{LIBRARY} takes {lib.controller_settings_size()} settings, "
                      f"ControllerSettings has {len(SETTINGS)}")
    return lib, reason


def pid_state(memory: np.ndarray) -> dict:
    """PID.get_state of a scalar PID from kernel.c's five numbers."""
    integral, derivative, previous, has_previous, last_h = (float(x) for x in memory)
    return {"integral": integral, "derivative": derivative,
            "previous_error": previous if has_previous else None,
            "last_h": last_h if has_previous else None}


def pid_memory(state: dict) -> list:
    """kernel.c's five numbers of a scalar PID from PID.get_state."""
    previous = state["previous_error"]
    return [float(state["integral"]), float(state["derivative"]),
            0.0 if previous is None else float(previous), 0.0 if previous is None else 1.0,
            0.0 if state["last_h"] is None else float(state["last_h"])]


class CompiledController:
    """The hierarchical controller of one FMU computed by kernel.c: ``evaluate`` writes u,
    phi_ref, omega and gamma into ``outputs`` from the inputs ``phi``, ``phi_dot`` and the
    contact forces ``contact`` = (f_t, f_n) (arrays read in place) and xi, v; ``advance(h)``
    moves the state over the step from that evaluation."""

    name = "c"

    def __init__(self, lib, n_joints, settings: ControllerSettings, layout: dict,
                 outputs: np.ndarray, phi: np.ndarray, phi_dot: np.ndarray, contact: tuple):
        self._lib, self.k, self.settings = lib, n_joints, settings
        self._settings = np.zeros(len(SETTINGS))
        self._state = np.zeros(INNER + n_joints)
        self._memo = np.zeros(2 * n_joints + MEMO_EXTRA)
        self._keep = (outputs, phi, phi_dot, *contact)   # the arrays behind the pointers
        self._s, self._q, self._m = (double_pointer(a) for a in (self._settings, self._state,
                                                                   self._memo))
        self._y, self._phi, self._phi_dot = (double_pointer(a) for a in (outputs, phi, phi_dot))
        self._f_t, self._f_n = (double_pointer(a) for a in contact)
        self._at = (ctypes.c_int * len(OUTPUTS))(*(layout[name].start for name in OUTPUTS))
        self.settings_changed()

    def settings_changed(self):
        """Read ControllerSettings again (after a parameter or a set-point changed)."""
        self._settings[:] = [float(getattr(self.settings, name)) for name in SETTINGS]

    def evaluate(self, xi, v, kappa=0.0):
        """Write the outputs for the heading ``xi``, speed ``v`` and path curvature ``kappa``
        into the FMU's output array (kernel.c)."""
        self._lib.controller_evaluate(self._s, self._q, self.k, self._phi, self._phi_dot, xi, v,
                                      kappa, self._f_t, self._f_n, self._at, self._y, self._m)

    def advance(self, h):
        """Commit the sample over ``h`` seconds (kernel.c)."""
        self._lib.controller_advance(self._s, self._q, self.k, self._m, h)

    def reset(self):
        """The initial state: phase 0, memories cleared."""
        self._state[:] = 0.0

    def get_state(self) -> dict:
        """HierarchicalController.get_state's format."""
        q = self._state
        return {"phase": float(q[PHASE]),
                "inner": {"integral": q[INNER:].tolist(), "derivative": [0.0] * self.k,
                          "previous_error": None, "last_h": None},
                "speed": pid_state(q[SPEED]), "heading": pid_state(q[HEADING]),
                "jam": dict(zip(JAM_STATE, q[JAM].tolist()))}

    def set_state(self, state: dict):
        """Restore a state made by ``get_state`` (the numpy controller's format)."""
        q = self._state
        q[PHASE] = float(state["phase"])
        q[INNER:] = np.asarray(state["inner"]["integral"], dtype=float)
        q[SPEED] = pid_memory(state["speed"])
        q[HEADING] = pid_memory(state["heading"])
        q[JAM] = [float(state["jam"][name]) for name in JAM_STATE]


class NumpyController:
    """The same calls as :class:`CompiledController`, computed by HierarchicalController."""

    name = "numpy"

    def __init__(self, controller: HierarchicalController, layout: dict, outputs: np.ndarray,
                 phi: np.ndarray, phi_dot: np.ndarray, contact: tuple):
        self.controller = controller
        self._outputs, self._phi, self._phi_dot, self._contact = outputs, phi, phi_dot, contact
        self._where = [layout[name] for name in OUTPUTS]
        self._evaluated = None

    def settings_changed(self):
        """HierarchicalController reads its settings at every evaluation."""

    def evaluate(self, xi, v, kappa=0.0):
        """Write the outputs for the heading ``xi``, speed ``v`` and path curvature ``kappa``
        into the FMU's output array (numpy)."""
        self._evaluated = evaluated = self.controller.evaluate(self._phi, self._phi_dot, xi, v, kappa,
                                                               self._contact)
        values = (*evaluated[:4], evaluated[4][4])          # u, phi_ref, omega, gamma, gamma_ff
        for where, value in zip(self._where, values):
            self._outputs[where] = value

    def advance(self, h):
        """Commit the sample over ``h`` seconds (numpy)."""
        self.controller.advance_from(self._evaluated, h)

    def reset(self):
        """The initial state: phase 0, memories cleared."""
        self.controller.reset()
        self._evaluated = None

    def get_state(self) -> dict:
        """The controller's state (phase, PID memories), for the FMU state."""
        return self.controller.get_state()

    def set_state(self, state: dict):
        """Restore a state made by ``get_state``."""
        self.controller.set_state(state)


def uncovered(controller: HierarchicalController) -> str | None:
    """What of ``controller`` kernel.c does not compute (None: it covers it all)."""
    if type(controller.heading) is not PIDHeading:
        return f"heading law {type(controller.heading).__name__} has no C version"
    return None


def select_controller(controller: HierarchicalController, layout, outputs, phi, phi_dot, contact,
                      folder=None, why_not_built=None):
    """(the controller step the FMU uses, None) — kernel.c's where LIBRARY loads and covers
    ``controller`` — else (the numpy one, the reason) (fmu_loader.select_kernel)."""
    return select_kernel(
        uncovered(controller), lambda: load_kernel(folder, why_not_built),
        lambda lib: CompiledController(lib, controller.n_joints, controller.settings, layout,
                                       outputs, phi, phi_dot, contact),
        lambda: NumpyController(controller, layout, outputs, phi, phi_dot, contact))
