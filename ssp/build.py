"""Build everything: the FMUs, and per system its container FMU and SSP package."""
from __future__ import annotations

import argparse
import os
import shutil
import warnings
from pathlib import Path

from fmu_framework.build import build_fmu
from fmu_framework.compiler import NativeBuildError
from fmu_framework.native_build import HOST_AND_CACHED, build_native_fmu
from fmu_framework.numbers import whole_number_option
from fmu_framework.table import KERNEL_CHOICES
from fmu_framework.wrapper import WRAPPER_CHOICES
from guidance_fmu.snake_guidance.variables import WAYPOINTS
from plant_fmu.snake_plant.variables import PATCHES, PEGS

from . import wiring
from .container import build_container_fmu
from .package import build_system_ssp

DEFAULT_LINKS = 6


FLAVOURS = ("auto", "native", "pythonfmu")
PYTHONFMU_FOLDER = "pythonfmu"     # out_dir/<this>/: the pythonfmu flavour and its archives
FMI3_FOLDER = "fmi3"               # out_dir/<this>/: the native FMUs as FMI 3.0 and their archives


def build_all(out_dir: str | os.PathLike = "build", n_links: int = DEFAULT_LINKS, patches: int = PATCHES,
              pegs: int = PEGS, waypoints: int = WAYPOINTS, kernel: str = "auto",
              wrapper: str = "auto", flavour: str = "auto", fmi3: bool = True,
              dist: bool = True, cross: bool = True) -> dict[str, Path]:
    """Build both flavours of the three FMUs, and for each system (ssp.wiring.SYSTEMS) its
    container FMU and its SSP package (SSP + container at its root).

    * ``out_dir``: system.ssp and path_following.ssp, their containers and the FMUs they carry:
      the native FMUs (C, no Python: fmu_framework.native_build) with ``flavour`` "auto" (where
      the system C compiler works, else the pythonfmu flavour, with a warning) or "native";
      the pythonfmu ones with "pythonfmu" or ``kernel="numpy"`` (the numpy models are Python);
    * ``out_dir``/pythonfmu: the pythonfmu flavour (the Python reference) and its own two
      archives;
    * ``out_dir``/fmi3: with ``fmi3`` and a native build, the native FMUs as FMI 3.0 FMUs and
      the two archives of them (no container: fmpy's cannot nest FMI 3.0).

    Without ``cross``, the native FMUs get this machine's binaries and those of the other
    platforms that the compile cache holds already: nothing is cross-compiled. Without ``dist``
    only ``out_dir`` itself is built: no pythonfmu folder (but where no C compiler works) and no
    fmi3 folder. ``make run`` builds neither (what the run needs), ``make build`` both.

    ``patches``, ``pegs``, ``waypoints``: build-time slots of the plant and the guidance;
    ``kernel``: the pythonfmu flavour's plant and controller steps, "auto" (compiled C where a
    compiler works, else numpy), "c" or "numpy"; ``wrapper``: its FMI binary, "auto" (pythonfmu's
    wrapper with the project's fixes, compiled where a C++ compiler works), "patched" or
    "pythonfmu" (fmu_framework.wrapper). Returns {"plant", "controller", "guidance",
    "container", "ssp", "path_following_container", "path_following_ssp"} -> path of what
    ``out_dir`` holds, the same keys prefixed "pythonfmu_" for the pythonfmu folder, and
    "flavour" -> the flavour ``out_dir`` carries ("native" or "pythonfmu")."""
    if flavour not in FLAVOURS:
        raise ValueError(f"flavour={flavour!r} is invalid: choose one of {', '.join(FLAVOURS)}")
    if flavour == "native" and kernel == "numpy":
        raise ValueError("flavour='native' with kernel='numpy' is invalid: the numpy models run "
                         "in the pythonfmu flavour only")
    out = Path(out_dir)
    specs = {comp: spec for system in wiring.SYSTEMS.values() for comp, spec in system.components.items()}
    sizes = {"patches": patches, "pegs": pegs, "waypoints": waypoints}
    native = None
    if flavour == "native" or (flavour == "auto" and kernel != "numpy"):
        native = _native_fmus(specs, out, n_links, sizes, required=flavour == "native",
                              platforms=None if cross else HOST_AND_CACHED)
    built: dict = {}
    python = None
    if dist or native is None:
        python = {comp: build_fmu(spec, out / PYTHONFMU_FOLDER / f"{spec.identifier}.fmu", n_links,
                                  wiring.DEFAULT_EXPERIMENT, kernel=kernel, wrapper=wrapper, **sizes)
                  for comp, spec in specs.items()}
        built.update({f"{PYTHONFMU_FOLDER}_{k}": v for k, v in _systems(python, out / PYTHONFMU_FOLDER).items()})
    carried = native if native is not None else python
    assert carried is not None
    built.update(_systems(carried, out, copy=native is None))
    built["flavour"] = "pythonfmu" if native is None else "native"
    if fmi3 and dist and native is not None:
        fmi3_fmus = _native_fmus(specs, out / FMI3_FOLDER, n_links, sizes, required=True, fmi_version=3,
                                 platforms=None if cross else HOST_AND_CACHED)
        built.update({f"{FMI3_FOLDER}_{k}": v for k, v in
                      _systems(fmi3_fmus or {}, out / FMI3_FOLDER, container=False).items()})
    return built


