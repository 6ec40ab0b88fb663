"""The project's catalogue with every tier's probes registered (each tier module adds its
own on import)."""
from __future__ import annotations

from . import accuracies, study_results, timings  # noqa: F401  (they register their probes)
from .catalogue import CATALOGUE, Catalogue


def catalogue() -> Catalogue:
    """The catalogue of every probe and table of the evidence."""
    return CATALOGUE
