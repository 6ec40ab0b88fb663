"""One FMU instance under the project master: fmpy's FMU2Slave with value references, pre-built
ctypes buffers, and a logger that keeps each instance's messages.

fmpy's native logger proxy keeps ONE Python logger per process, so every instance shares
:func:`_dispatch_log` and is told apart by its componentEnvironment value.
"""
from __future__ import annotations

import contextlib
import ctypes
import itertools
import os
import struct
from collections.abc import Callable, Sequence
from typing import Any

from fmpy import extract, read_model_description, sharedLibraryExtension
from fmpy import platform as fmpy_platform
from fmpy import platform_tuple as fmpy_platform_tuple
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Real,
    fmi2ValueReference,
)

from .fmpy_adapter import raw_function
from .values import as_bool as _as_bool
from .values import as_int as _as_int
from .values import as_real as _as_real
from .values import check_declared_bounds as _check_declared_bounds

_libc = ctypes.CDLL(None)
_calloc = _libc.calloc
_calloc.restype = ctypes.c_void_p
_calloc.argtypes = [ctypes.c_size_t, ctypes.c_size_t]
_free = _libc.free
_free.argtypes = [ctypes.c_void_p]

STATUS_NAMES = {0: "ok", 1: "warning", 2: "discard", 3: "error", 4: "fatal", 5: "pending"}

_instance_keys = itertools.count(1)
_live_instances: dict = {}


def _dispatch_log(env, _instance_name, status, _category, message):
    inst = _live_instances.get(env)
    text = message.decode("utf-8", "replace") if message else ""
    if inst is not None:
        inst.receive_log(status, text)


_LOGGER = fmi2CallbackLoggerTYPE(_dispatch_log)
_ALLOCATE = fmi2CallbackAllocateMemoryTYPE(_calloc)
_FREE = fmi2CallbackFreeMemoryTYPE(_free)
try:
    from fmpy.logging import addLoggerProxy as _add_logger_proxy
except Exception:  # pragma: no cover - fmpy without its native logging proxy
    _add_logger_proxy = None


def claim_logger_proxy() -> None:
    """Point fmpy's process-wide native logger proxy at this module's logger again.

    The proxy keeps ONE Python logger per process, the last one registered: code that runs
    fmpy.simulate_fmu with its own logger in between takes it over, and once that logger is
    freed, a message of a live instance of ours (routed through the proxy) would call freed
    memory. A run of kept-loaded instances therefore claims it first."""
    if _add_logger_proxy is not None:
        scratch = fmi2CallbackFunctions()
        scratch.logger = _LOGGER
        _add_logger_proxy(ctypes.byref(scratch))


class SimulationError(RuntimeError):
    """A run failed. ``component``, ``time`` and ``partial`` (the rows computed so far) say
    where and keep what was computed."""

    def __init__(self, message, component=None, time=None, partial=None, interrupted=None,
                 timed_out=False):
        super().__init__(message)
        self.component, self.time, self.partial = component, time, partial
        self.interrupted = interrupted      # "SIGINT" or "SIGTERM" for a run stopped by a signal
        self.timed_out = timed_out          # stopped at its wall-time limit



#: an FMI 3.0 type by its FMI 2.0 name (the native FMUs declare Real as Float64, Integer as Int32)
FMI2_TYPE_NAMES = {"Float64": "Real", "Int32": "Integer"}


def check_binary(path: str) -> None:
    """ValueError naming the file unless the FMU's shared library for this platform exists and,
    for ELF, every segment the loader maps and the section table lie within the file: loading
    a truncated library kills the process with SIGBUS, the master says why instead."""
    if not os.path.exists(path):
        where = os.path.join(*path.split(os.sep)[-3:])
        raise ValueError(f"it has no binary for this platform ({where})")
    size = os.path.getsize(path)
    with open(path, "rb") as f:
        head = f.read(64)
        if head[:4] != b"\x7fELF":
            return                       # PE or Mach-O: the loader's own checks
        if head[4] != 2 or len(head) < 64:
            raise ValueError(f"{os.path.basename(path)} is not a 64-bit ELF library")
        e_phoff, e_shoff = struct.unpack_from("<QQ", head, 32)
        e_phentsize, e_phnum, e_shentsize, e_shnum = struct.unpack_from("<HHHH", head, 54)
        ends = [e_phoff + e_phnum * e_phentsize, e_shoff + e_shnum * e_shentsize]
        if ends[0] <= size:
            f.seek(e_phoff)
            table = f.read(e_phnum * e_phentsize)
            for k in range(e_phnum):
                p_type, _flags, p_offset = struct.unpack_from("<IIQ", table, k * e_phentsize)
                p_filesz = struct.unpack_from("<Q", table, k * e_phentsize + 32)[0]
                if p_type == 1:          # PT_LOAD
                    ends.append(p_offset + p_filesz)
    if max(ends) > size:
        raise ValueError(f"{os.path.basename(path)} is damaged: {size} bytes, but its ELF headers "
                         f"need {max(ends)} (a truncated copy?)")


