"""Build spec of SnakeGuidance.fmu (see fmu_framework.build): K waypoint slots."""
from pathlib import Path

from fmu_framework.build import FmuSpec
from guidance_fmu.snake_guidance import variables

HERE = Path(__file__).resolve().parent


def check_links(n_links) -> int:
    """The guidance does not depend on the snake's links; any n the system has is fine."""
    return n_links


SPEC = FmuSpec(identifier="SnakeGuidance", script=HERE / "SnakeGuidance.py",
               package=HERE / "snake_guidance", table=variables.TABLE,
               sizes=lambda n_links, waypoints=variables.WAYPOINTS, **_: variables.sizes(waypoints),
               check_links=check_links,
               ignored=variables.ignored_parameters,
               c_sources=(HERE / "snake_guidance" / "los.c", HERE / "snake_guidance" / "fmu_model.c"))
