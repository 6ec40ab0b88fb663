"""The compiled plant step: ``kernel.c`` (the equations of model.py and ground.py in C) through
ctypes, with the numpy model as the reference and the fallback.

* the FMU build compiles ``SOURCE`` into ``LIBRARY`` (``spec.compile_kernel``, with
  fmu_framework.build.compile_library: ``$CC`` or ``cc``);
* :func:`load_kernel` loads it next to this module, or says why it cannot;
* :class:`CompiledPlant` packs a :class:`SnakeModel`'s constant matrices and ground settings
  once and offers :meth:`step` and :meth:`fill`, the same calls (and results, to round-off) as
  ``SnakeModel.step`` and ``OutputMap.fill``;
* :func:`select_plant` returns the step and the output filler the FMU uses, the kernel where it
  is built, loads and covers the model, else the numpy model, with the reason.
"""
from __future__ import annotations

import ctypes
import enum
from pathlib import Path

import numpy as np

from .fmu_loader import DOUBLE_P, INT_P, double_pointer, library_name, load_library, select_kernel
from .ground import DRY_COEFFICIENTS, FLAG_BITS, PATCH_COEFFICIENTS, GroundContact, ViscousGround
from .model import MAX_ADAPTIVE_STEPS

SOURCE = Path(__file__).with_name("kernel.c")
LIBRARY = library_name("snake_kernel")
#: order of the output offsets kernel.c takes
OUTPUT_ORDER = ("theta", "theta_dot", "phi", "phi_dot", "xi", "w_x", "w_y", "w_x_dot", "w_y_dot",
                "v", "x", "y", "power", "contact_force_x", "contact_force_y", "contact_count",
                "contact_force_t", "contact_force_n", "contact_position")

#: the packed parameters' scalars, in order (kernel.c reads them through the generated
#: kernel_layout.h: P_N, P_K, ... and HEADER, their count); the per-link arrays follow them
PACKED_SCALARS = ("n", "K", "P", "flags", "mass", "v_eps", "g", "transition", "contact_k",
                  "contact_d", "contact_mu", "gravity_x", "gravity_y", "coulomb_points", "v_stick",
                  "stick_time")


#: the packed ``flags``: the parts of the ground kernel.c computes (ground.FLAG_BITS; FLAG_* in
#: the generated kernel_layout.h)
GroundFlags = enum.IntFlag("GroundFlags", {part.upper(): 1 << k for k, part in enumerate(FLAG_BITS)})


def _declare(lib):
    lib.snake_step.argtypes = [DOUBLE_P, DOUBLE_P, DOUBLE_P, ctypes.c_double, ctypes.c_int,
                               DOUBLE_P, DOUBLE_P]
    lib.snake_step.restype = ctypes.c_int
    lib.snake_rhs.argtypes = [DOUBLE_P, DOUBLE_P, DOUBLE_P, DOUBLE_P, DOUBLE_P]
    lib.snake_rhs.restype = ctypes.c_int
    lib.snake_outputs.argtypes = [DOUBLE_P, DOUBLE_P, DOUBLE_P, INT_P, DOUBLE_P]
    lib.snake_outputs.restype = None
    lib.snake_advance.argtypes = [DOUBLE_P, DOUBLE_P, DOUBLE_P, ctypes.c_double, ctypes.c_int,
                                  DOUBLE_P, DOUBLE_P, INT_P, DOUBLE_P]
    lib.snake_advance.restype = ctypes.c_int
    lib.snake_work_size.argtypes = [ctypes.c_int]
    lib.snake_work_size.restype = ctypes.c_int
    lib.snake_peg_index_size.argtypes = [ctypes.c_int]
    lib.snake_peg_index_size.restype = ctypes.c_int
    lib.snake_index_pegs.argtypes = [DOUBLE_P, ctypes.c_int]
    lib.snake_index_pegs.restype = None
    lib.snake_advance_adaptive.argtypes = [DOUBLE_P, DOUBLE_P, DOUBLE_P, ctypes.c_double, ctypes.c_double,
                                           ctypes.c_double, ctypes.c_double, ctypes.c_int, DOUBLE_P,
                                           DOUBLE_P, DOUBLE_P, INT_P, DOUBLE_P]
    lib.snake_advance_adaptive.restype = ctypes.c_int