class FmuInstance:
    """One FMU instance with its value references, pre-built ctypes buffers and a logger
    that keeps the error messages the FMU sends."""

    def __init__(self, name, fmu_path, workdir):
        self.name = name
        self.md = read_model_description(str(fmu_path))
        for v in self.md.modelVariables:     # the master speaks FMI 2.0's type names
            v.type = FMI2_TYPE_NAMES.get(v.type, v.type)
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.unzipdir = extract(str(fmu_path), unzipdir=os.path.join(workdir, name))
        fmi3 = self.md.fmiVersion.startswith("3")
        check_binary(os.path.join(self.unzipdir, "binaries", fmpy_platform_tuple if fmi3 else fmpy_platform,
                                  self.md.coSimulation.modelIdentifier + sharedLibraryExtension))
        self.messages: list[tuple[int, str]] = []
        self._errors: list[str] = []
        self._one_vr, self._one_real = (fmi2ValueReference * 1)(), (fmi2Real * 1)()
        self._checked: dict[str, list] = {}     # set_values_once_checked's, by key
        if fmi3:
            self._instantiate_fmi3(name)
            return
        # fmpy's native logger proxy keeps ONE Python logger per process, so every instance
        # shares _dispatch_log and is told apart by its componentEnvironment value.
        self._key = next(_instance_keys)
        _live_instances[self._key] = self
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = _LOGGER
        self.callbacks.allocateMemory = _ALLOCATE
        self.callbacks.freeMemory = _FREE
        self.callbacks.componentEnvironment = self._key
        if _add_logger_proxy is not None:
            _add_logger_proxy(ctypes.byref(self.callbacks))
        self.fmu: Any = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=name)
        try:
            self.fmu.instantiate(callbacks=self.callbacks, loggingOn=True)
        except Exception as exc:
            _live_instances.pop(self._key, None)
            said = "; ".join(_one_line(text) for status, text in self.messages if status >= 3)
            raise RuntimeError(f"fmi2Instantiate failed: {said or exc}") from None
        self.alive = True
        # the raw ctypes functions (argtypes set by fmpy) for the stepping loop: fmpy's checked
        # wrappers cost ~3 us a call; the loop checks the returned status itself
        self.get_real_raw = raw_function(self.fmu, "fmi2GetReal")
        self.set_real_raw = raw_function(self.fmu, "fmi2SetReal")
        self.do_step_raw = raw_function(self.fmu, "fmi2DoStep")

    def _instantiate_fmi3(self, name: str) -> None:
        """An FMI 3.0 FMU behind FMU2Slave's calls (cosim.fmi3_slave); its log comes through a
        callback of its own."""
        from .fmi3_slave import Fmi3Slave
        try:
            self.fmu = Fmi3Slave(self.md, self.unzipdir, name, self.receive_log)
        except Exception as exc:
            said = "; ".join(_one_line(text) for status, text in self.messages if status >= 3)
            raise RuntimeError(f"fmi3InstantiateCoSimulation failed: {said or exc}") from None
        self._key = 0                       # not in _live_instances: its log comes directly
        self.alive = True
        self.get_real_raw, self.set_real_raw, self.do_step_raw = self.fmu.raw_functions()

    def check_status(self, status: int, what: str, time: float | None = None) -> None:
        """Raise SimulationError for a status above fmi2Warning, or for error messages the FMU
        logged during a call that returned ok (pythonfmu setters cannot return fmi2Error)."""
        if status <= 1 and not self._errors:
            return
        errors, self._errors = self._errors, []
        at = "" if time is None else f" at t={time:.6g}"
        if status > 1:
            detail = "; ".join(errors) or "no message"
            message = f"{self.name}{at}: {what} failed ({STATUS_NAMES.get(status, status)}): {detail}"
        else:
            message = f"{self.name}{at}: {what}: " + "; ".join(errors)
        raise SimulationError(message, self.name, time)

    def receive_log(self, status: int, text: str) -> None:
        """Keep a message the FMU logged; errors (status >= fmi2Error) also for the failure text."""
        self.messages.append((status, text))
        if status >= 3:
            self._errors.append(text)

    def call(self, what: str, fn: Callable[..., Any], *args: Any, time: float | None = None) -> Any:
        """Call one of fmpy's checked wrappers; its FMICallException becomes SimulationError."""
        try:
            result = fn(*args)
        except FMICallException as exc:
            self.check_status(exc.status, what, time)
            raise   # pragma: no cover - check_status always raises for status > 1
        self.check_status(0, what, time)
        return result

    def reals(self, names: Sequence[str]) -> tuple[Any, Any]:
        """(ctypes value-reference array, ctypes value buffer) for fast get/set of Reals."""
        vrs = (fmi2ValueReference * len(names))(*[self.variables[n].valueReference for n in names])
        return vrs, (fmi2Real * len(names))()

    def set_value(self, name: str, value: Any, time: float | None = None,
                  check_bounds: bool = False) -> None:
        """Set a parameter or input by name; ``check_bounds``: refuse a value outside the
        declared min/max here, before the FMU sees it (the master does, for every run)."""
        var = self.variables.get(name)
        if var is None:
            raise SimulationError(f"{self.name}.{name}: {self.md.modelName} has no variable "
                                  f"{name!r}", self.name, time)
        if var.causality not in ("parameter", "input"):
            raise SimulationError(f"{self.name}.{name} is an {var.causality} and cannot be set",
                                  self.name, time)
        try:
            if check_bounds and var.type in ("Real", "Integer"):
                _check_declared_bounds(name, var, value)
            if var.type == "Real":
                self._set_one_real(name, var.valueReference, _as_real(name, value), value)
            elif var.type == "Boolean":
                self.call(f"setting {name}={value!r}", self.fmu.setBoolean, [var.valueReference],
                          [_as_bool(name, value)])
            elif var.type in ("Integer", "Enumeration"):
                self.call(f"setting {name}={value!r}", self.fmu.setInteger, [var.valueReference],
                          [_as_int(name, value)])
            else:
                raise SimulationError(f"{self.name}.{name}: type {var.type} not supported")
        except ValueError as exc:
            raise SimulationError(f"{self.name}.{exc}", self.name, time) from None

    def set_values_once_checked(self, key: str, items: list) -> None:
        """Set ``items`` [(name, value)], as set_value(check_bounds=True) sets them, in order;
        ``key`` names them (a parameter set: the same values at every run of this instance):
        the first call checks and converts each, later ones set the Reals the checked numbers
        through the raw function (the rest as the first call)."""
        checked = self._checked.get(key)
        if checked is None:
            for name, value in items:
                self.set_value(name, value, check_bounds=True)
            var = self.variables         # every name is one: set_value refused any other
            self._checked[key] = [(name, value, var[name].valueReference, _as_real(name, value))
                                  if var[name].type == "Real" else (name, value, None, None) for name, value in items]
            return
        for name, value, vr, number in checked:
            if vr is None:
                self.set_value(name, value, check_bounds=True)
            else:
                self._set_one_real(name, vr, number, value)

    def _set_one_real(self, name: str, vr: int, number: float, given: Any) -> None:
        """fmi2SetReal of one value through the raw function and a kept one-element buffer (a
        run sets its whole parameter set so; fmpy's wrapper builds two ctypes arrays a call),
        checked as :meth:`call` checks."""
        self._one_vr[0], self._one_real[0] = vr, number
        status = self.set_real_raw(self.fmu.component, self._one_vr, 1, self._one_real)
        if status > 1 or self._errors:
            self.check_status(status, f"setting {name}={given!r}")

    def close(self) -> None:
        """Terminate and free the instance (once; its unpacked folder is the caller's)."""
        if self.alive:
            self.alive = False
            with contextlib.suppress(Exception):
                self.fmu.terminate()
            with contextlib.suppress(Exception):
                self.fmu.freeInstance()
            _live_instances.pop(self._key, None)


def _one_line(text) -> str:
    return " ".join(part.strip() for part in str(text).splitlines() if part.strip())
