"""Results of a run: :class:`SimulationResult`, a numpy structured array (``time`` and every
connector as ``component.variable``) that knows what it is - units, archive, parameter set,
start values, step, the snake's link half lengths - in the manner of python-control's
``TimeResponseData``; it writes itself to CSV with a ``.meta.json`` side-car (atomically),
plots itself (:mod:`cosim.plots`) and gives its figures of merit (:mod:`cosim.metrics`)."""
from __future__ import annotations

import functools
import io
import json
import os
import zipfile
from pathlib import Path
from typing import Any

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


class SimulationResult(np.ndarray):
    """A run's rows (index a column by name: ``r["plant.v"]``; ``len(r)`` rows) and what the run
    was, its ``meta`` (as :func:`cosim.master.simulate` writes it to ``.meta.json``), read
    through ``units`` {column: unit}, ``archive`` (the SSP's path), ``parameter_set``,
    ``start_values`` (as the user gave them), ``step_size`` and ``link_half_lengths`` (l_i of
    the plant, m). Slicing rows keeps that; a column is a plain float array."""

    meta: dict | None

    def __new__(cls, rows: np.ndarray, meta: dict | None = None) -> SimulationResult:
        result = np.asarray(rows).view(cls)
        result.meta = meta
        return result

    def __array_finalize__(self, obj: Any) -> None:
        self.meta = getattr(obj, "meta", None)

    def _info(self, key: str) -> Any:
        return None if self.meta is None else self.meta.get(key)

    @property
    def units(self) -> dict | None:
        """{column: unit}."""
        return self._info("units")

    @property
    def archive(self) -> str | None:
        """The path of the SSP archive the run came from."""
        return self._info("ssp")

    @property
    def parameter_set(self) -> str | None:
        """The parameter set the run applied."""
        return self._info("parameter_set")

    @property
    def start_values(self) -> dict | None:
        """The start values as the user gave them."""
        return self._info("start_values")

    @property
    def step_size(self) -> float | None:
        """The communication step [s]."""
        return self._info("step_size")

    @property
    def link_half_lengths(self) -> np.ndarray | None:
        """The plant's link half lengths l_i [m] (from the set and the start values)."""
        lengths = self._info("link_half_lengths")
        return None if lengths is None else np.asarray(lengths, float)

    def __getitem__(self, key: Any) -> Any:
        item = super().__getitem__(key)
        return np.asarray(item) if isinstance(key, str) else item

    @property
    def names(self) -> tuple[str, ...]:
        """The column names, ``time`` first."""
        return self.dtype.names or ()

    def to_csv(self, path: str | os.PathLike) -> Path:
        """Write the rows as CSV and the run's description as ``<stem>.meta.json``."""
        return write_csv(self, path, self.meta)

    def write(self, path: str | os.PathLike) -> Path:
        """Write the rows in the format the extension names (CSV or npz: write_result)."""
        return write_result(self, path, self.meta)

    def plot(self, path: str | os.PathLike, title: str = "", **references: Any) -> Path:
        """The run's figure, by the rules of the package whose system made it (cosim.rules; the
        snake's: the four panels of snake_system.plots.plot_closed_loop, ``references``:
        ``v_ref``, ``xi_ref``, ``reference_path``)."""
        from .rules import plotter_of
        return plotter_of(self).plot(self, path, title=title, **references)

    def viewer(self, compare: SimulationResult | None = None) -> Any:
        """The run's interactive page, shown inline in a Jupyter notebook (``save(path)`` writes
        it; named viewer, not view, which is numpy's own method of an array), by the rules of
        the package whose system made it (the snake's: snake_system.viewer; ``compare``: a
        second run overlaid)."""
        from .rules import plotter_of
        return plotter_of(self).view(self, compare)

    def mean_of(self, name: str, last: float | None = None, since: float | None = None) -> float:
        """Mean of a column over the last ``last`` seconds, or from ``since`` (default: all)."""
        from . import metrics
        return metrics.mean_over(self["time"], self[name], last=last, since=since)

    def final(self, name: str) -> float:
        """A column's last value."""
        return float(self[name][-1])

    def cost_of_transport(self, since: float | None = None) -> float:
        """Positive motor work per weight and distance (:func:`cosim.metrics.cost_of_transport`)
        from ``since``, with the snake's mass from the run's parameters."""
        from . import metrics
        if self.meta is None or "mass" not in self.meta:
            raise ValueError("the result does not carry the snake's mass")
        return metrics.cost_of_transport(self["time"], self["plant.power"], self["plant.w_x"],
                                         self["plant.w_y"], mass=self.meta["mass"], t_from=since)[0]