def _native_fmus(specs: dict, out: Path, n_links: int, sizes: dict, required: bool,
                 fmi_version: int = 2, platforms: str | None = None) -> dict | None:
    """{component: native FMU} built into ``out``, or None (warned) where no C compiler works
    and ``required`` is false."""
    try:
        return {comp: build_native_fmu(spec, out / f"{spec.identifier}.fmu", n_links,
                                       wiring.DEFAULT_EXPERIMENT, platforms=platforms,
                                       fmi_version=fmi_version, **sizes)
                for comp, spec in specs.items()}
    except NativeBuildError as exc:
        if required:
            raise
        warnings.warn(f"{exc}; the archives carry the pythonfmu flavour", stacklevel=3)
        return None


def _systems(fmus: dict, out: Path, copy: bool = False, container: bool = True) -> dict:
    """Each system's container FMU (unless not ``container``: fmpy's cannot nest FMI 3.0 FMUs)
    and SSP package in ``out`` from ``fmus`` (copied into ``out`` first with ``copy``);
    {component: FMU, "container", "ssp", "<system>_container", ...}."""
    if copy:
        fmus = {comp: Path(shutil.copy2(path, out / path.name)) for comp, path in fmus.items()}
    built = dict(fmus)
    for stem, system in wiring.SYSTEMS.items():
        prefix = "" if stem == "system" else f"{stem}_"
        inner = build_container_fmu(fmus, out / f"{system.name}.fmu", system) if container else None
        if inner is not None:
            built[f"{prefix}container"] = inner
        built[f"{prefix}ssp"] = build_system_ssp(fmus, out / f"{stem}.ssp", system, container_fmu=inner)
    return built


def ensure_built(ssp: str | os.PathLike, option: str = "--ssp") -> Path:
    """``ssp``; where it does not exist and its name is an archive the build makes
    (``system.ssp``, ``path_following.ssp``: wiring.SYSTEMS), that archive alone is built there
    first (its FMUs, the container FMU inside it: nothing else lands beside it). Any other
    missing path is refused, naming it (``option``: how the user gave it)."""
    ssp = Path(ssp)
    if ssp.exists():
        return ssp
    names = {f"{stem}.ssp": system for stem, system in wiring.SYSTEMS.items()}
    if ssp.name not in names:
        raise ValueError(f"{option} {str(ssp)!r} does not exist, and the build makes no archive of that "
                         f"name ({', '.join(names)}): give an existing archive or one of those names")
    build_archive(ssp, names[ssp.name])
    return ssp


