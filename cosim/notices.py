"""Warnings of a run, one channel for all of them: what an FMU logged with fmi2Warning
(:class:`FmuWarning`, "instance: text"), the bounds the master checks before the first step
(:class:`StabilityWarning`) and inputs a setting reads but the archive leaves unconnected
(:class:`ConnectionWarning`). Each is raised as a Python warning of its category and logged on
the ``cosim`` logger; the result's meta lists them (``meta["warnings"]``), the CLI prints each
once on stderr (``warning: ...``), a sweep records them per variant."""
from __future__ import annotations

import logging
import warnings
from collections.abc import Iterable

LOG = logging.getLogger("cosim")
LOG.addHandler(logging.NullHandler())     # a library logs; the application decides where to


class SimulationWarning(UserWarning):
    """A run's result may not mean what it seems to: the text says why and what to change."""


class FmuWarning(SimulationWarning):
    """An FMU logged a message with status fmi2Warning (the text starts with its instance)."""


class StabilityWarning(SimulationWarning):
    """A setting lies past a bound of the numerical method (the text names bound and setting)."""


class ConnectionWarning(SimulationWarning):
    """The run's settings make an FMU read an input the archive leaves unconnected."""


def emit(texts: Iterable[str], category: type[SimulationWarning], stacklevel: int = 3) -> list[str]:
    """Raise each of ``texts`` (once, in order) as a ``category`` warning and log it; the list
    (``stacklevel``: as warnings.warn's, from here: 3 is the caller of the function calling)."""
    said = list(dict.fromkeys(texts))
    for text in said:
        LOG.warning(text)
        warnings.warn(text, category, stacklevel=stacklevel)
    return said


def emit_each(found: Iterable[tuple[type[SimulationWarning], str]]) -> list[str]:
    """Raise each (category, text) as :func:`emit` does, the categories in the order they first
    come; the texts said."""
    found = list(found)
    said: list[str] = []
    for category in dict.fromkeys(category for category, _ in found):
        said += emit([text for kind, text in found if kind is category], category, stacklevel=4)
    return said
