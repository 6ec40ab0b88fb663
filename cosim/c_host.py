"""A C host for the native FMUs: ``c_host/fmi_host.c``, a minimal FMI 2.0 or FMI 3.0 master
with no Python in its process, run on an SSP archive as the project master runs it - here, and
cross-compiled (ziglang) for the platforms whose binaries the FMUs ship, under an emulator:
Wine for the Windows DLLs, qemu-user for the aarch64-linux ones (:data:`PLATFORMS`).

:func:`plan_lines` turns an archive and a parameter set into the host's plan (the FMUs'
binaries for the platform, the set's values, the connections in the master's Gauss-Seidel
exchange order, the watched outputs); :func:`run_c_host` compiles the host once per content
(the compile cache), runs it and returns its CSV as columns with the stepping time it
measured. It is the ``c-host`` runner (snake_system.runners), the host of the sanitizer build
(scripts/sanitize_native.py), the benchmark's "C master" route and the platform test's host.
"""
from __future__ import annotations

import functools
import os
import shutil
import subprocess
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy import read_model_description

from .compiled import compile_helper
from .instance import FMI2_TYPE_NAMES
from .plan import exchange_order
from .system import SystemInfo, as_system

SOURCE = Path(__file__).with_name("c_host") / "fmi_host.c"
TYPE_CODES = {"Real": "R", "Integer": "I", "Boolean": "B", "Enumeration": "I"}
#: the Debian programs the emulated platforms need, and their packages
WINE = ("/usr/lib/wine/wine64", "wine64")
QEMU_AARCH64 = ("qemu-aarch64", "qemu-user")
AARCH64_SYSROOT = ("/usr/aarch64-linux-gnu", "libc6-arm64-cross")


@dataclass(frozen=True)
class HostPlatform:
    """A platform the host runs FMU binaries of: the FMI version, the binaries' folder and
    suffix, the ziglang target (None: this machine's compiler) and the emulator (None, "wine",
    "qemu-aarch64")."""
    fmi_version: int
    folder: str
    suffix: str
    target: str | None
    emulator: str | None = None

    def file(self, path: Path) -> str:
        """A file as the host names it: a Windows program sees / as drive Z:."""
        return "Z:" + str(path).replace("/", "\\") if self.emulator == "wine" else str(path)


def _platforms() -> dict[str, HostPlatform]:
    """Every platform of the native FMUs (fmu_framework.native_build) that runs on this kind of
    machine: this one's, the Windows ones under Wine, aarch64-linux under qemu-user (Mach-O
    binaries cannot run on Linux: the darwin binaries stay checked only)."""
    from fmu_framework.native_build import VERSIONS
    emulators = {"win64": "wine", "x86_64-windows": "wine", "aarch64-linux": "qemu-aarch64"}
    out = {}
    for number, version in VERSIONS.items():
        for name, p in version.platforms.items():
            if p.target is None or name in emulators:
                out[f"fmi{number}:{name}"] = HostPlatform(number, p.folder, p.suffix, p.target, emulators.get(name))
    return out


#: "fmi2:linux64", "fmi2:win64", "fmi3:x86_64-linux", "fmi3:x86_64-windows", "fmi3:aarch64-linux"
PLATFORMS = _platforms()
NATIVE = PLATFORMS["fmi2:linux64"]


@dataclass
class _Described:
    """What exchange_order reads of an instance: its model description and variables."""
    md: object
    variables: dict


def compile_host(cflags: tuple[str, ...] = (), platform: HostPlatform = NATIVE) -> Path:
    """fmi_host.c compiled for ``platform`` (an executable, in the compile cache): with the
    system C compiler here, with ziglang for another platform; the FMI headers of the installed
    fmpy; ``cflags`` e.g. sanitizer flags."""
    flags = (f"-DFMI_VERSION={platform.fmi_version}", *cflags)
    if platform.target is None:
        return compile_helper(SOURCE, f"fmi{platform.fmi_version}_host", "program", flags, ["-ldl"])
    from fmu_framework.compiler import compile_c, source_files
    from fmu_framework.native_build import FMI3, fmi_headers
    exe = ".exe" if platform.emulator == "wine" else ""
    return compile_c(source_files(SOURCE), [SOURCE.name], f"fmi{platform.fmi_version}_host{exe}", "program",
                     target=platform.target, flags=flags, libraries=[] if exe else ["-ldl"],
                     include_dirs=[fmi_headers(FMI3)], what=f"{SOURCE.name} for {platform.target}")


