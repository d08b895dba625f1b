"""The picture of one critique (paper Fig. 3b–d): the arm and its hand's path over the true scene.

The true scene is drawn as translucent solids with outlines (orange: the sensor sees it, purple:
it does not; a thin wall or lid as one panel), the sensed voxels as grey cubes, the end-effector
path coloured by the critique (green good, red bad; blue when not labelled yet), the arm (its
joints, as bones) at the first and middle pose of every segment and at the goal, in the segment's colour,
and the guidance poses as black diamonds with their approach axis. Two views: a 3-D perspective
and the top view, because a path inside a box is hard to read from one angle. The numbers are
the person's: one per labelled unit (a guidance edge, Fig. 3c), the same as the terminal's table
and prompts; a strip under the views shows which waypoints each number covers.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.collections import PatchCollection
from matplotlib.patches import Polygon
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from blind_cli.contracts import Critique, Guidance, LabelUnits, Problem, number_spans
from blind_cli.viz.scene import (
    SENSED,
    UNSEEN,
    VOXEL,
    arm_skeleton,
    draw_voxels,
    obstacle_faces,
    obstacle_lines,
    path_midpoint,
    set_equal_axes,
)

GOOD, BAD, UNLABELLED = "#2e9e3e", "#d62728", "#1f77b4"


def unit_colors(units: LabelUnits, critique: Critique | None) -> list[str]:
    """One colour per labelled unit: green good, red bad, blue before the critique."""
    if critique is None:
        return [UNLABELLED] * len(units)
    return [GOOD if good else BAD for good in units.labels(critique.segment_labels)]


def _draw(
    ax,
    problem: Problem,
    ee_dense: np.ndarray,
    per: int,
    ee_way: np.ndarray,
    units: LabelUnits,
    colors,
    guidance,
    dims: tuple[int, ...],
):
    """Draw on a 3-D axis (dims = (0,1,2)) or a 2-D projection (dims = two axes)."""
    pick = lambda p: [p[:, d] for d in dims]
    for ob in problem.scene.obstacles:
        color = SENSED if ob.sensed else UNSEEN
        faces = obstacle_faces(ob)
        if len(dims) == 3 and faces:
            ax.add_collection3d(Poly3DCollection(faces, facecolors=color, edgecolors="none", alpha=0.08))
        elif faces:
            ax.add_collection(
                PatchCollection(
                    [Polygon(f[:, list(dims)]) for f in faces], facecolor=color, edgecolor="none", alpha=0.08
                )
            )
        for line in obstacle_lines(ob, 32):
            ax.plot(*pick(line), color=color, lw=0.9, alpha=0.85, gid=f"scene:{ob.name}")
    sensed = problem.planning.sensed
    if len(dims) == 3:
        draw_voxels(ax, sensed.occupied, sensed.resolution)
    elif len(sensed.occupied):
        ax.scatter(*pick(np.asarray(sensed.occupied)), s=4, c=VOXEL, alpha=0.35, linewidths=0, marker="s")
    placed: list[np.ndarray] = []  # numbers close to one already drawn are nudged, never dropped
    spacing = 0.05 if len(dims) == 3 else 0.03  # metres; a 3-D view foreshortens
    nudge = np.zeros(3)
    nudge[dims[-1]] = spacing
    for k, color in enumerate(colors):
        first, last = units.segments(k)
        path = ee_dense[first * per : (last + 1) * per + 1]
        ax.plot(*pick(path), color=color, lw=2.4, solid_capstyle="round")
        at = path_midpoint(path)
        for _ in range(len(placed)):
            if all(np.linalg.norm((at - p)[list(dims)]) > spacing for p in placed):
                break
            at = at + nudge
        placed.append(at)
        ax.text(
            *[at[d] for d in dims],
            f"{k + 1}",
            color=color,
            fontsize=7,
            fontweight="bold",
            ha="center",
            va="center",
            bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": color, "lw": 0.6, "alpha": 0.85},
            zorder=7,
        )
    ax.scatter(*pick(ee_way), s=8, c="k", zorder=5)
    ax.scatter(*pick(ee_way[[0]]), s=60, c="k", marker="o", zorder=6)
    ax.scatter(*pick(ee_way[[-1]]), s=90, c="gold", edgecolors="k", marker="*", zorder=6)
    if guidance is not None:
        g = guidance.positions
        ax.scatter(*pick(g), s=45, facecolors="none", edgecolors="k", marker="D", linewidths=1.2, zorder=6)
        tip = g + 0.06 * guidance.poses[:, :3, 0]  # the gripper's approach axis (x of the EE frame)
        for a, b in zip(g, tip):
            ax.plot(*pick(np.stack([a, b])), color="k", lw=0.8)


def _draw_arms(ax, bones: np.ndarray, colors: list[str], dims: tuple[int, ...]):
    """The arm at a few poses (P, J, 3) as bones through its joints, pose p in ``colors[p]``."""
    pick = lambda p: [p[:, d] for d in dims]
    for points, color in zip(bones, colors):
        ax.plot(*pick(points), color=color, lw=1.6, alpha=0.55, solid_capstyle="round", zorder=3, gid="arm")
        ax.scatter(*pick(points[1:-1]), s=7, c=color, alpha=0.6, linewidths=0, zorder=3)


def _draw_strip(ax, units: LabelUnits, colors: list[str]):
    """The units along the trajectory: one numbered block per unit over its waypoints."""
    T = len(units.of_segment)
    for k, color in enumerate(colors):
        first, last = units.segments(k)
        ax.axvspan(first, last + 1, color=color, alpha=0.85, lw=0)
        ax.text(
            (first + last + 1) / 2,
            0.5,
            f"{k + 1}",
            color="white",
            fontsize=7,
            fontweight="bold",
            ha="center",
            va="center",
            transform=ax.get_xaxis_transform(),
        )
    ax.vlines(
        [units.segments(k)[0] for k in range(1, len(units))],
        0,
        1,
        colors="white",
        lw=1.5,
        transform=ax.get_xaxis_transform(),
    )
    ax.set_xlim(0, T)
    ax.set_yticks([])
    ax.set_xticks(range(0, T + 1, 1 if T <= 25 else 5))
    ax.tick_params(axis="x", labelsize=6, length=2, pad=1)
    ax.set_xlabel(
        f"waypoint; numbered blocks: the {len(units)} segments labelled"
        + (" (one per guidance edge)" if units.kind == "guidance edge" else ""),
        fontsize=7,
        labelpad=1,
    )


def plot_critique(
    path,
    problem: Problem,
    trajectory: np.ndarray,
    guidance: Guidance | None = None,
    critique: Critique | None = None,
    title: str | None = None,
    per_segment: int = 8,
) -> Path:
    """Fig. 3b–d for one query: write a PNG to ``path`` and return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = critique_figure(problem, trajectory, guidance, critique, title, per_segment)
    fig.savefig(path)
    plt.close(fig)
    return path


