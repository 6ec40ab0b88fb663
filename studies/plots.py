"""Figures of the studies: the animation, and the helpers every study's figures use (Agg
backend, atomic saving, figure-data tables). The figure of one run and the body are
:mod:`cosim.plots` (a run's result draws itself)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from cosim.results import write_csv
from fmu_framework.atomic import atomic_output
from snake_system.body import links_in_result
from snake_system.plots import body


def pyplot():
    """matplotlib.pyplot on the non-interactive Agg backend."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def save_figure(fig, path):
    """Write ``fig`` (cosim.plots.save_figure: the format from the extension) and close it."""
    from cosim.plots import save_figure as save
    return save(fig, path, dpi=100)


def write_table(path, columns: dict):
    """{name: values} as a CSV (cosim.results.write_csv, atomic)."""
    names = list(columns)
    data = np.column_stack([np.asarray(columns[n], float) for n in names])
    arr = np.empty(len(data), dtype=[(n, "f8") for n in names])
    for j, n in enumerate(names):
        arr[n] = data[:, j]
    return write_csv(arr, path)


def blitted_frames(fig, ax, draw, count: int) -> list:
    """The ``count`` frames of an animation as PIL images (10 frames a second in the GIF): the
    static parts (axes, grid, pegs) drawn once, then per frame only the artists ``draw(j)``
    returns, drawn over them (Agg blitting: matplotlib's PillowWriter re-renders the whole
    figure through savefig at every frame, 5x slower)."""
    from PIL import Image
    canvas = fig.canvas
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    images = []
    for j in range(count):
        canvas.restore_region(background)
        for artist in draw(j):
            ax.draw_artist(artist)
        images.append(Image.frombuffer("RGBA", canvas.get_width_height(), bytes(canvas.buffer_rgba())))
    return images


def animation(r, out, frames=100, name="snake.gif", label="closed loop", pegs=()):
    """``name`` (default snake.gif, the closed loop): the body drawn link by link, the path so
    far, and ``pegs`` [(x, y, r)] as circles."""
    plt = pyplot()
    ks = np.linspace(0, len(r) - 1, frames).astype(int)
    fig, ax = plt.subplots(figsize=(5, 5))
    n = links_in_result(r)
    xs = np.concatenate([r[f"plant.x[{i}]"] for i in range(1, n + 1)])
    ys = np.concatenate([r[f"plant.y[{i}]"] for i in range(1, n + 1)])
    pad = 1.5                                    # half a link beyond the outermost centre
    ax.set_xlim(xs.min() - pad, xs.max() + pad)
    ax.set_ylim(ys.min() - pad, ys.max() + pad)
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    path, = ax.plot([], [], "k-", lw=0.8)
    links, = ax.plot([], [], "-", lw=4, color="tab:green", solid_capstyle="round")
    joints, = ax.plot([], [], "o", ms=3, color="k")
    title = ax.set_title("")
    for x, y, radius in pegs:
        ax.add_patch(plt.Circle((x, y), radius, color="tab:brown", alpha=0.8))

    def draw(j):
        k = ks[j]
        ex, ey = body(r, k)
        path.set_data(r["plant.w_x"][:k + 1], r["plant.w_y"][:k + 1])
        links.set_data(ex, ey)
        joints.set_data(ex[1:-1], ey[1:-1])
        title.set_text(f"{label}, t = {r['time'][k]:4.1f} s")
        return path, links, joints, title

    path_out = Path(out) / name
    try:
        frames_rgba = blitted_frames(fig, ax, draw, len(ks))
        with atomic_output(path_out, suffix=".gif") as tmp:
            frames_rgba[0].save(tmp, format="GIF", save_all=True, append_images=frames_rgba[1:], duration=100,
                                loop=0)
    finally:
        plt.close(fig)
    return path_out


def viewer_link(runs: list, page: Path, what: str) -> tuple[Path, str]:
    """A report section's viewer page of its main run (``runs``: [(result, label)], a second
    one compared with the first) and the Markdown line that links it (snake_system.viewer)."""
    from snake_system.viewer import write_page
    written, _notes = write_page(page, runs, f"snake-cosim report: {what}")
    return written, f"\n[Play {what} in the viewer]({written.name}) (the body among its scene, linked to its plots).\n"
