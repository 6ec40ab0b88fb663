"""Figures: the main job's four panels, the body of a run, the animation, and the helpers every
study's figures use (Agg backend, atomic saving, figure-data tables)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from cosim.results import write_csv
from fmu_framework.atomic import atomic_output


def _reference(axis, t, ref, label):
    """A set-point: a dashed line, constant or along time."""
    if ref is None:
        return
    if np.ndim(ref) == 0:
        axis.axhline(ref, color="k", ls="--", label=label)
    else:
        axis.plot(t, ref, color="k", ls="--", lw=1, label=label)


def link_count(result) -> int:
    """Number of links n of a run (from its plant.theta[i] columns)."""
    return sum(1 for name in result.dtype.names if name.startswith("plant.theta["))


def link_half_lengths(result, samples=200) -> np.ndarray:
    """The links' half lengths l_i from a run's link centres and angles: at every joint
    x_{i+1} - x_i = l_i cos(theta_i) + l_{i+1} cos(theta_{i+1}) (and y with sin), solved in the
    least-squares sense over up to ``samples`` instants (minimum norm: equal links where the body
    stays straight). The runs do not record l_i; this makes the drawn body right for any l."""
    n = link_count(result)
    ks = np.unique(np.linspace(0, len(result) - 1, min(samples, len(result))).astype(int))
    get = lambda key: np.array([result[f"plant.{key}[{i}]"][ks] for i in range(1, n + 1)])
    x, y, th = get("x"), get("y"), get("theta")
    rows, rhs = [], []
    for i in range(n - 1):
        for pos, f in ((x, np.cos), (y, np.sin)):
            a = np.zeros((len(ks), n))
            a[:, i], a[:, i + 1] = f(th[i]), f(th[i + 1])
            rows.append(a)
            rhs.append(pos[i + 1] - pos[i])
    return np.linalg.lstsq(np.vstack(rows), np.concatenate(rhs), rcond=None)[0]


def body(result, k, half_lengths=None):
    """Polyline of the body at sample k: the n+1 link end points, tail to head; ``half_lengths``
    default: :func:`link_half_lengths` of the run."""
    n = link_count(result)
    half = link_half_lengths(result) if half_lengths is None else np.broadcast_to(half_lengths, (n,))
    x = np.array([result[f"plant.x[{i}]"][k] for i in range(1, n + 1)])
    y = np.array([result[f"plant.y[{i}]"][k] for i in range(1, n + 1)])
    th = np.array([result[f"plant.theta[{i}]"][k] for i in range(1, n + 1)])
    ex = np.concatenate(([x[0] - half[0] * np.cos(th[0])], x + half * np.cos(th)))
    ey = np.concatenate(([y[0] - half[0] * np.sin(th[0])], y + half * np.sin(th)))
    return ex, ey


def plot_closed_loop(result, path, v_ref=None, xi_ref=None, title="", reference_path=None) -> Path:
    """Four panels: v with v*, xi with xi*, phi_i with phi*_i, and the CoM path with the body
    drawn at a few instants. ``v_ref``, ``xi_ref``: a constant or one value per row (the
    set-points a guidance gave); ``reference_path``: (x, y) points of the path to follow.
    Written atomically as PNG."""
    import matplotlib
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
    for i in range(1, link_count(result)):
        line, = ax[1, 0].plot(t, result[f"plant.phi[{i}]"], lw=1, label=f"phi{i}")
        if f"controller.phi_ref[{i}]" in result.dtype.names:
            ax[1, 0].plot(t, result[f"controller.phi_ref[{i}]"], lw=0.7, ls=":", color=line.get_color())
    ax[1, 0].set(xlabel="t [s]", ylabel="phi [rad]", title="joint angles (Fig. 14; dotted: phi*)")
    if reference_path is not None:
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
    path = Path(path)
    try:
        with atomic_output(path, suffix=".png") as tmp:
            fig.savefig(tmp, dpi=110)
    finally:
        plt.close(fig)
    return path


def pyplot():
    """matplotlib.pyplot on the non-interactive Agg backend."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def save_figure(fig, path):
    """Write ``fig`` atomically (the format from the suffix) and close it."""
    path = Path(path)
    try:
        with atomic_output(path, suffix=path.suffix) as tmp:
            fig.savefig(tmp, dpi=100)
    finally:
        pyplot().close(fig)
    return path


def write_table(path, columns: dict):
    """{name: values} as a CSV (cosim.results.write_csv, atomic)."""
    names = list(columns)
    data = np.column_stack([np.asarray(columns[n], float) for n in names])
    arr = np.empty(len(data), dtype=[(n, "f8") for n in names])
    for j, n in enumerate(names):
        arr[n] = data[:, j]
    return write_csv(arr, path)


def animation(r, out, frames=100, name="snake.gif", label="closed loop", pegs=()):
    """``name`` (default snake.gif, the closed loop): the body drawn link by link, the path so
    far, and ``pegs`` [(x, y, r)] as circles."""
    plt = pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter
    ks = np.linspace(0, len(r) - 1, frames).astype(int)
    fig, ax = plt.subplots(figsize=(5, 5))
    n = link_count(r)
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

    anim = FuncAnimation(fig, draw, frames=len(ks), blit=False)
    path_out = Path(out) / name
    try:
        with atomic_output(path_out, suffix=".gif") as tmp:
            anim.save(tmp, writer=PillowWriter(fps=10))
    finally:
        plt.close(fig)
    return path_out
