"""Where results go: the output-path policy, checked before a run (a path that cannot be
written, two outputs on one file, an output over the run's input are refused naming the path)."""
from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path


def check_output_path(output: str | os.PathLike, what: str = "output") -> None:
    """ValueError naming ``output`` (as ``what``) unless a file can be written there (checked
    before a run)."""
    path = Path(output)
    if path.is_dir():
        raise ValueError(f"{what} {str(path)!r} is a directory, not a file")
    folder = path.parent if str(path.parent) else Path(".")
    existing = next((p for p in (folder, *folder.parents) if p.exists()), Path("."))
    if not existing.is_dir() or not os.access(existing, os.W_OK):
        raise ValueError(f"{what} {str(path)!r} cannot be written: {str(existing)!r} is not a "
                         "writable folder")


def check_output_paths(outputs: dict, inputs: Iterable = ()) -> None:
    """ValueError unless every output ({what: path}, None for none) can be written, no two
    outputs are the same file, and none is one of ``inputs`` (an output written over the
    archive it was computed from loses the archive)."""
    seen: dict[str, tuple[str, object]] = {}
    for what, path in outputs.items():
        if path is None:
            continue
        check_output_path(path, what)
        real = os.path.realpath(path)
        for src in inputs:
            if real == os.path.realpath(src):
                raise ValueError(f"{what} {str(path)!r} would overwrite the input {str(src)!r}")
        if real in seen:
            raise ValueError(f"{what} {str(path)!r} is the same file as {seen[real][0]} "
                             f"{str(seen[real][1])!r}: give them different names")
        seen[real] = (what, path)


def csv_outputs(output: str | os.PathLike | None) -> dict:
    """What a CSV result at ``output`` writes: the CSV and its ``.meta.json`` side-car."""
    if output is None:
        return {}
    return {"output": output, "its metadata": Path(output).with_suffix(".meta.json")}
