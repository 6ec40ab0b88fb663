"""Build spec of SnakePlant.fmu (see fmu_framework.build)."""
from pathlib import Path

from fmu_framework.build import FmuSpec
from fmu_framework.options import kernel_build
from plant_fmu.snake_plant import variables
from plant_fmu.snake_plant.kernel import compile_kernel
from plant_fmu.snake_plant.model import check_link_count

HERE = Path(__file__).resolve().parent
#: the plant's compiled step (kernel.c), with the build option ``kernel``
build_kernel = kernel_build(compile_kernel, "SnakePlant.fmu runs the numpy model")

SPEC = FmuSpec(identifier="SnakePlant", script=HERE / "SnakePlant.py",
               package=HERE / "snake_plant", table=variables.TABLE,
               sizes=lambda n_links, patches=variables.PATCHES, pegs=variables.PEGS, **_:
               variables.sizes(n_links, patches, pegs),
               check_links=check_link_count, native=build_kernel)
