"""In the source tree: the variable table (fmu_framework/table.py). The build replaces this file
with a copy of it, so the FMU carries its own."""
from fmu_framework.table import *  # noqa: F403
from fmu_framework.table import Variable  # noqa: F401  (named for readers and linters)
