"""Build spec of SnakeGuidance.fmu (see fmu_framework.build): K waypoint slots."""
import math
from pathlib import Path

from fmu_framework import cgen
from fmu_framework.build import FmuSpec
from guidance_fmu.snake_guidance import los, messages, variables

HERE = Path(__file__).resolve().parent


def check_links(n_links) -> int:
    """The guidance does not depend on the snake's links; any n the system has is fine."""
    return n_links


def kernel_headers(sizes: dict | None = None) -> dict[str, str]:
    """{"kernel_layout.h": text}: los.py's codes as C enums (path types and switch rules LOS_*,
    guidance laws LAW_*), pi and the messages, for kernel.c (the C port of los.py) and
    fmu_model.c."""
    def codes(table: dict, prefix: str) -> str:
        return "enum { " + ", ".join(f"{prefix}{name.upper()} = {code}" for code, name in table.items()) + " };\n"
    return {"kernel_layout.h": cgen.header("guidance_fmu/snake_guidance/los.py", codes(los.PATH_TYPES, "LOS_"),
                                        codes(los.SWITCH_RULES, "LOS_"), codes(los.GUIDANCE_LAWS, "LAW_"),
                                        cgen.defines({"PI": math.pi}), cgen.messages(messages.MESSAGES))}


SPEC = FmuSpec(identifier="SnakeGuidance", script=HERE / "SnakeGuidance.py",
               package=HERE / "snake_guidance", table=variables.TABLE,
               sizes=lambda n_links, waypoints=variables.WAYPOINTS, **_: variables.sizes(waypoints),
               check_links=check_links,
               inert=variables.INERT, model_exchange=variables.MODEL_EXCHANGE,
               c_sources=(HERE / "snake_guidance" / "kernel.c", HERE / "snake_guidance" / "fmu_model.c"),
               c_headers=kernel_headers)
