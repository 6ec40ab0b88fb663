"""Build spec of SnakePlant.fmu (see fmu_framework.build), and the one generator of the plant's
C header ``kernel_layout.h``: every fact kernel.c and fmu_model.c share with the Python model
(layouts, codes, flags, tables, limits) is declared once in the model package and written
into C here."""
from pathlib import Path

from fmu_framework import cgen
from fmu_framework.build import FmuSpec, compile_library, python_extension
from fmu_framework.options import kernel_build
from fmu_framework.table import KERNEL_CODES
from plant_fmu.snake_plant import field, ground, kernel, messages, model, stability, stiction, variables
from plant_fmu.snake_plant.model import check_link_count

HERE = Path(__file__).resolve().parent


def gauss_tables() -> str:
    """The Gauss-Legendre rules of ground.py for 1 .. MAX_COULOMB_POINTS points (row q - 1: the
    nodes, then the half weights, zero-padded): kernel.c sums with the very numbers the numpy
    law does."""
    q_max = ground.MAX_COULOMB_POINTS
    rows = [[list(ground.gauss_legendre(q)[which]) + [0.0] * (q_max - q) for q in range(1, q_max + 1)]
            for which in (0, 1)]
    return cgen.table("GAUSS_NODES", rows[0]) + cgen.table("GAUSS_HALF_WEIGHTS", rows[1])


def friction_laws() -> str:
    """ground.FRICTION_LAW_TABLE as FRICTION_LAWS_TABLE {name, flags, uses (the coefficients it
    reads, bits of COEF_*), and a field per part of
    ground.LAW_PARTS} by code, and its size: C reads a law's parts and packed flags from the
    table, never from its code."""
    rows = [(law.name, law.flags, law.uses, *(getattr(law, part) for part in ground.LAW_PARTS))
            for law in ground.FRICTION_LAW_TABLE]
    return (cgen.defines({"FRICTION_LAW_COUNT": len(rows)})
            + f"typedef struct {{ const char *name; int flags, uses, {', '.join(ground.LAW_PARTS)}; }} friction_law;\n"
            + cgen.table("FRICTION_LAWS_TABLE", rows))


def layouts() -> str:
    """The packed scalars (P_*), the output order (OUT_*, and OUTPUT_VRS: their value
    references, for fmu_model.c), the ground coefficients per link and per patch (COEF_*,
    N_COEFFICIENTS, BASE_VRS; a patch's row: PATCH_BOUNDS bounds, then the coefficients,
    PATCH_ROW, PATCH_ROW_VRS) and the flags."""
    bounds = ("x_min", "x_max", "y_min", "y_max")
    patch = (*bounds, *ground.PATCH_COEFFICIENTS)
    vr = lambda name: cgen.Expression(f"VR_{name.upper()}")
    return (cgen.enum(kernel.PACKED_SCALARS, "P_", "HEADER")
            + cgen.enum(kernel.OUTPUT_ORDER, "OUT_", "OUTPUT_COUNT")
            + cgen.table("OUTPUT_VRS", [vr(name) for name in kernel.OUTPUT_ORDER])
            + cgen.enum(ground.PATCH_COEFFICIENTS, "COEF_", "N_COEFFICIENTS")
            + cgen.table("BASE_VRS", [vr(name) for name in ground.PATCH_COEFFICIENTS])
            + cgen.defines({"PATCH_BOUNDS": len(bounds), "PATCH_ROW": len(patch)})
            + cgen.table("PATCH_ROW_VRS", [vr(f"patch_{name}") for name in patch])
            + cgen.defines({flag.name: int(flag) for flag in kernel.GroundFlags}, "FLAG_"))


def _bits(names) -> int:
    """The COEF_* bits of the coefficients ``names``."""
    return sum(1 << ground.COEF[name] for name in names)


def limits() -> str:
    """The limits and codes: the adaptive step budget, the lattice bound, the most Coulomb
    points, the kernel code the FMU reports, the Poisson-disc field's attempts and cell bound,
    and the Dormand-Prince tableau."""
    return (cgen.defines({"MAX_ADAPTIVE_STEPS": model.MAX_ADAPTIVE_STEPS, "MAX_LATTICE_PEGS": ground.MAX_LATTICE_PEGS,
                          "MAX_COULOMB_POINTS": ground.MAX_COULOMB_POINTS, "KERNEL_C": KERNEL_CODES["c"],
                          "FIELD_ATTEMPTS": field.ATTEMPTS, "MAX_FIELD_CELLS": field.MAX_FIELD_CELLS})
            + cgen.defines({"RK4_REAL_BOUND": stability.RK4_REAL_BOUND, "RK4_IMAG_BOUND": stability.RK4_IMAG_BOUND,
                            "VISCOUS_COEFFICIENTS": _bits(stability.VISCOUS),
                            "KINETIC_COEFFICIENTS": _bits(stability.KINETIC)})
            + cgen.table("COEFFICIENT_NAMES", list(ground.PATCH_COEFFICIENTS))
            + cgen.table("DP_A_TABLE", [list(row) + [0.0] * (6 - len(row)) for row in model.DP_A])
            + cgen.table("DP_E_TABLE", list(model.DP_E)))


def kernel_headers(sizes: dict | None = None) -> dict[str, str]:
    """{"kernel_layout.h": text}: the header kernel.c and fmu_model.c include."""
    text = cgen.header("plant_fmu/snake_plant (kernel.py, ground.py, model.py, stiction.py, messages.py)",
                       layouts(), limits(), friction_laws(), gauss_tables(), stiction.c_constants(),
                       cgen.messages(messages.MESSAGES))
    return {"kernel_layout.h": text}


def compile_kernel(dest_folder, cc: str | None = None) -> Path:
    """kernel.c compiled into ``dest_folder``/LIBRARY (fmu_framework.build.compile_library)."""
    return Path(compile_library(kernel.SOURCE, Path(dest_folder) / kernel.LIBRARY, cc, headers=kernel_headers()))


#: the plant's compiled step (kernel.c), with the build option ``kernel``
build_kernel = kernel_build(compile_kernel, "SnakePlant.fmu runs the numpy model")

SPEC = FmuSpec(identifier="SnakePlant", script=HERE / "SnakePlant.py",
               package=HERE / "snake_plant", table=variables.TABLE,
               sizes=lambda n_links, patches=variables.PATCHES, pegs=variables.PEGS, **_:
               variables.sizes(n_links, patches, pegs),
               check_links=check_link_count, native=build_kernel,
               c_sources=(kernel.SOURCE, HERE / "snake_plant" / "field.c", HERE / "snake_plant" / "fmu_model.c"),
               native_refusal=python_extension, inert=variables.INERT, model_exchange=variables.MODEL_EXCHANGE,
               c_headers=kernel_headers)
