"""Build spec of SnakeController.fmu (see fmu_framework.build): n links, n-1 joints."""
from pathlib import Path

from controller_fmu.snake_controller import kernel, variables
from fmu_framework.build import FmuSpec, compile_library, python_extension
from fmu_framework.options import kernel_build

HERE = Path(__file__).resolve().parent
WRAP_ANGLE = HERE.parent / "fmu_framework" / "c" / "wrap_angle.h"


def check_links(n_links) -> int:
    """``n_links`` as given, or ValueError unless it is an integer >= 2."""
    if isinstance(n_links, bool) or not isinstance(n_links, int) or n_links < 2:
        raise ValueError(f"n_links={n_links!r} is invalid: the controller needs at least one "
                         "joint (an integer n_links >= 2)")
    return n_links


#: the controller's compiled step (kernel.c), with the plant's build option ``kernel``
def compile_kernel(dest_folder, cc: str | None = None) -> Path:
    """kernel.c compiled into ``dest_folder``/LIBRARY (fmu_framework.build.compile_library)."""
    return Path(compile_library(kernel.SOURCE, Path(dest_folder) / kernel.LIBRARY, cc,
                                headers=kernel_headers()))


def kernel_headers(sizes: dict | None = None) -> dict:
    """The headers kernel.c includes besides its own: the generated settings layout and the
    framework's wrap_angle.h."""
    return {"kernel_layout.h": kernel.layout_header(), "wrap_angle.h": WRAP_ANGLE.read_text()}


build_kernel = kernel_build(compile_kernel, "SnakeController.fmu runs the numpy controller")


SPEC = FmuSpec(identifier="SnakeController", script=HERE / "SnakeController.py",
               package=HERE / "snake_controller", table=variables.TABLE,
               sizes=lambda n_links, **_: variables.sizes(n_links - 1), check_links=check_links,
               ignored=variables.ignored_parameters,
               native=build_kernel,
               c_sources=(kernel.SOURCE, HERE / "snake_controller" / "fmu_model.c"),
               native_refusal=python_extension,
               c_headers=kernel_headers)
