"""The picture of the task model (paper Fig. 2 and Fig. 3a): keyposes, edges, guidance, labels.

Vertices are end-effector positions coloured by their time t along the demo; demo edges are grey,
cross edges between demos light blue, start/goal connections dashed. A guidance path is drawn
thick over it, black, or green/red per guidance edge when edge labels (good/bad) are given.
Obstacles (true scene) are wireframes (:mod:`blind_cli.viz.scene`): orange when the sensor sees
them, purple when not. Two views: 3-D and top, since a path into a box is hard to read from one
angle.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Line3DCollection  # noqa: E402

from blind_cli.contracts import Guidance  # noqa: E402
from blind_cli.viz.scene import SENSED, UNSEEN, obstacle_lines, set_equal_axes  # noqa: E402

GOOD, BAD, GUIDE = "#2e9e3e", "#d62728", "k"
DEMO_EDGE, CROSS_EDGE, CONNECT_EDGE = "0.55", "#6baed6", "0.2"


def _draw(ax, g, guidance, labels, obstacles, dims):
    pick = lambda p: p[..., list(dims)]
    P, E = g.positions, g.edges
    demo = g.demo
    roles = np.where(
        (demo[E[:, 0]] < 0) | (demo[E[:, 1]] < 0), 2, np.where(demo[E[:, 0]] == demo[E[:, 1]], 0, 1)
    )  # 0 demo edge, 1 cross edge, 2 start/goal connection
    Coll = Line3DCollection if len(dims) == 3 else LineCollection
    for role, color, lw, ls in ((1, CROSS_EDGE, 0.5, "-"), (0, DEMO_EDGE, 0.9, "-"), (2, CONNECT_EDGE, 0.8, "--")):
        sel = E[roles == role]
        if len(sel):
            ax.add_collection(Coll(pick(P[sel]), colors=color, linewidths=lw, linestyles=ls))
    for ob in obstacles:
        for line in obstacle_lines(ob):
            ax.plot(*pick(line).T, color=SENSED if getattr(ob, "sensed", True) else UNSEEN, lw=0.8, alpha=0.8)
    inner = demo >= 0
    sc = ax.scatter(*pick(P[inner]).T, c=g.t[inner], cmap="viridis", s=10, vmin=0, vmax=1, zorder=4)
    if (~inner).any():
        ends = np.flatnonzero(~inner)
        ax.scatter(*pick(P[ends[:1]]).T, s=70, c="k", marker="o", zorder=6)
        ax.scatter(*pick(P[ends[-1:]]).T, s=110, c="gold", edgecolors="k", marker="*", zorder=6)
    if guidance is not None:
        gp = guidance.positions
        colors = [GUIDE] * (len(gp) - 1) if labels is None else [GOOD if ok else BAD for ok in labels]
        ax.add_collection(Coll(pick(np.stack([gp[:-1], gp[1:]], axis=1)), colors=colors, linewidths=2.6, zorder=5))
        ax.scatter(*pick(gp).T, s=40, facecolors="none", edgecolors="k", marker="D", linewidths=1.1, zorder=6)
    return sc


def plot_roadmap(
    path, roadmap, guidance: Guidance | None = None, obstacles=None, edge_labels=None, title: str | None = None
) -> Path:
    """Write a PNG of a :class:`~blind_cli.roadmap.Roadmap` or
    :class:`~blind_cli.roadmap.ConnectedRoadmap` to ``path``; returns the path.

    ``obstacles``: a Scene or an iterable of obstacles (``type``, ``size``, ``pose``, ``sensed``).
    ``edge_labels``: (K-1,) bool per guidance edge (True good), e.g. from
    :func:`blind_cli.contracts.edge_labels`.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    obstacles = list(getattr(obstacles, "obstacles", obstacles) or [])
    labels = None if edge_labels is None else np.asarray(edge_labels, dtype=bool)
    if guidance is not None and labels is not None and len(labels) != len(guidance) - 1:
        raise ValueError(f"edge_labels has {len(labels)} entries for a guidance of {len(guidance) - 1} edges")

    fig = plt.figure(figsize=(12, 5.6), dpi=110)
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    sc = _draw(ax3, roadmap, guidance, labels, obstacles, (0, 1, 2))
    pts = np.vstack([roadmap.positions] + [line for ob in obstacles for line in obstacle_lines(ob)])
    set_equal_axes(ax3, pts, pad=0.02)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    c, r = (lo + hi) / 2, (hi - lo).max() / 2 + 0.02
    ax3.view_init(elev=28, azim=-130)
    ax3.set_title("3-D view", fontsize=10)

    ax2 = fig.add_subplot(1, 2, 2)
    _draw(ax2, roadmap, guidance, labels, obstacles, (0, 1))
    ax2.set_xlim(c[0] - r, c[0] + r), ax2.set_ylim(c[1] - r, c[1] + r)
    ax2.set_aspect("equal")
    ax2.set_xlabel("x (m)"), ax2.set_ylabel("y (m)")
    ax2.set_title("top view", fontsize=10)
    ax2.grid(alpha=0.3)
    fig.colorbar(sc, ax=ax2, shrink=0.7, label="t along the demo")

    handles = [
        plt.Line2D([], [], color=DEMO_EDGE, lw=1, label="demo edge"),
        plt.Line2D([], [], color=CROSS_EDGE, lw=1, label="cross edge"),
    ]
    if (roadmap.demo < 0).any():
        handles.append(plt.Line2D([], [], color=CONNECT_EDGE, lw=1, ls="--", label="start/goal edge"))
    if guidance is not None and labels is None:
        handles.append(plt.Line2D([], [], color=GUIDE, lw=2.6, label="guidance"))
    if labels is not None:
        handles += [
            plt.Line2D([], [], color=GOOD, lw=2.6, label="good edge"),
            plt.Line2D([], [], color=BAD, lw=2.6, label="bad edge"),
        ]
    if obstacles:
        handles += [
            plt.Line2D([], [], color=SENSED, lw=1, label="obstacle, sensed"),
            plt.Line2D([], [], color=UNSEEN, lw=1, label="obstacle, unseen"),
        ]
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=8, frameon=False)
    n_demos = len(np.unique(roadmap.demo[roadmap.demo >= 0]))
    fig.suptitle(
        title or f"task model: {n_demos} demos, {len(roadmap.t)} vertices, {len(roadmap.edges)} edges", fontsize=11
    )
    fig.tight_layout(rect=(0, 0.06, 1, 0.96))
    fig.savefig(path)
    plt.close(fig)
    return path
