"""Where results go: the output-path policy, checked before a run.

What sits at a path decides how it is written (:mod:`fmu_framework.atomic`: a file is
replaced atomically, a symlink's target so, a device, FIFO or ``-`` written as a stream,
anything else refused). The extension decides the format: a result is CSV (``.csv``; a stream
without extension too) or ``.npz``; a plot takes matplotlib's formats (``.png``, ``.svg``,
``.pdf``, ...; a stream without extension gets PNG). Refused before a run, naming the path as
given: a path nothing can be written to, an extension whose format cannot be written, two
outputs on one file, an output over the run's input. A stream gets the result only: its
side files (``.meta.json``, ``.partial.csv``) are not written, and the rows kept on a failure go
to the stream itself.
"""
from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

from fmu_framework.atomic import STDOUT, output_target

#: the result formats, by extension (cosim.results.RESULT_WRITERS writes them)
RESULT_FORMATS = (".csv", ".npz")


def plot_formats() -> tuple[str, ...]:
    """The extensions matplotlib writes (".png", ".svg", ".pdf", ...)."""
    from matplotlib.backend_bases import FigureCanvasBase
    return tuple(f".{k}" for k in FigureCanvasBase.get_supported_filetypes())


def is_stream(output: str | os.PathLike) -> bool:
    """Whether ``output`` is written as a stream (``-``, a device, a FIFO)."""
    try:
        return output_target(output).stream
    except ValueError:
        return False


def check_output_path(output: str | os.PathLike, what: str = "output",
                      formats: tuple[str, ...] | None = None) -> None:
    """ValueError naming ``output`` (as ``what``) unless it can be written (checked before a
    run) in a format of ``formats`` (extensions; None: any), by the output policy."""
    try:
        target = output_target(output)
    except ValueError as exc:
        raise ValueError(f"{what} {exc}") from None
    suffix = Path(os.fspath(output)).suffix.lower()
    if formats is not None and suffix not in formats and not (target.stream and not suffix):
        have = f"the extension {suffix!r}" if suffix else "no extension"
        raise ValueError(f"{what} {os.fspath(output)!r} has {have}: it is written as "
                         f"{', '.join(formats)} (the extension picks the format)")
    if target.stream:
        if not target.stdout and not os.access(target.path, os.W_OK):
            raise ValueError(f"{what} {os.fspath(output)!r} cannot be written: permission denied")
        return
    folder = target.path.parent                          # "." for a bare file name
    existing = next((p for p in (folder, *folder.parents) if p.exists()), Path("."))
    if not existing.is_dir() or not os.access(existing, os.W_OK):
        raise ValueError(f"{what} {os.fspath(output)!r} cannot be written: {str(existing)!r} is not a "
                         "writable folder")


def check_output_paths(outputs: dict, inputs: Iterable = (), formats: dict | None = None) -> None:
    """ValueError unless every output ({what: path}, None for none) can be written in a format
    of ``formats[what]`` (default: any), no two outputs are the same file, and none is one of
    ``inputs`` (an output written over the archive it was computed from loses the archive)."""
    seen: dict[str, tuple[str, object]] = {}
    for what, path in outputs.items():
        if path is None:
            continue
        real = STDOUT if os.fspath(path) == STDOUT else os.path.realpath(path)
        for src in inputs:
            if real == os.path.realpath(src):
                raise ValueError(f"{what} {str(path)!r} would overwrite the input {str(src)!r}")
        if real in seen:
            raise ValueError(f"{what} {str(path)!r} is the same file as {seen[real][0]} "
                             f"{str(seen[real][1])!r}: give them different names")
        seen[real] = (what, path)
    for what, path in outputs.items():
        if path is not None:
            check_output_path(path, what, (formats or {}).get(what))


def meta_path(output: str | os.PathLike) -> Path | None:
    """Where a result's ``.meta.json`` side file goes: beside the path as given (None for a
    stream, which gets the result only)."""
    return None if is_stream(output) else Path(output).with_suffix(".meta.json")


def csv_outputs(output: str | os.PathLike | None) -> dict:
    """What a result at ``output`` writes: the result and its ``.meta.json`` side file."""
    if output is None:
        return {}
    meta = meta_path(output)
    return {"output": output} | ({} if meta is None else {"its metadata": meta})
