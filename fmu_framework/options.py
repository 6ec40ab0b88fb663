"""Build options for what an FMU may ship compiled: "auto" (compile where it works, else fall
back with a warning), "required" (compile or fail) or "off" (the fallback)."""
from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

from .compiler import NativeBuildError
from .table import KERNEL_CHOICES


def optional_build(option: str, value: str, choices: tuple, build: Callable,
                   error: type[Exception], fallback: str) -> Any:
    """``choices`` = (auto, required, off) names of ``option``; returns (what ``build()``
    returned, None), or (None, the reason) when ``value`` is off or, for auto, when ``build``
    raised ``error`` (warned, saying ``fallback``). ValueError names a value not in ``choices``."""
    _auto, required, off = choices
    if value not in choices:
        raise ValueError(f"{option}={value!r} is invalid: choose one of {', '.join(choices)}")
    if value == off:
        return None, f"built with {option}={off}"
    try:
        return build(), None
    except error as exc:
        if value == required:
            raise
        warnings.warn(f"{exc}; {fallback}", stacklevel=4)
        return None, str(exc)


def kernel_build(compile_kernel: Callable, fallback: str) -> Callable:
    """The ``native`` hook of an FmuSpec whose FMU ships a C kernel: with the build option
    ``kernel`` "auto" it runs ``compile_kernel(package_copy)`` where the system C compiler works
    (else the FMU runs its numpy model, with a warning here saying ``fallback`` and a log message
    in the FMU), "c" requires it, "numpy" ships the numpy model alone. Records {"kernel": "c" or
    "numpy", "reason": why not c} in the build config."""
    def native(package_copy, kernel="auto", **_) -> dict:
        library, reason = optional_build("kernel", kernel, KERNEL_CHOICES,
                                         lambda: compile_kernel(package_copy), NativeBuildError,
                                         fallback)
        return {"kernel": "numpy" if library is None else "c", "reason": reason}
    return native
