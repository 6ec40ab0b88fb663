"""Helpers shared by the two slave classes; copied into each FMU as ``<package>/fmu_runtime.py``.

(Each FMU imports its own copy under its own package name: two FMUs in one process must not
bundle modules of the same top-level name.) Only pythonfmu, numpy and the standard library.

Error contract. pythonfmu 0.7.0 turns any Python exception escaping a callback into fmi2Fatal
and destroys the Python instance, after which the next call on that instance crashes the host.
So no callback may raise. Instead:
* a setter given a bad value logs an fmi2Error message naming the variable and the value
  (category ``logStatusError``), keeps the previous value and marks the instance invalid;
* ``exit_initialization_mode`` / ``do_step`` log the reason, and ``do_step`` returns False,
  which pythonfmu reports as fmi2Discard; nothing is computed from an invalid setting;
* setting a valid value again clears the mark, so a master can correct and go on.
"""
from __future__ import annotations

import math
import traceback

import numpy as np
from pythonfmu.enums import Fmi2Causality, Fmi2Status, Fmi2Variability
from pythonfmu.variables import Boolean, Real

CAUSALITY = {"input": Fmi2Causality.input, "output": Fmi2Causality.output,
             "parameter": Fmi2Causality.parameter}
VARIABILITY = {"fixed": Fmi2Variability.fixed, "tunable": Fmi2Variability.tunable,
               "continuous": Fmi2Variability.continuous, "discrete": Fmi2Variability.discrete}


class FmuInputError(ValueError):
    """A value set on the FMU is outside its domain; the message names variable and value."""


def declare(slave, kind, name, causality, getter, setter=None, *, start=None, unit=None,
            description=None, min=None, max=None, variability=None, depends_on=None):
    """Register one variable with pythonfmu and keep the attributes pythonfmu cannot write
    (unit, min, max, output dependencies) in ``slave.xml_extras`` for the post-build step.
    ``setter(value)`` may raise FmuInputError: it is wrapped so that it never escapes."""
    if variability is None:
        variability = {"input": "continuous", "output": "continuous", "parameter": "tunable"}[causality]
    cls = Real if kind == "Real" else Boolean
    var = cls(name, start=start, causality=CAUSALITY[causality],
              variability=VARIABILITY[variability], description=description,
              getter=getter, setter=None if setter is None else guarded(slave, name, setter))
    slave.register_variable(var)
    slave.xml_extras[name] = {"unit": unit, "min": min, "max": max, "depends_on": depends_on}
    return var


def guarded(slave, name, apply):
    def setter(value):
        try:
            apply(value)
        except FmuInputError as exc:
            slave.invalid[name] = str(exc)
            report_error(slave, str(exc))
        except Exception as exc:  # never let an exception reach pythonfmu (it would be fatal)
            slave.invalid[name] = f"{name}={value!r}: {exc}"
            report_error(slave, slave.invalid[name])
        else:
            slave.invalid.pop(name, None)
    return setter


def checked_real(name, value, *, lower=None, lower_inclusive=True, upper=None):
    """Return float(value) or raise FmuInputError naming the variable and the value."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise FmuInputError(f"{name}={value!r} is not a real number") from None
    if not math.isfinite(x):
        raise FmuInputError(f"{name}={x!r} is invalid: it must be finite")
    if lower is not None and (x < lower or (x == lower and not lower_inclusive)):
        op = ">=" if lower_inclusive else ">"
        raise FmuInputError(f"{name}={x!r} is invalid: it must be {op} {lower!r}")
    if upper is not None and x > upper:
        raise FmuInputError(f"{name}={x!r} is invalid: it must be <= {upper!r}")
    return x


def report_error(slave, message):
    """Log an error through the FMI logger (status fmi2Error, category logStatusError)."""
    slave.log(f"[{slave.instance_name}] {message}", Fmi2Status.error)


def invalid_settings(slave, when):
    """If any variable holds a rejected value, log why ``when`` cannot proceed; return True."""
    if not slave.invalid:
        return False
    report_error(slave, f"cannot {when}: invalid setting(s): " + "; ".join(slave.invalid.values()))
    return True


def check_step(slave, current_time, step_size):
    """Return True when the step may be taken (valid settings, finite positive step)."""
    if invalid_settings(slave, f"step from t={current_time!r}"):
        return False
    if not (math.isfinite(step_size) and step_size > 0.0):
        report_error(slave, f"step_size={step_size!r} at t={current_time!r} is invalid: "
                            "it must be finite and > 0")
        return False
    return True


def never_raise(method):
    """Wrap an FMI callback: an unexpected exception is logged and turned into False."""
    def wrapper(self, *args):
        try:
            return method(self, *args)
        except Exception as exc:
            report_error(self, f"internal error in {method.__name__}: {exc!r}\n"
                               + traceback.format_exc(limit=4))
            return False
    wrapper.__name__ = method.__name__
    return wrapper


# ----------------------------------------------------------------------------- fast paths
# pythonfmu's get_real/set_real call one Python getter/setter per variable; masters read and
# write whole blocks every step. A slave keeps its outputs (and inputs) in one numpy array
# laid out in value-reference order and serves such blocks with one indexing operation.


def block_indices(vrs, lo, size):
    """vrs - lo as an index array if every vr lies in [lo, lo + size), else None."""
    idx = np.asarray(vrs, dtype=np.intp) - lo
    if idx.size and idx.min() >= 0 and idx.max() < size:
        return idx
    return None


def finite_values(values):
    """values as a float array if all are finite, else None (the slow path then names them)."""
    v = np.asarray(values, dtype=float)
    return v if np.isfinite(v).all() else None
