"""Results of a run: a numpy structured array (``time`` and every connector as
``component.variable``), written to CSV with a ``.meta.json`` side-car, atomically."""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from fmu_framework.atomic import write_text


def structured(data: np.ndarray, columns: list) -> np.ndarray:
    """The rows of ``data`` (time, then ``columns``) as a structured array: a view of them,
    no copy, where ``data`` is a C-contiguous float64 array (the master's is)."""
    dtype = np.dtype([("time", "f8")] + [(c, "f8") for c in columns])
    data = np.ascontiguousarray(data, dtype=np.float64)
    if data.ndim != 2 or data.shape[1] != 1 + len(columns):
        raise ValueError(f"data of shape {data.shape} does not hold time and {len(columns)} columns")
    return data.view(dtype).reshape(data.shape[0])


def write_csv(result: np.ndarray, path: str | os.PathLike, meta: dict | None = None) -> Path:
    """Write a result as CSV (header: column names) and ``<stem>.meta.json`` (units, settings),
    each atomically: a reader never sees a half-written file."""
    path = Path(path)
    names = result.dtype.names or ()

    def write_rows(f):
        f.write(",".join(names) + "\n")
        np.savetxt(f, result.view((np.float64, len(names))).reshape(len(result), -1),
                   delimiter=",", fmt="%.17g")
    write_text(path, write_rows)
    if meta is not None:
        write_text(path.with_suffix(".meta.json"), lambda f: json.dump(meta, f, indent=1))
    return path


def read_csv(path: str | os.PathLike) -> np.ndarray:
    """Read a CSV written by :func:`write_csv` back into a structured array."""
    path = Path(path)
    with open(path) as f:
        names = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return structured(data, names[1:])