def build_archive(dest: Path, system: wiring.System, n_links: int = DEFAULT_LINKS) -> Path:
    """One system's SSP archive at ``dest``, its FMUs (native where a C compiler works, else
    pythonfmu) and container built in a temporary folder that is removed."""
    import tempfile
    specs = system.components
    sizes = {"patches": PATCHES, "pegs": PEGS, "waypoints": WAYPOINTS}
    dest.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=".build_", dir=dest.parent) as tmp:
        work = Path(tmp)
        fmus = _native_fmus(specs, work, n_links, sizes, required=False, platforms=HOST_AND_CACHED)
        if fmus is None:
            fmus = {comp: build_fmu(spec, work / f"{spec.identifier}.fmu", n_links,
                                    wiring.DEFAULT_EXPERIMENT, **sizes) for comp, spec in specs.items()}
        inner = build_container_fmu(fmus, work / f"{system.name}.fmu", system)
        return build_system_ssp(fmus, dest, system, container_fmu=inner)


def add_package_argument(parser: argparse.ArgumentParser, default: str = "build/system.ssp") -> None:
    """The ``--ssp`` option of the studies that run a package (built if missing)."""
    parser.add_argument("--ssp", default=default,
                        help=f"SSP package (default {default}); where it is missing and named as "
                             "the build names its archives (system.ssp, path_following.ssp), that "
                             f"archive alone is built there (n = {DEFAULT_LINKS}); another missing "
                             "path is refused")


def create_command_parser(parser: argparse.ArgumentParser) -> None:
    """``build``: the three FMUs, the two systems' container FMUs and SSP archives."""
    parser.add_argument("--n-links", type=whole_number_option, default=DEFAULT_LINKS,
                        help=f"number of links n, 2..64 (default {DEFAULT_LINKS})")
    parser.add_argument("--patches", type=whole_number_option, default=PATCHES,
                        help=f"ground-patch slots of the plant (default {PATCHES})")
    parser.add_argument("--pegs", type=whole_number_option, default=PEGS,
                        help=f"single-peg slots of the plant, besides its lattice (default {PEGS})")
    parser.add_argument("--waypoints", type=whole_number_option, default=WAYPOINTS,
                        help=f"waypoint slots of the guidance (default {WAYPOINTS})")
    parser.add_argument("--kernel", choices=KERNEL_CHOICES, default="auto",
                        help="the pythonfmu flavour's plant and controller steps: auto = compiled "
                             "C where the system C compiler works, else the numpy models; c = C "
                             "or fail; numpy (the archives then carry the pythonfmu flavour; "
                             "default auto)")
    parser.add_argument("--wrapper", choices=WRAPPER_CHOICES, default="auto",
                        help="the pythonfmu flavour's FMI binary: auto = pythonfmu's wrapper with this project's "
                             "fixes, compiled by the system C++ compiler where it works, else "
                             "pythonfmu's own; patched = that or fail; pythonfmu (default auto)")
    parser.add_argument("--flavour", choices=FLAVOURS, default="auto",
                        help="the FMUs the archives carry: auto = native C FMUs where the system C "
                             "compiler works, else pythonfmu; native = that or fail; pythonfmu "
                             "(default auto; the pythonfmu flavour is built into OUT_DIR/pythonfmu "
                             "either way)")
    parser.add_argument("--no-fmi3", dest="fmi3", action="store_false",
                        help="skip the FMI 3.0 FMUs and archives (OUT_DIR/fmi3)")
    parser.add_argument("--no-cross", dest="cross", action="store_false",
                        help="compile the native FMUs for this machine only (other platforms' binaries "
                             "only where the compile cache holds them already)")
    parser.add_argument("--out-dir", default="build", help="output folder (default build)")
    parser.set_defaults(execute=lambda args: [print(p) for p in build_all(
        args.out_dir, args.n_links, args.patches, args.pegs, args.waypoints, args.kernel,
        args.wrapper, args.flavour, args.fmi3, cross=args.cross).values() if isinstance(p, Path)])
