"""Build everything: the FMUs, and per system its container FMU and SSP package."""
from __future__ import annotations

import argparse
import os
from pathlib import Path

from fmu_framework.build import build_fmu
from fmu_framework.runtime import KERNEL_CHOICES
from fmu_framework.wrapper import WRAPPER_CHOICES
from guidance_fmu.snake_guidance.variables import WAYPOINTS
from plant_fmu.snake_plant.variables import PATCHES, PEGS

from . import wiring
from .container import build_container_fmu
from .package import build_system_ssp

DEFAULT_LINKS = 6


def build_all(out_dir: str | os.PathLike = "build", n_links: int = DEFAULT_LINKS, patches: int = PATCHES,
              pegs: int = PEGS, waypoints: int = WAYPOINTS, kernel: str = "auto",
              wrapper: str = "auto") -> dict[str, Path]:
    """Build the FMUs, and for each system (ssp.wiring.SYSTEMS) its container FMU and its SSP
    package (SSP + container at its root): system.ssp and path_following.ssp. ``patches``,
    ``pegs``, ``waypoints``: build-time slots of the plant and the guidance; ``kernel``: the
    plant's and the controller's steps, "auto" (compiled C where a compiler works, else numpy),
    "c" or "numpy";
    ``wrapper``: the FMUs' FMI binary, "auto" (pythonfmu's wrapper with the project's fixes,
    compiled where a C++ compiler works), "patched" or "pythonfmu" (fmu_framework.wrapper). Returns
    {"plant", "controller", "guidance", "container", "ssp", "path_following_container",
    "path_following_ssp"} -> path."""
    out = Path(out_dir)
    specs = {comp: spec for system in wiring.SYSTEMS.values() for comp, spec in system.components.items()}
    fmus = {comp: build_fmu(spec, out / f"{spec.identifier}.fmu", n_links,
                            wiring.DEFAULT_EXPERIMENT, patches=patches, pegs=pegs,
                            waypoints=waypoints, kernel=kernel, wrapper=wrapper)
            for comp, spec in specs.items()}
    built = dict(fmus)
    for stem, system in wiring.SYSTEMS.items():
        prefix = "" if stem == "system" else f"{stem}_"
        container = build_container_fmu(fmus, out / f"{system.name}.fmu", system)
        built[f"{prefix}container"] = container
        built[f"{prefix}ssp"] = build_system_ssp(fmus, out / f"{stem}.ssp", system,
                                                 container_fmu=container)
    return built


def ensure_built(ssp: str | os.PathLike) -> Path:
    """``ssp``; if it does not exist, build the default system into its folder first."""
    ssp = Path(ssp)
    if not ssp.exists():
        build_all(ssp.parent)
    return ssp


def add_package_argument(parser: argparse.ArgumentParser, default: str = "build/system.ssp") -> None:
    """The ``--ssp`` option of the studies that run a package (built if missing)."""
    parser.add_argument("--ssp", default=default,
                        help=f"SSP package; built (n = {DEFAULT_LINKS}) if missing (default {default})")


def create_command_parser(parser: argparse.ArgumentParser) -> None:
    """``build``: the three FMUs, the two systems' container FMUs and SSP archives."""
    parser.add_argument("--n-links", type=int, default=DEFAULT_LINKS,
                        help=f"number of links n, 2..64 (default {DEFAULT_LINKS})")
    parser.add_argument("--patches", type=int, default=PATCHES,
                        help=f"ground-patch slots of the plant (default {PATCHES})")
    parser.add_argument("--pegs", type=int, default=PEGS,
                        help=f"single-peg slots of the plant, besides its lattice (default {PEGS})")
    parser.add_argument("--waypoints", type=int, default=WAYPOINTS,
                        help=f"waypoint slots of the guidance (default {WAYPOINTS})")
    parser.add_argument("--kernel", choices=KERNEL_CHOICES, default="auto",
                        help="the plant's and the controller's steps: auto = compiled C where "
                             "the system C compiler works, else the numpy models; c = C or "
                             "fail; numpy (default auto)")
    parser.add_argument("--wrapper", choices=WRAPPER_CHOICES, default="auto",
                        help="the FMUs' FMI binary: auto = pythonfmu's wrapper with this project's "
                             "fixes, compiled by the system C++ compiler where it works, else "
                             "pythonfmu's own; patched = that or fail; pythonfmu (default auto)")
    parser.add_argument("--out-dir", default="build", help="output folder (default build)")
    parser.set_defaults(execute=lambda args: [print(p) for p in build_all(
        args.out_dir, args.n_links, args.patches, args.pegs, args.waypoints, args.kernel,
        args.wrapper).values()])