def load_kernel(folder=None, why_not_built=None):
    """(library, None) if LIBRARY in ``folder`` (default: beside this module) loads, else
    (None, the reason); ``why_not_built``: the build's reason for not compiling it."""
    return load_library(Path(folder or Path(__file__).parent) / LIBRARY, _declare, why_not_built)


def uncovered(model) -> str | None:
    """What of ``model`` the kernel does not compute (None: it covers it all)."""
    ground = model.ground
    if type(ground) not in (ViscousGround, GroundContact):
        return f"ground law {type(ground).__name__} has no C version"
    return None


def pack(model) -> np.ndarray:
    """The packed parameter array of kernel.c (its header comment gives the layout), without
    the pegs' index (:func:`indexed` adds it)."""
    n, g = model.n, model.ground
    if isinstance(g, ViscousGround):
        flags, base = GroundFlags.VISCOUS, np.concatenate([model.params.c_t, model.params.c_n,
                                                           np.zeros(len(DRY_COEFFICIENTS) * n)])
        scalars = (1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0)
        patches, pegs = np.zeros(0), np.zeros(0)
    else:
        flags = g.law.flags
        base = g.base.reshape(-1)
        scalars = (g.v_eps, g.g_normal, g.transition, g.k, g.d, g.mu_c, g.gravity.real, g.gravity.imag,
                   g.points, g.v_stick, g.stick_time)
        width = len(PATCH_COEFFICIENTS)
        patches = np.hstack([g.patches.reshape(-1, 4), g.patch_values.reshape(-1, width)]).reshape(-1) \
            if len(g.patches) else np.zeros(0)
        pegs = np.column_stack([g.pegs[:, 0], g.pegs[:, 1], g.reach]).reshape(-1)
    K, P = len(patches) // (4 + len(PATCH_COEFFICIENTS)), len(pegs) // 3
    header = np.array([n, K, P, int(flags), model.mass, *scalars], dtype=float)
    assert header.size == len(PACKED_SCALARS)
    return np.ascontiguousarray(np.concatenate(
        [header, model.J, model.params.m, model.params.l, 1.0 / model.params.m, 1.0 / model.J,
         model.params.l ** 2 / model.J, base, patches, pegs]))


def indexed(lib, packed: np.ndarray, cells: int = 0) -> np.ndarray:
    """``packed`` with the pegs' index kernel.c's contact search reads (snake_index_pegs): its
    grid (``cells`` 0), or at most ``cells`` cells (1: a scan of every peg)."""
    pegs = int(packed[PACKED_SCALARS.index("P")])
    params = np.ascontiguousarray(np.concatenate([packed, np.zeros(lib.snake_peg_index_size(pegs))]))
    lib.snake_index_pegs(double_pointer(params), cells)
    return params


