"""An FMI 3.0 co-simulation FMU behind the calls the project master makes of an FMI 2.0 one.

fmpy's FMU3Slave names things the FMI 3.0 way (Float64, Int32, enterInitializationMode with the
experiment); :class:`Fmi3Slave` offers the FMU2Slave methods cosim.instance and cosim.master
use (setupExperiment, enter/exitInitializationMode, setReal/Integer/Boolean, getReal, reset,
terminate, freeInstance, ``component``) and the stepping loop's raw calls in fmi2's shapes
(:meth:`raw_functions`). The variable types map as the native FMUs declare them: Real =
Float64, Integer = Int32, Boolean = Boolean.
"""
from __future__ import annotations

import ctypes
from collections.abc import Callable, Sequence
from typing import Any

from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64

from .fmpy_adapter import raw_function


class Fmi3Slave:
    """fmpy's FMU3Slave of one FMU, instantiated (``log(status, text)`` gets its messages)."""

    def __init__(self, md: Any, unzipdir: str, name: str, log: Callable[[int, str], None]):
        self.slave = FMU3Slave(guid=md.guid, unzipDirectory=unzipdir,
                               modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self.slave.instantiate(loggingOn=True, logMessage=lambda _env, status, _category, message:
                               log(int(status), message.decode("utf-8", "replace") if message else ""))
        self.component = self.slave.component
        self._experiment: tuple[float, float | None] = (0.0, None)

    # ------------------------------------------------------------------ FMU2Slave's calls
    def setupExperiment(self, tolerance: float | None = None, startTime: float = 0.0,
                        stopTime: float | None = None) -> None:
        """FMI 3.0 takes the experiment at fmi3EnterInitializationMode: kept until then."""
        self._experiment = (startTime, stopTime)

    def enterInitializationMode(self) -> None:
        """fmi3EnterInitializationMode with the experiment setupExperiment kept."""
        start, stop = self._experiment
        self.slave.enterInitializationMode(startTime=start, stopTime=stop)

    def exitInitializationMode(self) -> None:
        """fmi3ExitInitializationMode."""
        self.slave.exitInitializationMode()

    def setReal(self, vr: Sequence[int], values: Sequence[float]) -> None:
        """fmi3SetFloat64."""
        self.slave.setFloat64(vr, values)

    def getReal(self, vr: Sequence[int]) -> list:
        """fmi3GetFloat64."""
        return self.slave.getFloat64(vr)

    def setInteger(self, vr: Sequence[int], values: Sequence[int]) -> None:
        """fmi3SetInt32."""
        self.slave.setInt32(vr, values)

    def setBoolean(self, vr: Sequence[int], values: Sequence[bool]) -> None:
        """fmi3SetBoolean."""
        self.slave.setBoolean(vr, values)

    def doStep(self, t: float, h: float) -> None:
        """fmi3DoStep (no event mode, no early return)."""
        self.slave.doStep(t, h)

    def reset(self) -> None:
        """fmi3Reset."""
        self.slave.reset()

    def terminate(self) -> None:
        """fmi3Terminate."""
        self.slave.terminate()

    def freeInstance(self) -> None:
        """fmi3FreeInstance."""
        self.slave.freeInstance()

    # ------------------------------------------------------------------ the stepping loop's
    def raw_functions(self) -> tuple[Callable, Callable, Callable]:
        """(get_real, set_real, do_step) taking fmi2's arguments, returning the status."""
        get, put, step = (raw_function(self.slave, n) for n in ("fmi3GetFloat64", "fmi3SetFloat64", "fmi3DoStep"))
        flags = [fmi3Boolean() for _ in range(3)]
        last = fmi3Float64()
        refs = [ctypes.byref(f) for f in flags] + [ctypes.byref(last)]
        return (lambda c, vrs, n, buf: get(c, vrs, n, buf, n),
                lambda c, vrs, n, buf: put(c, vrs, n, buf, n),
                lambda c, t, h, no_set: step(c, t, h, no_set, *refs))
