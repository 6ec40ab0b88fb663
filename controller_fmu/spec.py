"""Build spec of SnakeController.fmu (see fmu_framework.build): n links, n-1 joints."""
from pathlib import Path

from controller_fmu.snake_controller import variables
from controller_fmu.snake_controller.kernel import NativeBuildError, compile_kernel
from fmu_framework.build import FmuSpec
from fmu_framework.options import optional_build
from fmu_framework.runtime import KERNEL_CHOICES

HERE = Path(__file__).resolve().parent


def check_links(n_links) -> int:
    if isinstance(n_links, bool) or not isinstance(n_links, int) or n_links < 2:
        raise ValueError(f"n_links={n_links!r} is invalid: the controller needs at least one "
                         "joint (an integer n_links >= 2)")
    return n_links


def build_kernel(package_copy, kernel="auto", **_) -> dict:
    """The controller's compiled step, with the plant's choice (``kernel``: "auto", "c" or
    "numpy"; see plant_fmu.spec.build_kernel)."""
    library, reason = optional_build("kernel", kernel, KERNEL_CHOICES,
                                     lambda: compile_kernel(package_copy), NativeBuildError,
                                     "SnakeController.fmu runs the numpy controller")
    return {"kernel": "numpy" if library is None else "c", "reason": reason}


SPEC = FmuSpec(identifier="SnakeController", script=HERE / "SnakeController.py",
               package=HERE / "snake_controller", table=variables.TABLE,
               sizes=lambda n_links, **_: variables.sizes(n_links - 1), check_links=check_links,
               native=build_kernel)
