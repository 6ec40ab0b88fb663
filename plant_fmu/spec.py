"""Build spec of SnakePlant.fmu (see fmu_framework.build)."""
from pathlib import Path

from fmu_framework.build import FmuSpec, compile_library, python_extension
from fmu_framework.options import kernel_build
from plant_fmu.snake_plant import kernel, variables
from plant_fmu.snake_plant.model import check_link_count

HERE = Path(__file__).resolve().parent


def compile_kernel(dest_folder, cc: str | None = None) -> Path:
    """kernel.c compiled into ``dest_folder``/LIBRARY (fmu_framework.build.compile_library)."""
    return Path(compile_library(kernel.SOURCE, Path(dest_folder) / kernel.LIBRARY, cc,
                                headers={"kernel_layout.h": kernel.layout_header()}))


#: the plant's compiled step (kernel.c), with the build option ``kernel``
build_kernel = kernel_build(compile_kernel, "SnakePlant.fmu runs the numpy model")

SPEC = FmuSpec(identifier="SnakePlant", script=HERE / "SnakePlant.py",
               package=HERE / "snake_plant", table=variables.TABLE,
               sizes=lambda n_links, patches=variables.PATCHES, pegs=variables.PEGS, **_:
               variables.sizes(n_links, patches, pegs),
               check_links=check_link_count, native=build_kernel,
               c_sources=(kernel.SOURCE, HERE / "snake_plant" / "fmu_model.c"),
               native_refusal=python_extension,
               c_headers=lambda sizes: {"kernel_layout.h": kernel.layout_header()})