def write_csv(result: np.ndarray, path: str | os.PathLike, meta: dict | None = None,
              durable: bool = True) -> Path:
    """Write a result as CSV (header: column names) and ``<stem>.meta.json`` (units, settings),
    each atomically: a reader never sees a half-written file (``durable``: fsync'd first, as
    fmu_framework.atomic.write_text says). Every value reads back as the same double: the
    ``time`` column as the shortest decimal that does (``0.03``, Python's repr), the others
    with 17 significant digits."""
    path = Path(path)
    names = result.dtype.names or ()

    def write_rows(f):
        f.write(",".join(names) + "\n")
        line = ",".join("%r" if name == "time" else "%.17g" for name in names) + "\n"
        rows = result.view((np.float64, len(names))).reshape(len(result), -1).tolist()
        f.writelines(line % tuple(row) for row in rows)
    write_text(path, write_rows, durable=durable)
    _write_meta(path, meta)
    return path


def _write_meta(path: Path, meta: dict | None) -> None:   # always fsync'd: written once a run
    """The ``.meta.json`` beside a result (none for a stream: cosim.outputs.meta_path)."""
    from .outputs import meta_path
    where = None if meta is None else meta_path(path)
    if where is not None:
        write_text(where, lambda f: json.dump(meta, f, indent=1))


def write_npz(result: np.ndarray, path: str | os.PathLike, meta: dict | None = None,
              durable: bool = True) -> Path:
    """Write a result as NumPy's ``.npz`` (one structured array ``result``, the doubles as they
    are: no text formatting or parsing, about 10x faster than CSV both ways) and
    ``<stem>.meta.json``, each atomically. :func:`read_result` reads it back."""
    path = Path(path)
    write_text(path, lambda f: _write_npz_rows(f, np.asarray(result)), binary=True, durable=durable)
    _write_meta(path, meta)
    return path


def _write_npz_rows(f, rows: np.ndarray) -> None:
    """What ``np.savez(f, result=rows)`` writes (a stored zip of one ``result.npy``), from the
    rows' memory as it is (savez copies them through tobytes first) with the .npy header made
    once per dtype and shape (savez builds the dtype's description, a field at a time, at
    every call): a sweep writes one a variant."""
    rows = np.ascontiguousarray(rows)
    with zipfile.ZipFile(f, "w", zipfile.ZIP_STORED, allowZip64=True) as z:
        with z.open("result.npy", "w", force_zip64=True) as member:
            member.write(_npy_header(rows.dtype, rows.shape))
            member.write(rows.reshape(-1).view(np.uint8).data if rows.size else b"")


@functools.lru_cache(maxsize=64)
def _npy_header(dtype: np.dtype, shape: tuple) -> bytes:
    """The .npy header np.save writes for an array of ``dtype`` and ``shape`` (format 1.0,
    2.0 where the header is too long for 1.0, as np.save chooses)."""
    header = {"descr": np.lib.format.dtype_to_descr(dtype), "fortran_order": False, "shape": shape}
    out = io.BytesIO()
    try:
        np.lib.format.write_array_header_1_0(out, header)
    except ValueError:
        out = io.BytesIO()
        np.lib.format.write_array_header_2_0(out, header)
    return out.getvalue()


#: the result formats by file suffix: CSV (the default everywhere) and npz
RESULT_WRITERS = {".csv": write_csv, ".npz": write_npz}


def write_result(result: np.ndarray, path: str | os.PathLike, meta: dict | None = None,
                 durable: bool = True) -> Path:
    """Write a result in the format its suffix names (:data:`RESULT_WRITERS`; ``durable``: as
    fmu_framework.atomic.write_text)."""
    from .outputs import check_output_path
    check_output_path(path, "result", tuple(RESULT_WRITERS))
    suffix = Path(path).suffix.lower()
    return RESULT_WRITERS.get(suffix, write_csv)(result, path, meta, durable)   # a stream: CSV


def read_result(path: str | os.PathLike) -> SimulationResult:
    """A result written by :func:`write_csv` or :func:`write_npz`, with its ``.meta.json``."""
    path = Path(path)
    if path.suffix != ".npz":
        return read_csv(path)
    with np.load(path) as z:
        data = z["result"]
    meta_path = path.with_suffix(".meta.json")
    return described(data, json.loads(meta_path.read_text()) if meta_path.exists() else None)


def read_csv(path: str | os.PathLike) -> SimulationResult:
    """Read a CSV written by :func:`write_csv` back, with its ``.meta.json`` where there is one."""
    path = Path(path)
    with open(path) as f:
        names = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    meta_path = path.with_suffix(".meta.json")
    meta = json.loads(meta_path.read_text()) if meta_path.exists() else None
    return described(structured(data, names[1:]), meta)


def described(rows: np.ndarray, meta: dict | None) -> SimulationResult:
    """``rows`` as a :class:`SimulationResult` described by a run's metadata (``meta``, as
    :func:`cosim.master.simulate` writes it; None: nothing known)."""
    return SimulationResult(rows, meta or None)
