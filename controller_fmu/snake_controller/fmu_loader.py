"""In the source tree: the loader of the C kernels (fmu_framework/loader.py). The build replaces
this file with a copy of it, so the FMU carries its own."""
from fmu_framework.loader import *  # noqa: F403
from fmu_framework.loader import load_library  # noqa: F401  (named for readers and linters)
