"""The C helpers of the master (the stepping loop, the C host), compiled on first use by the
project's one compile path (fmu_framework.compiler: cached by content in the user's cache
folder, so runs in temporary folders of their own, and other processes, keep finding them)."""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path


def compile_helper(source: Path, name: str, purpose: str, flags: Sequence[str] = (),
                   libraries: Sequence[str] = ()) -> Path:
    """``source`` compiled by the system C compiler ($CC, else ``cc``) for ``purpose``
    ("library" or "program") with the FMI headers of the installed fmpy (both versions) and
    ``flags``, linked with ``libraries``; the artefact's path in the cache. NativeBuildError
    (a RuntimeError) naming ``source`` where there is no compiler or it fails."""
    from fmu_framework.compiler import compile_c, source_files
    from fmu_framework.native_build import FMI3, fmi_headers
    return compile_c(source_files(source), [source.name], name, purpose, flags=flags, libraries=libraries,
                     include_dirs=[fmi_headers(FMI3)], what=source.name)
