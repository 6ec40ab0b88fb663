"""The FMU side's shared framework: the runtime every FMU carries (variable table, slave base
class, error contract), the one build function, units, atomic file output.

Bottom layer of the project: it imports nothing of the project's other packages.
"""
#: version of the project, stamped into every FMU, the SSD and every result's metadata
__version__ = "0.2.0"
