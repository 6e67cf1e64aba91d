"""Trajectory figures in the style of the paper's Fig. "trajectory" (headless Agg).

x to the right, depth downwards, the surface at d = 0; UUV paths, USV
positions (crosses on the surface), start (green), target (orange), the
estimated obstacle and the region its uncertainty can reach.
"""
from __future__ import annotations

import math

import numpy as np

from .scenario import Scenario
from .uncertainty import ObstacleUncertainty


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig, path: str) -> None:
    """Save a figure, creating its folder."""
    import os

    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path)


def draw_scene(ax, scenario: Scenario, uncertainty: ObstacleUncertainty = ObstacleUncertainty(),
               true_obstacles: np.ndarray | None = None) -> None:
    """Surface, start, target and obstacles (estimate solid, reach dashed, truths faint)."""
    from matplotlib.patches import Circle

    ax.axhline(0.0, color="tab:blue", lw=0.8, alpha=0.6)
    for x_o, d_o, a_o in scenario.obstacle_array:
        ax.add_patch(Circle((x_o, d_o), a_o, color="0.35", alpha=0.45, lw=0))
        reach = a_o * (1 + uncertainty.size_rel) + uncertainty.position_halfwidth_m * math.sqrt(2.0)
        ax.add_patch(Circle((x_o, d_o), reach, fill=False, ls="--", color="0.35", lw=0.8))
    if true_obstacles is not None:
        for x_o, d_o, a_o in np.asarray(true_obstacles).reshape(-1, 3)[:50]:
            ax.add_patch(Circle((x_o, d_o), a_o, fill=False, color="tab:red", lw=0.4, alpha=0.35))
    (x0, d0, _), (xd, dd, Xd) = scenario.start_y, scenario.target_y
    ax.plot([x0], [d0], "o", color="tab:green", ms=8, label="start", zorder=5)
    ax.plot([xd], [dd], "o", color="tab:orange", ms=8, label="target", zorder=5)
    ax.plot([Xd], [0.0], "x", color="tab:orange", ms=8, zorder=5)


def draw_paths(ax, outputs: np.ndarray, color="tab:blue", alpha=0.5, lw=0.8, label=None,
               vessel_every: int = 20) -> None:
    """UUV paths and USV crosses for ``outputs (n, T, 3)`` rows ``(x, d, X)``."""
    outputs = np.asarray(outputs).reshape(-1, *np.shape(outputs)[-2:])
    for i, y in enumerate(outputs):
        ax.plot(y[:, 0], y[:, 1], color=color, alpha=alpha, lw=lw, label=label if i == 0 else None)
        ax.plot(y[::vessel_every, 2], np.zeros_like(y[::vessel_every, 2]), "x", color=color,
                alpha=alpha * 0.6, ms=3)


def finish_axes(ax, title: str | None = None) -> None:
    ax.set_aspect("equal", adjustable="datalim")
    ax.invert_yaxis()
    ax.set_xlabel("x [m]")
    ax.set_ylabel("depth d [m]")
    ax.grid(alpha=0.3)
    if title:
        ax.set_title(title, fontsize=10)


def trajectory_figure(path: str, scenario: Scenario, outputs: np.ndarray, title: str,
                      nominal: np.ndarray | None = None, true_obstacles: np.ndarray | None = None,
                      uncertainty: ObstacleUncertainty = ObstacleUncertainty()) -> None:
    """One panel: sampled paths (and the nominal, dashed black) saved to ``path`` (PNG)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 5.2), dpi=120)
    draw_scene(ax, scenario, uncertainty, true_obstacles)
    draw_paths(ax, outputs, label="sampled models")
    if nominal is not None:
        ax.plot(nominal[:, 0], nominal[:, 1], "k--", lw=1.4, label="nominal")
    finish_axes(ax, title)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    save(fig, path)
    plt.close(fig)


def scene_figure_3d(path: str, scene, paths: dict, title: str = "", colors: dict | None = None) -> None:
    """A 3D scene (:class:`uuv_sim.scene3d.Scene3d`) and UUV paths in two projections: from above
    (``x``-``y``) and from the side (``x``-depth, depth downwards). ``paths``: label -> outputs
    ``(T, 5)`` rows ``(x, y, d, X, Y)`` (:func:`uuv_sim.model3d.output_map_3d`); the vessel's track is
    drawn faint from above. Spheres project to circles of their radius, piles to circles from above and
    bands from the side; the seabed is drawn on the side view along the start-target line's ``y``.
    ``colors``: label -> colour (default: matplotlib's cycle); a label starting with ``_`` stays out of
    the legend (several paths of one method share its colour and its one entry)."""
    from matplotlib.patches import Circle, Rectangle

    plt = _pyplot()
    fig, (top, side) = plt.subplots(1, 2, figsize=(11, 4.8))
    for x_o, y_o, d_o, a_o in scene.sphere_array:
        top.add_patch(Circle((x_o, y_o), a_o, color="0.35", alpha=0.45, lw=0))
        side.add_patch(Circle((x_o, d_o), a_o, color="0.35", alpha=0.45, lw=0))
    depth_max = max(8.0, max(scene.start_y[2], scene.target_y[2]) + 2.0)
    for x_o, y_o, a_o in scene.pile_array:
        top.add_patch(Circle((x_o, y_o), a_o, color="0.2", alpha=0.6, lw=0))
        side.add_patch(Rectangle((x_o - a_o, 0.0), 2 * a_o, depth_max, color="0.2", alpha=0.3, lw=0))
    for label, y in paths.items():
        y = np.asarray(y)
        line, = top.plot(y[:, 0], y[:, 1], lw=1.2, label=label, color=(colors or {}).get(label))
        top.plot(y[:, 3], y[:, 4], lw=0.8, ls=":", color=line.get_color(), alpha=0.7)
        side.plot(y[:, 0], y[:, 2], lw=1.2, color=line.get_color())
    for ax, (i, j) in ((top, (0, 1)), (side, (0, 2))):
        ax.plot([scene.start_y[i]], [scene.start_y[j]], "s", color="k", ms=7, label="start", zorder=5)
        ax.plot([scene.target_y[i]], [scene.target_y[j]], "*", color="k", ms=13, label="target", zorder=5)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    if scene.seabed is not None:
        xs = np.linspace(*side.get_xlim(), 50)
        y_line = 0.5 * (scene.start_y[1] + scene.target_y[1])
        side.plot(xs, scene.seabed.depth_at(xs, y_line), color="tab:brown", lw=1.0, label="seabed")
    side.axhline(0.0, color="tab:blue", lw=0.8, alpha=0.6)
    side.invert_yaxis()
    top.set(xlabel="x [m]", ylabel="y [m]", title="from above (vessel dotted)")
    side.set(xlabel="x [m]", ylabel="depth d [m]", title="from the side")
    top.legend(fontsize=8, loc="best")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    save(fig, path)
    plt.close(fig)
