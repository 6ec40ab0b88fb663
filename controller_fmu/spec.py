"""Build spec of SnakeController.fmu (see fmu_framework.build): n links, n-1 joints."""
from pathlib import Path

from controller_fmu.snake_controller import contact_gait, heading, kernel, messages, variables
from fmu_framework import cgen
from fmu_framework.build import FmuSpec, compile_library, python_extension
from fmu_framework.options import kernel_build
from fmu_framework.table import KERNEL_CODES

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


def layout_header() -> str:
    """kernel_layout.h, generated from the Python declarations: the settings' enum kernel.c
    indexes them with (kernel.SETTINGS, the variable table's order) and ``SETTING_ROWS(X)``, the
    same names as an X-macro (the native FMU maps them to their value references); the state
    layout (PHASE, SPEED, HEADING, JAM, INNER; a PID's memory INTEGRAL ... LAST_H; the jam
    resolution's J_*); the outputs' order (OUT_*, OUTPUT_VRS); heading.py's HEADING_SIGN,
    contact_gait.py's CONTACT_GAIT and JAM_FILTER_TIME and the kernel code the FMU reports."""
    vr = lambda name: cgen.Expression(f"VR_{name.upper()}")
    return cgen.header("controller_fmu/snake_controller (kernel.py, heading.py)",
                       cgen.enum(kernel.SETTINGS, count="SETTINGS"),
                       cgen.x_macro("SETTING_ROWS", [name.upper() for name in kernel.SETTINGS]),
                       f"enum {{ PHASE = {kernel.PHASE}, SPEED = {kernel.SPEED.start}, "
                       f"HEADING = {kernel.HEADING.start}, JAM = {kernel.JAM.start}, "
                       f"INNER = {kernel.INNER} }};\n",
                       cgen.enum(kernel.PID_MEMORY),
                       cgen.enum(contact_gait.JAM_STATE, "J_"),
                       cgen.enum(kernel.OUTPUTS, "OUT_", "OUTPUT_COUNT"),
                       cgen.table("OUTPUT_VRS", [vr(name) for name in kernel.OUTPUTS]),
                       cgen.defines({"HEADING_SIGN": heading.HEADING_SIGN, "KERNEL_C": KERNEL_CODES["c"],
                                     "CONTACT_GAIT": contact_gait.CONTACT_GAIT,
                                     "JAM_FILTER_TIME": contact_gait.JAM_FILTER_TIME}),
                       cgen.messages(messages.MESSAGES))


def kernel_headers(sizes: dict | None = None) -> dict:
    """The headers kernel.c includes besides its own: the generated layout and the framework's
    wrap_angle.h."""
    return {"kernel_layout.h": layout_header(), "wrap_angle.h": WRAP_ANGLE.read_text()}


build_kernel = kernel_build(compile_kernel, "SnakeController.fmu runs the numpy controller")


SPEC = FmuSpec(identifier="SnakeController", script=HERE / "SnakeController.py",
               package=HERE / "snake_controller", table=variables.TABLE,
               sizes=lambda n_links, **_: variables.sizes(n_links - 1), check_links=check_links,
               inert=variables.INERT, input_uses=variables.INPUT_USES,
               model_exchange=variables.MODEL_EXCHANGE,
               native=build_kernel,
               c_sources=(kernel.SOURCE, HERE / "snake_controller" / "fmu_model.c"),
               native_refusal=python_extension,
               c_headers=kernel_headers)
