"""The runtime inside every pythonfmu FMU of the project: the slave base class over the variable
table (fmu_framework.table) and the loader of its C kernels (fmu_framework.loader).

The build copies this file into each FMU as ``<package>/fmu_runtime.py``, beside the copies
``fmu_table.py`` and ``fmu_loader.py`` of the other two (two FMUs in one process must not bundle
modules of the same top-level name), so it needs only pythonfmu, numpy and the standard library.
In the source tree ``<package>/fmu_runtime.py`` re-exports it; compiling the kernels is the
build's (fmu_framework.build). Native-only code imports the table, never this module.

:class:`TableSlave` registers the variables with pythonfmu from the table, keeps the inputs,
the outputs and the parameters in numpy arrays laid out in table order, serves block get/set of
whole input or output ranges, checks every value against the declared bounds, and saves all of
it in the FMU state.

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

import json
import math
import os
import traceback
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from pythonfmu import DefaultExperiment, Fmi2Slave
from pythonfmu.enums import Fmi2Causality, Fmi2Status, Fmi2Variability
from pythonfmu.variables import Boolean, Integer, Real

try:                        # inside an FMU: the build's copies beside this file
    from . import fmu_loader as _loader  # type: ignore[attr-defined]
    from . import fmu_table as _table  # type: ignore[attr-defined]
except ImportError:         # in the source tree
    from . import loader as _loader
    from . import table as _table

DOUBLE_P, INT_P, double_pointer = _loader.DOUBLE_P, _loader.INT_P, _loader.double_pointer
extension, library_name, load_extension = _loader.extension, _loader.library_name, _loader.load_extension
load_library, select_kernel = _loader.load_library, _loader.select_kernel
BUILD_CONFIG, DEFAULT_VARIABILITY, MESSAGES = _table.BUILD_CONFIG, _table.DEFAULT_VARIABILITY, _table.MESSAGES
KERNEL_CHOICES, KERNEL_CODES, FmuInputError = _table.KERNEL_CHOICES, _table.KERNEL_CODES, _table.FmuInputError
Variable, block_indices, checked_real, say = _table.Variable, _table.block_indices, _table.checked_real, _table.say
expand, layout, model_description_extras = _table.expand, _table.layout, _table.model_description_extras

__all__ = ["BUILD_CONFIG", "DEFAULT_VARIABILITY", "DOUBLE_P", "INT_P", "KERNEL_CHOICES", "KERNEL_CODES",
           "MESSAGES", "FmuInputError", "TableSlave", "Variable", "block_indices", "checked_real",
           "double_pointer", "expand", "extension", "layout", "library_name", "load_extension",
           "load_library", "model_description_extras", "never_raise", "report_error", "say",
           "select_kernel"]

VARIABLE_CLASS = {"Real": Real, "Boolean": Boolean, "Integer": Integer}
PLAIN_TYPE = {"Real": float, "Boolean": bool, "Integer": int}    # a value as pythonfmu wants it

CAUSALITY = {"input": Fmi2Causality.input, "output": Fmi2Causality.output,
             "parameter": Fmi2Causality.parameter,
             "calculatedParameter": Fmi2Causality.calculatedParameter}
VARIABILITY = {"fixed": Fmi2Variability.fixed, "tunable": Fmi2Variability.tunable,
               "continuous": Fmi2Variability.continuous, "discrete": Fmi2Variability.discrete}


















def report_error(slave: Fmi2Slave, message: str) -> None:
    """Log an error through the FMI logger (status fmi2Error, category logStatusError)."""
    slave.log(f"[{slave.instance_name}] {message}", Fmi2Status.error)


def never_raise(method: Callable[..., Any]) -> Callable[..., Any]:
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




class TableSlave(Fmi2Slave):
    """A pythonfmu slave whose interface is one variable table (``TABLE``).

    Storage, in table order: ``self.inputs`` (every Real input), ``self.outputs`` (every
    output; a subclass keeps it current, or overrides :meth:`current_outputs`), and
    ``self.parameters`` (row name -> numpy array of its values) and the read-only
    ``calculatedParameter`` rows in ``self.calculated`` (row name -> array; the subclass sets
    them, a master can only read them). A subclass implements the
    equations in its model and reacts to changes through :meth:`inputs_changed` and
    :meth:`parameter_changed`. The sizes of the index ranges (e.g. {"n": 6, "n-1": 5}) and the
    DefaultExperiment come from the build config, ``resources/fmu_build.json``.

    pythonfmu's get_real/set_real call one Python getter/setter per variable; masters read and
    write whole blocks every step, so a request that lies inside the input or the output block
    of value references is served with one indexing operation (values are still checked).
    """

    TABLE: tuple = ()
    author = "snake-cosim developers"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.invalid = {}        # variable -> why its last value was refused
        self._blocks = {}        # (kind, value references) -> where they lie
        with open(os.path.join(self.resources, BUILD_CONFIG)) as f:
            config = json.load(f)
        self.build_config = config
        self.sizes = dict(config["sizes"])
        self.version = config.get("version")
        self.default_experiment = DefaultExperiment(**config["default_experiment"])
        self.input_layout = layout(self.TABLE, self.sizes, "input")
        self.output_layout = layout(self.TABLE, self.sizes, "output")
        # inputs hold their declared start values until a master sets them (FMI 2.0: an
        # unconnected input keeps its start)
        self.inputs = np.array([float(x) for row in self.TABLE if row.causality == "input"
                                for x in row.starts(self.sizes)], dtype=float)
        self.outputs = np.zeros(sum(s.stop - s.start for s in self.output_layout.values()))
        self.parameters = self.default_parameters()
        self.calculated = {row.name: np.zeros(row.count(self.sizes))
                           for row in self.TABLE if row.causality == "calculatedParameter"}
        self._register_table()

    # ------------------------------------------------------------------ the table
    def default_parameters(self) -> dict:
        """{row: array of its start values} of every parameter row."""
        dtype = {"Boolean": bool, "Integer": np.int64, "Real": float}
        return {row.name: np.array(row.starts(self.sizes), dtype=dtype[row.type])
                for row in self.TABLE if row.causality == "parameter"}

    def _register_table(self):
        first: dict[str, int] = {}
        offsets = {"input": 0, "output": 0}
        self._output_names = [name for name, row, _ in expand(self.TABLE, self.sizes)
                              if row.causality == "output"]
        for name, row, i in expand(self.TABLE, self.sizes):
            if row.causality == "parameter":
                getter, setter = self._parameter_access(name, row, i)
            elif row.causality == "calculatedParameter":
                getter, setter = (lambda v=self.calculated[row.name], i=i,
                                  plain=PLAIN_TYPE[row.type]: plain(v[i])), None
            else:
                k = offsets[row.causality]
                offsets[row.causality] += 1
                getter, setter = ((lambda k=k: self.inputs[k]), self._input_setter(name, row, k)) \
                    if row.causality == "input" else ((lambda k=k: self.checked_outputs()[k]), None)
            cls = VARIABLE_CLASS[row.type]
            start = None if row.causality == "output" else row.start_of(i)
            var = cls(name, start=start, causality=CAUSALITY[row.causality],
                      variability=VARIABILITY[row.variability or DEFAULT_VARIABILITY[row.causality]],
                      description=row.text(i + 1), getter=getter, setter=setter)
            self.register_variable(var)
            first.setdefault(row.causality, var.value_reference)
        self._input_vr0 = first.get("input", 0)
        self._output_vr0 = first.get("output", 0)

    def _guarded(self, name, apply):
        def setter(value):
            try:
                apply(value)
            except FmuInputError as exc:
                self.invalid[name] = str(exc)
                report_error(self, str(exc))
            except Exception as exc:  # never let an exception reach pythonfmu (fatal)
                self.invalid[name] = f"{name}={value!r}: {exc}"
                report_error(self, self.invalid[name])
            else:
                self.invalid.pop(name, None)
        return setter

    def _input_setter(self, name, row, k):
        def apply(value):
            self.inputs[k] = row.check(name, value, self.sizes)
            self.inputs_changed()
        return self._guarded(name, apply)

    def _parameter_access(self, name, row, i):
        values = self.parameters[row.name]

        def apply(value):
            values[i] = row.check(name, value, self.sizes)
            self.parameter_changed(row.name)
        plain = PLAIN_TYPE[row.type]
        getter = lambda: plain(values[i])
        return getter, self._guarded(name, apply)

    def checked_outputs(self) -> np.ndarray:
        """:meth:`current_outputs`, every one finite: else the first non-finite is logged as an
        error naming it, and the instance refuses to step until the outputs are finite again."""
        y = self.current_outputs()
        total = float(y.sum())
        if total - total == 0.0:
            self.invalid.pop("outputs", None)
            return y
        k = int(np.flatnonzero(~np.isfinite(y))[0])
        message = say("output_not_finite", name=self._output_names[k], value=y[k])
        if self.invalid.get("outputs") != message:
            self.invalid["outputs"] = message
            report_error(self, message)
        return y

    # ------------------------------------------------------------------ hooks
    def current_outputs(self) -> np.ndarray:
        """The output array (table order) for the current inputs and state."""
        return self.outputs

    def inputs_changed(self) -> None:
        """Called after an input was set (one variable or a block)."""

    def parameter_changed(self, name: str) -> None:
        """Called after a value of the parameter row ``name`` was set."""

    def log_kernel(self, what: str, reason: str | None) -> None:
        """Log which step ``what`` ("plant step", ...) runs: the compiled C kernel (``reason``
        None) or the numpy model, and why."""
        if reason is None:
            self.log(f"[{self.instance_name}] {what}: compiled C kernel")
        else:
            self.log(f"[{self.instance_name}] {what}: numpy model ({reason})")

    # ------------------------------------------------------------------ checks
    def invalid_settings(self, when: str) -> bool:
        """If any variable holds a rejected value, log why ``when`` cannot proceed."""
        if not self.invalid:
            return False
        report_error(self, say("invalid_settings", when=when, reasons="; ".join(self.invalid.values())))
        return True

    def initialise_model(self, build: Callable[[], Any], error_type: type[Exception],
                         key: str = "parameters") -> bool:
        """At exit_initialization_mode: refuse while a variable holds a rejected value, else run
        ``build()`` (the model from the parameters); its ``error_type`` (a refused combination
        of values, e.g. a patch with min > max) is logged and marks the instance invalid under
        ``key`` until a later initialisation succeeds."""
        self.invalid.pop(key, None)
        if self.invalid_settings("initialize"):
            return False
        try:
            build()
        except error_type as exc:
            self.invalid[key] = str(exc)
            report_error(self, str(exc))
            return False
        return True

    def check_step(self, current_time: float, step_size: float) -> bool:
        """True when the step may be taken (valid settings, finite positive step)."""
        if self.invalid_settings(f"step from t={current_time!r}"):
            return False
        if not (math.isfinite(step_size) and step_size > 0.0):
            report_error(self, say("invalid_step", h=step_size, t=current_time))
            return False
        return True

    # ------------------------------------------------------------------ block get/set
    def _block(self, vrs, kind, lo, size, key=None):
        """Where ``vrs`` lie in the input or output array (``kind``): an int for one value
        reference, a slice for a run, an index array otherwise, None if any lies outside.
        Remembered per request (``key``, default the references): a master asks the same at
        every step (the container of ``fmpy simulate`` one variable at a time)."""
        if len(vrs) == 1:
            k = vrs[0] - lo
            return k if 0 <= k < size else None
        key = (kind, tuple(vrs) if key is None else key)
        idx = self._blocks.get(key, False)
        if idx is not False:
            return idx
        idx = block_indices(vrs, lo, size)
        if len(self._blocks) < 256:
            self._blocks[key] = idx
        return idx

    def get_real(self, vrs: Sequence[int]) -> list:
        """fmi2GetReal: a block of inputs or outputs in one indexing, else pythonfmu's getters."""
        y = self.checked_outputs()
        idx = self._block(vrs, "output", self._output_vr0, y.size)
        if idx is None:
            return super().get_real(vrs)
        return [float(y[idx])] if isinstance(idx, int) else y[idx].tolist()

    def set_real(self, vrs: Sequence[int], values: Sequence[float]) -> None:
        """fmi2SetReal: a block of inputs checked and set at once, else pythonfmu's setters."""
        if not self.invalid:
            idx = self._block(vrs, "input", self._input_vr0, self.inputs.size)
            total = sum(values)
            if idx is not None and total - total == 0.0:   # all finite; else the per-variable
                self._store_inputs(idx, values)            # path names the bad one
                return
        super().set_real(vrs, values)

    def _store_inputs(self, idx, values):
        self.inputs[idx] = values[0] if isinstance(idx, int) else values
        self.inputs_changed()

    # The two calls of the FMUs' own wrapper (fmu_framework/native, patch 11); pythonfmu's
    # binary never calls them, and get_real/set_real stay the reference.
    def real_snapshot(self) -> tuple[int, bytes]:
        """(first value reference, float64 bytes) of the output block in the current state: the
        wrapper serves fmi2GetReal of outputs from a copy until the next call that can change
        a value (a set, doStep, reset, ...)."""
        return self._output_vr0, self.checked_outputs().tobytes()

    def set_real_block(self, vrs: bytes, values: bytes) -> None:
        """fmi2SetReal of several finite values (the wrapper checked) as bytes: uint32 value
        references, float64 values."""
        refs, v = np.frombuffer(vrs, dtype=np.uint32), np.frombuffer(values, dtype=np.float64)
        if not self.invalid:
            idx = self._block(refs, "input", self._input_vr0, self.inputs.size, key=vrs)
            if idx is not None:
                self._store_inputs(idx, v)
                return
        self.set_real(refs.tolist(), v.tolist())

    # ------------------------------------------------------------------ FMU state
    # pythonfmu's default stores only registered variables through their getters; the arrays
    # and the model state are saved here. JSON (pythonfmu's serialisation) keeps floats
    # exactly (shortest repr round-trips).
    def _get_fmu_state(self):
        return {"inputs": self.inputs.tolist(),
                "parameters": {k: v.tolist() for k, v in self.parameters.items()},
                "invalid": dict(self.invalid), "model": self.get_model_state()}

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> dict:
        """pythonfmu's JSON decoding, which must not raise (an exception here is fatal to the
        instance): bytes that are no state of this flavour (e.g. the native flavour's) come
        back as a refusal that :meth:`_set_fmu_state` reports."""
        try:
            return json.loads(state.decode("utf-8"))
        except (UnicodeDecodeError, ValueError):
            native = state.startswith(b"snake-cosim native FMU state")
            return {"refused": "it was saved by the native flavour of this FMU (restore it there)"
                    if native else f"{len(state)} bytes that are not a JSON FMU state of the "
                                   "pythonfmu flavour"}

    def _set_fmu_state(self, state):
        if "refused" in state:
            message = f"cannot restore the FMU state: {state['refused']}"
            self.invalid["state"] = message
            report_error(self, message)
            return
        self.invalid.pop("state", None)
        try:
            self.inputs[:] = state["inputs"]
            for key, values in state["parameters"].items():
                self.parameters[key][:] = values
            self.invalid = dict(state["invalid"])
            self.set_model_state(state["model"])
        except Exception as exc:   # never raise into pythonfmu (it would be fatal)
            report_error(self, f"cannot restore the FMU state: {exc!r}")

    def get_model_state(self) -> Any:
        """JSON-able state of the model beyond inputs and parameters."""
        return None

    def set_model_state(self, state: Any) -> None:
        """Restore what :meth:`get_model_state` returned."""
