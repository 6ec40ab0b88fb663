"""The figure of one snake run: speed and heading with their set-points, joint angles with their
references, the centre of mass's path with the body drawn at a few instants (the paper's
Fig. 12-15); the body of a run at an instant, from the link half lengths it carries."""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from cosim.plots import save_figure

from .body import links_in_result
from .scene import scene_of


def _reference(axis, t, ref, label):
    """A set-point: a dashed line, constant or along time."""
    if ref is None:
        return
    if np.ndim(ref) == 0:
        axis.axhline(ref, color="k", ls="--", label=label)
    else:
        axis.plot(t, ref, color="k", ls="--", lw=1, label=label)


def draw_scene(axis: Any, scene: dict) -> None:
    """The ground and path of a scene (snake_system.scene.scene_of) on ``axis``: patches as
    shaded rectangles, pegs as discs to scale, the path as the guidance follows it (dashed) and
    its waypoints (squares)."""
    from matplotlib.patches import Circle, Rectangle
    for x_min, x_max, y_min, y_max in scene["patches"]:
        axis.add_patch(Rectangle((x_min, y_min), x_max - x_min, y_max - y_min, color="tab:green", alpha=0.2))
    for k, (x, y, r) in enumerate(scene["pegs"]):
        axis.add_patch(Circle((x, y), r, color="saddlebrown", label="pegs" if k == 0 else None))
    if scene["path"]:
        points = np.asarray(scene["path"]["points"])
        axis.plot(points[:, 0], points[:, 1], color="0.6", ls="--", lw=1.5, label="path")
        if scene["path"]["waypoints"]:
            w = np.asarray(scene["path"]["waypoints"])
            axis.plot(w[:, 0], w[:, 1], "s", color="0.4", ms=4, label="waypoints")


def body(result: np.ndarray, k: int, half_lengths: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """Polyline of the body at sample k: the n+1 link end points, tail to head, from the link
    centres and angles and the half lengths l_i (``half_lengths``, default the result's own,
    :attr:`cosim.results.SimulationResult.link_half_lengths`)."""
    n = links_in_result(result)
    if half_lengths is None:
        half_lengths = getattr(result, "link_half_lengths", None)
    if half_lengths is None:
        raise ValueError("the result carries no link half lengths: give half_lengths")
    half = np.broadcast_to(np.asarray(half_lengths, float), (n,))
    x = np.array([result[f"plant.x[{i}]"][k] for i in range(1, n + 1)])
    y = np.array([result[f"plant.y[{i}]"][k] for i in range(1, n + 1)])
    th = np.array([result[f"plant.theta[{i}]"][k] for i in range(1, n + 1)])
    ex = np.concatenate(([x[0] - half[0] * np.cos(th[0])], x + half * np.cos(th)))
    ey = np.concatenate(([y[0] - half[0] * np.sin(th[0])], y + half * np.sin(th)))
    return ex, ey


def plot_closed_loop(result: np.ndarray, path: str | os.PathLike, v_ref: Any = None, xi_ref: Any = None,
                     title: str = "", reference_path: Any = None) -> Path:
    """Four panels: v with v*, xi with xi*, phi_i with phi*_i, and the CoM path with the body
    drawn at a few instants, among the run's scene (its pegs, patches and the path the guidance
    followed, from its metadata: snake_system.scene, the viewer's scene). ``v_ref``,
    ``xi_ref``: a constant or one value per row (the set-points a guidance gave);
    ``reference_path``: (x, y) points of a path to draw where the metadata names none.
    Written atomically as PNG."""
    import matplotlib  # matplotlib is loaded when a figure is drawn: a run without one is faster
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = result["time"]
    fig, ax = plt.subplots(2, 2, figsize=(12, 8))
    ax[0, 0].plot(t, result["plant.v"], label="v")
    _reference(ax[0, 0], t, v_ref, "v*")
    ax[0, 0].set(xlabel="t [s]", ylabel="v [m/s]", title="forward speed (Fig. 12)")
    ax[0, 1].plot(t, result["plant.xi"], label="xi")
    _reference(ax[0, 1], t, xi_ref, "xi*")
    ax[0, 1].set(xlabel="t [s]", ylabel="xi [rad]", title="heading (Fig. 13)")
    for i in range(1, links_in_result(result)):
        line, = ax[1, 0].plot(t, result[f"plant.phi[{i}]"], lw=1, label=f"phi{i}")
        if f"controller.phi_ref[{i}]" in (result.dtype.names or ()):
            ax[1, 0].plot(t, result[f"controller.phi_ref[{i}]"], lw=0.7, ls=":", color=line.get_color())
    ax[1, 0].set(xlabel="t [s]", ylabel="phi [rad]", title="joint angles (Fig. 14; dotted: phi*)")
    scene = scene_of(getattr(result, "meta", None))
    if scene is not None:
        draw_scene(ax[1, 1], scene)
    if reference_path is not None and not (scene and scene["path"]):
        ax[1, 1].plot(*reference_path, color="0.6", ls="--", lw=1.5, label="path")
    ax[1, 1].plot(result["plant.w_x"], result["plant.w_y"], "k-", lw=1, label="centre of mass")
    for k in np.linspace(0, len(t) - 1, 6).astype(int):
        ex, ey = body(result, k)
        ax[1, 1].plot(ex, ey, "o-", ms=3, lw=1.5)
    ax[1, 1].set(xlabel="x [m]", ylabel="y [m]", title="path and body (Fig. 15; dots: joints)")
    ax[1, 1].axis("equal")
    for a in ax.flat:
        a.grid(True, alpha=0.3)
    ax[0, 0].legend()
    ax[0, 1].legend()
    ax[1, 1].legend(loc="best")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return save_figure(fig, path, dpi=110)
