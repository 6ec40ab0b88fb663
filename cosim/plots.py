"""Figures written by the output policy (cosim.outputs): :func:`save_figure`. What a figure
draws is the FMU packages' (cosim.rules: ``plot``; the snake's: snake_system.plots)."""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from fmu_framework.atomic import atomic_output


def save_figure(fig: Any, path: str | os.PathLike, dpi: int = 100) -> Path:
    """Write ``fig`` by the output policy (cosim.outputs: atomically, or to a stream) in the
    format its extension names (matplotlib's; a stream without one: PNG), and close it; an
    extension matplotlib cannot write is refused, naming the path."""
    import matplotlib.pyplot as plt

    from .outputs import check_output_path, plot_formats
    try:
        check_output_path(path, "plot", plot_formats())
        fmt = Path(os.fspath(path)).suffix[1:].lower() or "png"
        with atomic_output(path, suffix=f".{fmt}") as tmp:
            fig.savefig(tmp, dpi=dpi, format=fmt)
    finally:
        plt.close(fig)
    return Path(path)
