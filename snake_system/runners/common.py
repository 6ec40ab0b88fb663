"""What several runners share: tool processes, temporary folders, reading tools' CSVs, a
set's values and the archive that binds it, a non-Python host's environment."""
from __future__ import annotations

import contextlib
import csv
import os
import signal
import subprocess
import sysconfig
import tempfile
import zipfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np
from fmpy.util import read_csv

#: an archive or FMU as a path
Package = str | os.PathLike
#: the plant outputs every runner returns (with ``time``)
PLANT_OUTPUTS = ("w_x", "w_y", "v", "xi")


class ToolUnavailable(RuntimeError):
    """The tool cannot run on this machine (not installed, or a system library is missing)."""


class ToolCrashed(RuntimeError):
    """An external tool's process was killed by a signal (a crash inside the tool's process)."""


def check_process(proc: subprocess.CompletedProcess, tool: str) -> None:
    """Raise ToolCrashed (killed by a signal) or RuntimeError (non-zero exit) for ``proc``."""
    if proc.returncode < 0:
        try:
            name = signal.Signals(-proc.returncode).name
        except ValueError:
            name = f"signal {-proc.returncode}"
        raise ToolCrashed(f"{tool} was killed by {name}: {proc.stderr.strip()[-500:]}")
    if proc.returncode != 0:
        raise RuntimeError(f"{tool} failed ({proc.returncode}): {proc.stderr.strip()[-500:]}")


@contextlib.contextmanager
def own_temp_folder() -> Iterator[str]:
    """A fresh temporary folder as TMPDIR (for this process, its C++ libraries and the tools it
    starts) while a tool runs, removed afterwards with whatever the tool left there (ecos leaves
    its unpacked FMUs, ~6 MB a run)."""
    import shutil
    folder = tempfile.mkdtemp(prefix="snake_tool_")
    saved_env, saved_default = os.environ.get("TMPDIR"), tempfile.tempdir
    os.environ["TMPDIR"], tempfile.tempdir = folder, folder
    try:
        yield folder
    finally:
        tempfile.tempdir = saved_default
        if saved_env is None:
            os.environ.pop("TMPDIR", None)
        else:
            os.environ["TMPDIR"] = saved_env
        shutil.rmtree(folder, ignore_errors=True)


def _read_columns(path) -> dict:
    """{column name: values} of a tool's CSV. fmpy.util.read_csv reads the CSVs of fmpy and
    libcosim; ecos and OMSimulator separate their cells with ", " (OMSimulator also ends rows
    with a comma), which fmpy's reader takes for array cells (space-separated vectors), so those
    are read with the csv module."""
    with open(path, newline="") as f:
        f.readline()
        sample = f.readline()
    if ", " not in sample:
        traj = read_csv(path)
        return {name.strip(): traj[name] for name in traj.dtype.names}
    with open(path, newline="") as f:
        rows = [[c for c in row if c != ""] for row in csv.reader(f, skipinitialspace=True)]
    header = [h.strip() for h in rows[0]]
    data = np.array([[float(c) for c in row[:len(header)]] for row in rows[1:] if row], dtype=float)
    return {name: data[:, j] for j, name in enumerate(header)}


def _columns_from_csv(path, time_column, name_map):
    """{"time", ours...} from a tool's CSV."""
    named = _read_columns(path)
    out = {"time": named[time_column]}
    out.update({ours: named[theirs] for ours, theirs in name_map.items() if theirs in named})
    return out


def _plant_columns(pattern="{}"):
    return {f"plant.{k}": pattern.format(k) for k in PLANT_OUTPUTS}


def _n_steps(stop, step):
    return int(round(stop / step))


def _set_values(package, parameter_set):
    """[(component, variable, type, value text)] of a parameter set, as the SSD binds it."""
    from cosim.system import as_system
    system = as_system(package)
    return [(comp, name, typ, value) for comp, info in system.components.items()
            for name, typ, value in info.parameter_sets[parameter_set]]


@contextlib.contextmanager
def chosen_set(package: str | os.PathLike, parameter_set: str) -> Iterator[Path]:
    """The archive for a tool that runs what SystemStructure.ssd binds: the package itself for
    its default set, else a temporary copy whose SystemStructure.ssd is the set's variant
    ``<set>.ssd`` (how a user picks a set in libcosim, ecos or OMSimulator: docs/running.md)."""
    from cosim.system import as_system
    if parameter_set == as_system(package).default_set:
        yield Path(package)
        return
    with zipfile.ZipFile(package) as z, tempfile.TemporaryDirectory(prefix="snake_set_") as tmp:
        variant = f"{parameter_set}.ssd"
        if variant not in z.namelist():
            raise ValueError(f"parameter set {parameter_set!r}: {str(package)!r} has no {variant}")
        archive = Path(tmp) / f"{Path(package).stem}_{parameter_set}.ssp"
        with zipfile.ZipFile(archive, "w", zipfile.ZIP_DEFLATED) as out:
            for item in z.infolist():
                if item.filename.endswith(".ssd") and item.filename != "SystemStructure.ssd":
                    continue                        # one system description: the chosen one
                data = z.read(variant if item.filename == "SystemStructure.ssd" else item.filename)
                out.writestr(item, data)
        yield archive


def libpython_path() -> str:
    """The shared libpython of this interpreter (a pythonfmu FMU calls into it)."""
    lib = os.path.join(sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("LDLIBRARY"))
    if not lib.endswith(".so") and ".so." not in lib:
        raise ToolUnavailable(f"this Python has no shared libpython ({lib}); a non-Python host "
                              "cannot run pythonfmu FMUs with it")
    return lib


def needs_python(package: Package) -> bool:
    """Whether an archive (or FMU) carries an FMU that runs Python (pythonfmu: it declares
    ``needsExecutionTool="true"``); the native FMUs do not."""
    with zipfile.ZipFile(package) as z:
        if "SystemStructure.ssd" not in z.namelist():          # an FMU
            return _needs_execution_tool(z.read("modelDescription.xml"))
        for name in (n for n in z.namelist() if n.startswith("resources/") and n.endswith(".fmu")):
            with zipfile.ZipFile(z.open(name)) as fmu:
                if _needs_execution_tool(fmu.read("modelDescription.xml")):
                    return True
    return False


def _needs_execution_tool(model_description: bytes) -> bool:
    import xml.etree.ElementTree as ET
    cs = ET.fromstring(model_description).find("CoSimulation")
    return cs is not None and cs.get("needsExecutionTool") == "true"


def host_env(package: Package) -> dict:
    """Environment for a non-Python host (a C or C++ tool) running ``package``: clean (no
    LD_PRELOAD, no PYTHONPATH) where it carries native FMUs only, else :func:`ecos_cli_env`."""
    if needs_python(package):
        return ecos_cli_env()
    return {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONPATH", "PYTHONHOME")}


def ecos_cli_env() -> dict:
    """Environment for a non-Python host: libpython preloaded, this venv's packages importable."""
    env = dict(os.environ)
    env["LD_PRELOAD"] = libpython_path()
    env["PYTHONPATH"] = os.pathsep.join(
        p for p in [sysconfig.get_paths()["purelib"], env.get("PYTHONPATH", "")] if p)
    return env
