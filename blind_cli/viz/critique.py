"""The picture of one critique (paper Fig. 3b–d): the end-effector path over the true scene.

The true scene is drawn as wireframes (orange: the sensor sees it, purple: it does not), the
sensed voxels as grey points, the end-effector path with numbered segments coloured by the
critique (green good, red bad; blue when not labelled yet), and the guidance poses as black
diamonds with their approach axis. Two views: a 3-D perspective and the top view, because a
path inside a box is hard to read from one angle.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from blind_cli.contracts import Critique, Guidance, Problem  # noqa: E402
from blind_cli.viz.scene import SENSED, UNSEEN, VOXEL, draw_voxels, obstacle_lines, set_equal_axes  # noqa: E402

GOOD, BAD, UNLABELLED = "#2e9e3e", "#d62728", "#1f77b4"


def segment_colors(n_segments: int, critique: Critique | None) -> list[str]:
    if critique is None:
        return [UNLABELLED] * n_segments
    return [GOOD if good else BAD for good in np.asarray(critique.segment_labels, dtype=bool)]


def _draw(ax, problem: Problem, ee_dense: np.ndarray, per: int, ee_way: np.ndarray, colors, guidance,
          dims: tuple[int, ...], numbers: bool):
    """Draw on a 3-D axis (dims = (0,1,2)) or a 2-D projection (dims = two axes)."""
    pick = lambda p: [p[:, d] for d in dims]
    for ob in problem.scene.obstacles:
        for line in obstacle_lines(ob, 32):
            ax.plot(*pick(line), color=SENSED if ob.sensed else UNSEEN, lw=0.8, alpha=0.8)
    sensed = problem.planning.sensed
    if len(dims) == 3:
        draw_voxels(ax, sensed.occupied, sensed.resolution)
    elif len(sensed.occupied):
        ax.scatter(*pick(np.asarray(sensed.occupied)), s=4, c=VOXEL, alpha=0.35, linewidths=0, marker="s")
    placed = []  # a number too close to one already drawn would overprint it: skip it
    spacing = 0.06 if len(dims) == 3 else 0.03  # metres; a 3-D view foreshortens
    for k, color in enumerate(colors):
        seg = ee_dense[k * per:(k + 1) * per + 1]
        ax.plot(*pick(seg), color=color, lw=2.4, solid_capstyle="round")
        mid = ee_dense[k * per + per // 2]
        if numbers and all(np.linalg.norm((mid - p)[list(dims)]) > spacing for p in placed):
            placed.append(mid)
            ax.text(*[mid[d] for d in dims], f" {k + 1}", color=color, fontsize=7, fontweight="bold")
    ax.scatter(*pick(ee_way), s=8, c="k", zorder=5)
    ax.scatter(*pick(ee_way[[0]]), s=60, c="k", marker="o", zorder=6)
    ax.scatter(*pick(ee_way[[-1]]), s=90, c="gold", edgecolors="k", marker="*", zorder=6)
    if guidance is not None:
        g = guidance.positions
        ax.scatter(*pick(g), s=45, facecolors="none", edgecolors="k", marker="D", linewidths=1.2, zorder=6)
        tip = g + 0.06 * guidance.poses[:, :3, 0]  # the gripper's approach axis (x of the EE frame)
        for a, b in zip(g, tip):
            ax.plot(*pick(np.stack([a, b])), color="k", lw=0.8)


def plot_critique(path, problem: Problem, trajectory: np.ndarray, guidance: Guidance | None = None,
                  critique: Critique | None = None, title: str | None = None, per_segment: int = 8) -> Path:
    """Fig. 3b–d for one query: write a PNG to ``path`` and return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    robot = problem.robot
    Q = np.asarray(trajectory, dtype=float)
    T = len(Q) - 1
    alpha = np.arange(T * per_segment + 1) / per_segment
    seg = np.minimum(alpha.astype(int), T - 1)
    ee_dense = robot.fk_many(Q[seg] + (alpha - seg)[:, None] * (Q[seg + 1] - Q[seg]))[:, :3, 3]
    ee_way = ee_dense[::per_segment]
    colors = segment_colors(T, critique)

    fig = plt.figure(figsize=(12, 5.8), dpi=110)
    grid = fig.add_gridspec(1, 2, width_ratios=(1.25, 1))
    ax3 = fig.add_subplot(grid[0], projection="3d")
    _draw(ax3, problem, ee_dense, per_segment, ee_way, colors, guidance, (0, 1, 2), numbers=True)
    set_equal_axes(ax3, np.vstack([ee_dense] + [np.vstack(obstacle_lines(ob)) for ob in problem.scene.obstacles]))
    ax3.view_init(elev=28, azim=-130)
    ax3.set_title("3-D view", fontsize=10)

    ax2 = fig.add_subplot(grid[1])
    _draw(ax2, problem, ee_dense, per_segment, ee_way, colors, guidance, (0, 1), numbers=True)
    ax2.set_aspect("equal")
    ax2.set_xlabel("x (m)"), ax2.set_ylabel("y (m)")
    ax2.set_title("top view", fontsize=10)
    ax2.grid(alpha=0.3)

    handles = [
        plt.Line2D([], [], color=SENSED, lw=1, label="true scene, sensed"),
        plt.Line2D([], [], color=UNSEEN, lw=1, label="true scene, unseen"),
        plt.Line2D([], [], color=VOXEL, marker="s", ls="", ms=4, alpha=0.5, label="sensed voxels"),
    ]
    if critique is None:
        handles.append(plt.Line2D([], [], color=UNLABELLED, lw=2.4, label="EE path (not labelled)"))
    else:
        handles += [plt.Line2D([], [], color=GOOD, lw=2.4, label="good segment"),
                    plt.Line2D([], [], color=BAD, lw=2.4, label="bad segment")]
    if guidance is not None:
        handles.append(plt.Line2D([], [], color="k", marker="D", mfc="none", ls="", label="guidance pose"))
    handles += [plt.Line2D([], [], color="k", marker="o", ls="", label="start"),
                plt.Line2D([], [], color="gold", mec="k", marker="*", ms=10, ls="", label="goal")]
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=8, frameon=False)
    if title is None:
        title = f"problem {problem.planning.seed}"
        if critique is not None:
            bad = np.flatnonzero(~np.asarray(critique.segment_labels, dtype=bool)) + 1
            title += ": accepted" if critique.accepted else f": rejected, bad segments {_spans(bad)}"
    fig.suptitle(title, fontsize=11)
    fig.tight_layout(rect=(0, 0.06, 1, 0.96))
    fig.savefig(path)
    plt.close(fig)
    return path


def _spans(numbers: np.ndarray) -> str:
    """[3, 4, 5, 9] → '3-5, 9'."""
    if len(numbers) == 0:
        return "none"
    out, start = [], numbers[0]
    for a, b in zip(numbers, list(numbers[1:]) + [None]):
        if b is None or b != a + 1:
            out.append(f"{start}" if start == a else f"{start}-{a}")
            start = b
    return ", ".join(out)