@functools.lru_cache(maxsize=8)
def default_host(platform: HostPlatform = NATIVE) -> Path:
    """The host for ``platform``, compiled once per content (fmu_framework.compiler)."""
    return compile_host(platform=platform)


def emulator_missing(platform: HostPlatform) -> str | None:
    """What this machine lacks to run ``platform``'s binaries (the program or sysroot and its
    Debian package), or None."""
    needs = {"wine": [WINE], "qemu-aarch64": [QEMU_AARCH64, AARCH64_SYSROOT]}.get(platform.emulator or "", [])
    for program, package in needs:
        if not (shutil.which(program) or Path(program).exists()):
            return f"{program} is not installed (Debian package {package}; `make test` installs it where apt-get works)"
    return None


def wine_prefix(wine: str, env: dict) -> Path:
    """Wine's prefix in the cache folder, made once: under a file lock (two hosts started at
    once must not both make it: a half-made prefix fails with "could not load kernel32.dll"),
    by ``wineboot -i``, and marked complete only once that has returned 0; a prefix without
    the mark is made anew."""
    import fcntl
    prefix = Path(env["WINEPREFIX"])
    done = prefix.with_name(prefix.name + ".complete")
    prefix.parent.mkdir(parents=True, exist_ok=True)
    with open(prefix.with_name(prefix.name + ".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not done.exists():
            shutil.rmtree(prefix, ignore_errors=True)
            made = subprocess.run([wine, "wineboot", "-i"], env={**os.environ, **env}, capture_output=True,
                                  text=True, timeout=600)
            server = Path(wine).with_name("wineserver")
            if server.exists():             # wait until the prefix is written out
                subprocess.run([str(server), "-w"], env={**os.environ, **env}, capture_output=True, timeout=600)
            if made.returncode != 0:
                raise RuntimeError(f"wineboot -i could not make the Wine prefix {prefix}: {made.stderr[-500:]}")
            done.touch()
    return prefix


def launcher(platform: HostPlatform) -> tuple[list[str], dict]:
    """The command prefix and environment that run ``platform``'s host here: Wine with a
    prefix of its own in the cache folder (made once, :func:`wine_prefix`), qemu-user with
    the aarch64 glibc sysroot."""
    if platform.emulator == "wine":
        from fmu_framework.compiler import cache_root
        wine = WINE[0] if Path(WINE[0]).exists() else shutil.which("wine64") or "wine"
        env = {"WINEPREFIX": str(cache_root() / "wine-prefix"), "WINEDEBUG": "-all",
               "WINEDLLOVERRIDES": "mscoree,mshtml="}
        wine_prefix(wine, env)
        return [wine], env
    if platform.emulator == "qemu-aarch64":
        return [QEMU_AARCH64[0], "-L", AARCH64_SYSROOT[0]], {}
    return [], {}


def _binary(fmu_folder: Path, md, platform: HostPlatform) -> Path:
    version = 3 if md.fmiVersion.startswith("3") else 2
    if version != platform.fmi_version:
        raise RuntimeError(f"{md.modelName} is an FMI {md.fmiVersion} FMU: run it in the FMI "
                           f"{platform.fmi_version}.0 host's counterpart (platform fmi{version}:...)")
    path = fmu_folder / "binaries" / platform.folder / f"{md.coSimulation.modelIdentifier}{platform.suffix}"
    if not path.exists():
        raise RuntimeError(f"{md.modelName} has no {platform.folder} binary: the C host runs native FMUs "
                           "(built with ziglang for the cross-compiled platforms)")
    return path


def plan_lines(system: SystemInfo | str | os.PathLike, parameter_set: str | None, step_size: float,
               stop_time: float, workdir: str | os.PathLike, watch: dict[str, str] | None = None,
               platform: HostPlatform = NATIVE) -> list[str]:
    """The host's plan for ``system`` (FMUs unpacked into ``workdir``) on ``platform``; ``watch``:
    {column: "component.output"} (default: every Real output connector)."""
    system = as_system(system)
    parameter_set = parameter_set or system.default_set
    described, index, lines = {}, {}, []
    with zipfile.ZipFile(system.path) as z:
        for k, (comp, info) in enumerate(system.components.items()):
            folder = Path(workdir) / comp
            with zipfile.ZipFile(z.open(info.source)) as fmu:
                fmu.extractall(folder)
            md = read_model_description(str(folder / "modelDescription.xml"))
            for v in md.modelVariables:     # the plan speaks FMI 2.0's type names, as the master
                v.type = FMI2_TYPE_NAMES.get(v.type, v.type)
            described[comp] = _Described(md, {v.name: v for v in md.modelVariables})
            index[comp] = k
            resources = (folder / "resources").as_uri() if platform.fmi_version == 2 else \
                platform.file(folder / "resources") + ("\\" if platform.emulator == "wine" else "/")
            token = md.guid or md.instantiationToken
            lines.append(f"fmu {platform.file(_binary(folder, md, platform))} {token} {comp} {resources}")
    for comp, info in system.components.items():
        for name, _typ, value in info.parameter_sets.get(parameter_set, []):
            var = described[comp].variables[name]
            lines.append(f"start {index[comp]} {TYPE_CODES[var.type]} {var.valueReference} {value}")
    source = {(ee, ec): (se, sc) for (se, sc, ee, ec) in system.connections}
    vr = lambda comp, name: described[comp].variables[name].valueReference
    for kind, comp, names in exchange_order(system, described):
        if kind == "set":
            lines += [f"connect {index[source[comp, n][0]]} {vr(*source[comp, n])} {index[comp]} "
                      f"{vr(comp, n)}" for n in names]
    if watch is None:
        watch = {f"{c}.{n}": f"{c}.{n}" for c, info in system.components.items()
                 for n, kind in info.connectors
                 if kind == "output" and described[c].variables[n].type == "Real"}
    for column, where in watch.items():
        comp, name = where.split(".", 1)
        lines.append(f"watch {index[comp]} {vr(comp, name)} {column}")
    lines.append(f"run {step_size!r} {int(round(stop_time / step_size))}")
    return lines


def run_c_host(system: SystemInfo | str | os.PathLike, parameter_set: str | None, step_size: float,
               stop_time: float, watch: dict[str, str] | None = None, host: str | os.PathLike | None = None,
               env: dict | None = None, platform: HostPlatform = NATIVE) -> tuple[dict, float]:
    """({column: values} incl. "time", the stepping time the host measured [s]) of one run in
    the C host for ``platform`` (``host``: default :func:`default_host`; another platform's
    under its emulator, :func:`launcher`), in a clean environment (no LD_PRELOAD, no
    PYTHONPATH) unless ``env`` is given."""
    host = Path(host) if host is not None else default_host(platform)
    prefix, emulator_env = launcher(platform)
    with tempfile.TemporaryDirectory(prefix="snake_c_host_run_") as tmp:
        plan = Path(tmp) / "plan.txt"
        plan.write_text("\n".join(plan_lines(system, parameter_set, step_size, stop_time, tmp, watch,
                                             platform)) + "\n")
        if env is None:
            env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONPATH", "PYTHONHOME")}
        proc = subprocess.run([*prefix, str(host), platform.file(plan)], capture_output=True, text=True,
                              env={**env, **emulator_env}, cwd=tmp)
    if proc.returncode != 0:
        raise RuntimeError(f"C host failed ({proc.returncode}): {proc.stderr.strip()[-600:]}")
    lines = proc.stdout.splitlines()
    names = lines[0].split(",")
    data = np.array([[float(x) for x in line.split(",")] for line in lines[1:]])
    said = [line for line in proc.stderr.splitlines() if line.startswith("stepping: ")]
    seconds = float(said[-1].split()[1]) if said else float("nan")
    return {name: data[:, k] for k, name in enumerate(names)}, seconds
