"""Loading what a pythonfmu FMU ships besides Python: its C kernels (the plant's step, the
controller's), built at FMU build time by the system C compiler and loaded with ctypes at
instantiation, numpy as reference and fallback; and the Python extensions a build option names.

The build copies this file into each pythonfmu FMU as ``<package>/fmu_loader.py``; in the source
tree ``<package>/fmu_loader.py`` re-exports it.
"""
from __future__ import annotations

import ctypes
import functools
import os
import sys
from collections.abc import Callable
from typing import Any

import numpy as np

DOUBLE_P = ctypes.POINTER(ctypes.c_double)


INT_P = ctypes.POINTER(ctypes.c_int)


def double_pointer(a: np.ndarray) -> Any:
    """The ``double *`` of a C-contiguous float64 array, for a kernel's functions."""
    return a.ctypes.data_as(DOUBLE_P)


def library_name(stem: str) -> str:
    """The file name of shared library ``stem`` on this platform (libstem.so, .dylib, .dll)."""
    return f"lib{stem}" + (".dll" if os.name == "nt" else ".dylib" if sys.platform == "darwin" else ".so")


def load_extension(spec: str) -> Any:
    """The object "module:Name" names, imported from the running Python's path (ImportError,
    AttributeError where it is not there)."""
    import importlib
    module, _, name = spec.partition(":")
    return getattr(importlib.import_module(module), name) if name else None


def extension(config: dict, key: str, default: Any) -> Any:
    """The class a build option of fmu_framework.build.EXTENSION_OPTIONS names
    ("module:Class", imported from the host's path), else ``default``."""
    spec = config.get("extensions", {}).get(key)
    return load_extension(spec) if spec else default


def select_kernel(uncovered: str | None, load: Callable[[], tuple[Any, str | None]],
                  compiled: Callable[[Any], Any], numpy_step: Callable[[], Any]) -> tuple[Any, str | None]:
    """The one kernel interface of the FMUs: (the compiled step, None) where the model is
    covered (``uncovered`` is None) and ``load()`` gives the library, else (the numpy step, why).
    Both steps offer the same calls and carry ``name`` ("c" or "numpy", :data:`KERNEL_CODES`)."""
    lib, reason = (None, uncovered) if uncovered is not None else load()
    return (numpy_step(), reason) if lib is None else (compiled(lib), None)


def load_library(path: str | os.PathLike, declare: Callable[[Any], None],
                 why_not_built: str | None = None) -> tuple[Any, str | None]:
    """(library, None) if the shared library at ``path`` loads (``declare(lib)`` sets its
    function signatures), else (None, the reason); ``why_not_built``: the build's reason for
    not shipping it. Loaded once per path and process (an FMU loads it at every initialisation)."""
    path = os.fspath(path)
    if not os.path.exists(path):
        return None, f"{os.path.basename(path)} is not in the FMU: " + (
            why_not_built or "built without a C compiler, or with kernel=numpy")
    try:
        return _open_library(path, declare), None
    except (OSError, AttributeError) as exc:    # not a library here / one without our functions
        return None, f"{os.path.basename(path)} does not load on this host: {exc}"


@functools.lru_cache(maxsize=16)
def _open_library(path: str, declare):
    lib = ctypes.CDLL(path)
    declare(lib)
    return lib