def critique_figure(
    problem: Problem,
    trajectory: np.ndarray,
    guidance: Guidance | None = None,
    critique: Critique | None = None,
    title: str | None = None,
    per_segment: int = 8,
):
    """The figure of :func:`plot_critique` (axes: 3-D view, top view, the strip of units).

    Numbers are those of :class:`~blind_cli.contracts.LabelUnits`: one per unit the person labels
    (a guidance edge), as in the terminal's table and prompts."""
    robot = problem.robot
    Q = np.asarray(trajectory, dtype=float)
    T = len(Q) - 1
    alpha = np.arange(T * per_segment + 1) / per_segment
    seg = np.minimum(alpha.astype(int), T - 1)
    ee_dense = robot.fk_many(Q[seg] + (alpha - seg)[:, None] * (Q[seg + 1] - Q[seg]))[:, :3, 3]
    ee_way = ee_dense[::per_segment]
    units = LabelUnits.of(T, guidance)
    colors = unit_colors(units, critique)
    poses, pose_colors = [], []  # a few arm poses per segment: its first and its middle waypoint, and the goal
    for k in range(len(units)):
        first, last = units.segments(k)
        for t in sorted({first, (first + last + 1) // 2} - {last + 1}):
            poses.append(t)
            pose_colors.append(colors[k])
    poses.append(T)
    pose_colors.append(colors[-1])
    bones = arm_skeleton(robot, Q[poses])

    fig = plt.figure(figsize=(12, 6.3), dpi=110)
    grid = fig.add_gridspec(2, 2, width_ratios=(1.25, 1), height_ratios=(1, 0.045), hspace=0.25)
    fig.subplots_adjust(left=0.03, right=0.98, top=0.9, bottom=0.13)
    ax3 = fig.add_subplot(grid[0, 0], projection="3d")
    _draw(ax3, problem, ee_dense, per_segment, ee_way, units, colors, guidance, (0, 1, 2))
    set_equal_axes(
        ax3,
        np.vstack([ee_dense, bones.reshape(-1, 3)] + [np.vstack(obstacle_lines(ob)) for ob in problem.scene.obstacles]),
    )
    ax3.view_init(elev=28, azim=-130)
    _draw_arms(ax3, bones, pose_colors, (0, 1, 2))
    ax3.set_title("3-D view", fontsize=10)

    ax2 = fig.add_subplot(grid[0, 1])
    _draw(ax2, problem, ee_dense, per_segment, ee_way, units, colors, guidance, (0, 1))
    _draw_arms(ax2, bones, pose_colors, (0, 1))
    ax2.set_aspect("equal")
    ax2.autoscale_view()
    ax2.set_xlabel("x (m)"), ax2.set_ylabel("y (m)")
    ax2.set_title("top view", fontsize=10)
    ax2.grid(alpha=0.3)
    _draw_strip(fig.add_subplot(grid[1, :]), units, colors)

    handles = [
        plt.Line2D([], [], color=SENSED, lw=1, label="true scene, sensed"),
        plt.Line2D([], [], color=UNSEEN, lw=1, label="true scene, unseen"),
        plt.Line2D([], [], color=VOXEL, marker="s", ls="", ms=4, alpha=0.5, label="sensed voxels"),
    ]
    if critique is None:
        handles.append(plt.Line2D([], [], color=UNLABELLED, lw=2.4, label="EE path (not labelled)"))
    else:
        handles += [
            plt.Line2D([], [], color=GOOD, lw=2.4, label="good segment"),
            plt.Line2D([], [], color=BAD, lw=2.4, label="bad segment"),
        ]
    handles.append(
        plt.Line2D(
            [], [], color="0.3", marker=".", lw=1.6, alpha=0.6, label="arm (joints) at a segment's start and middle"
        )
    )
    handles.append(plt.Line2D([], [], color="k", marker=".", ls="", label="waypoint"))
    if guidance is not None:
        handles.append(plt.Line2D([], [], color="k", marker="D", mfc="none", ls="", label="guidance pose"))
    handles += [
        plt.Line2D([], [], color="k", marker="o", ls="", label="start"),
        plt.Line2D([], [], color="gold", mec="k", marker="*", ms=10, ls="", label="goal"),
    ]
    fig.legend(handles=handles, loc="lower center", ncol=(len(handles) + 1) // 2, fontsize=8, frameon=False)
    if title is None:
        title = f"problem {problem.planning.seed}"
        if critique is not None:
            title += ": " + verdict(units, critique)
    fig.suptitle(title, fontsize=11)
    return fig


def verdict(units: LabelUnits, critique: Critique) -> str:
    """'accepted' or 'rejected, bad segments 3-5, 7 of 9', in the numbers the person answered in."""
    if critique.accepted:
        return "accepted"
    bad = np.flatnonzero(~units.labels(critique.segment_labels)) + 1
    return f"rejected, bad segments {number_spans(bad)} of {len(units)}"