class CompiledPlant:
    """``SnakeModel.step`` and ``OutputMap.fill`` of one model, computed by kernel.c.

    The hot path passes pre-built pointers: :meth:`step` writes into two state buffers in turn
    (so the state it returns stays valid until the next step but one, and a step from the
    state it returned needs no copy), and :meth:`fill` knows the output array it is given
    most often."""

    name = "c"

    def __init__(self, lib, model, layout: dict, u: np.ndarray):
        self._lib = lib
        self.n = model.n
        self.state_size = model.state_size
        self._params = indexed(lib, pack(model))
        self._p = double_pointer(self._params)
        self._work = np.zeros(lib.snake_work_size(model.n))
        self._w = double_pointer(self._work)
        self._u = u                                    # the FMU's input array, read in place
        self._u_p = double_pointer(u)
        at = [layout[k].start if k in layout else -1 for k in OUTPUT_ORDER]
        self._at = (ctypes.c_int * len(at))(*at)
        self._power = layout["power"].start
        self._buffers = [np.zeros(model.state_size), np.zeros(model.state_size)]
        self._pointers = [double_pointer(b) for b in self._buffers]
        self._y, self._y_p = None, None
        self._control, self._control_p = None, None

    def _state_pointer(self, q):
        for k, b in enumerate(self._buffers):
            if q is b:
                return k
        self._buffers[0][:] = q
        return 0

    def rhs(self, q) -> np.ndarray:
        """dq/dt at the torques u (tests compare it with SnakeModel.rhs)."""
        q = np.ascontiguousarray(q, dtype=float)
        out = np.empty(self.state_size)
        if not self._lib.snake_rhs(self._p, double_pointer(q), self._u_p, double_pointer(out), self._w):
            out[:] = np.nan
        return out

    def step(self, q, u, h, substeps=1) -> np.ndarray:
        """The state after h (substeps RK4 steps, u held); NaN where the mass matrix failed."""
        return self.checked_step(q, u, h, substeps)[0]

    def checked_step(self, q, u, h, substeps=1):
        """(the state after h, whether it is finite): :meth:`step` and its check in one call."""
        k = self._state_pointer(q)
        finite = self._lib.snake_step(self._p, self._pointers[k], self._u_pointer(u), h, substeps,
                                      self._pointers[1 - k], self._w)
        return self._buffers[1 - k], finite == 1

    def advance(self, q, u, h, substeps, y):
        """The FMU's doStep in one call: (state after h, finite); if finite, every output at it
        is in ``y`` (as :meth:`fill`), else ``y`` is untouched."""
        k = self._state_pointer(q)
        finite = self._lib.snake_advance(self._p, self._pointers[k], self._u_pointer(u), h, substeps,
                                         self._pointers[1 - k], self._w, self._at, self._y_pointer(y))
        return self._buffers[1 - k], finite == 1

    def advance_adaptive(self, q, u, h, rtol, atol, max_step, control, y):
        """The FMU's doStep with the adaptive integrator (model.SnakeModel.step_adaptive, in
        C): (state after h, status 1 ok / 0 not finite / -1 step limit); ``control`` (a float64
        array of 3: step proposal, taken, rejected) is updated in place; if ok, every output at
        the new state is in ``y``."""
        k = self._state_pointer(q)
        if control is not self._control:       # the FMU passes the same array every step
            self._control, self._control_p = control, double_pointer(control)
        status = self._lib.snake_advance_adaptive(
            self._p, self._pointers[k], self._u_pointer(u), h, rtol, atol, max_step,
            MAX_ADAPTIVE_STEPS, self._control_p, self._pointers[1 - k], self._w, self._at,
            self._y_pointer(y))
        return self._buffers[1 - k], status

    def _u_pointer(self, u):
        return self._u_p if u is self._u else double_pointer(np.ascontiguousarray(u, dtype=float))

    def _y_pointer(self, y):
        if y is not self._y:
            self._y, self._y_p = y, double_pointer(y)
        return self._y_p

    def fill(self, y, q, u) -> float:
        """Every output at (q, u) into ``y``; returns the power."""
        k = self._state_pointer(q)
        self._lib.snake_outputs(self._p, self._pointers[k], self._u_pointer(u), self._at,
                                self._y_pointer(y))
        return float(y[self._power])


class NumpyPlant:
    """The numpy model's ``advance`` and ``fill``, as :class:`CompiledPlant` offers them, with
    numpy's floating-point warnings off: an overflow is found by the finiteness check, not
    printed by the host."""

    name = "numpy"

    def __init__(self, model, output_map):
        self.model, self.output_map = model, output_map

    def fill(self, y, q, u) -> float:
        """Write every output at (q, u) into ``y``; return the power."""
        with np.errstate(all="ignore"):
            return self.output_map.fill(y, q, u)

    def advance(self, q, u, h, substeps, y):
        """(the state after h, whether it is finite); when it is, its outputs are in ``y``."""
        with np.errstate(all="ignore"):
            q = self.model.step(q, u, h, substeps)
        finite = bool(np.all(np.isfinite(q)))
        if finite:
            self.fill(y, q, u)
        return q, finite

    def advance_adaptive(self, q, u, h, rtol, atol, max_step, control, y):
        """As CompiledPlant.advance_adaptive, by SnakeModel.step_adaptive."""
        with np.errstate(all="ignore"):
            q, status = self.model.step_adaptive(q, u, h, rtol, atol, max_step, control)
        if status == 1:
            self.fill(y, q, u)
        return q, status


def select_plant(model, output_map, layout, u, folder=None, why_not_built=None):
    """(the plant step the FMU uses, None) — kernel.c's where LIBRARY loads and covers
    ``model`` — else (the numpy model's, the reason) (fmu_loader.select_kernel). Both offer
    ``advance(q, u, h, substeps, y)`` -> (the state after h, whether it is finite; when it is,
    every output at it is in ``y``) and ``fill(y, q, u)`` (every output; returns the power)."""
    return select_kernel(uncovered(model), lambda: load_kernel(folder, why_not_built),
                            lambda lib: CompiledPlant(lib, model, layout, u),
                            lambda: NumpyPlant(model, output_map))
