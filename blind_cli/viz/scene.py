"""Shared 3-D drawing on matplotlib axes (Agg): true obstacles, sensed voxels, robot, camera.

Every helper takes an ``Axes3D`` (``fig.add_subplot(projection="3d")``) and draws in the robot
base frame (metres, z up). Colours say who knows what: orange obstacles the camera can see,
purple ones it cannot, grey voxels what it saw.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING

import numpy as np  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection  # noqa: E402

from blind_cli.collision import Boxes  # noqa: E402

if TYPE_CHECKING:  # pragma: no cover
    from blind_cli.robot import Robot
    from blind_cli.scenario import SensorSpec
    from blind_cli.world.scene import Obstacle

SENSED, UNSEEN, VOXEL = "#e08a00", "#8e44ad", "0.45"
_CUBE = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
_EDGES = [(i, j) for i in range(8) for j in range(i + 1, 8) if bin(i ^ j).count("1") == 1]
_FACES = [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]]


THIN = 0.15  # a box thinner than this share of its longest side is drawn as its mid-plane (a wall, a lid)


def _panel(size: np.ndarray) -> np.ndarray | None:
    """The mid-plane rectangle (5,3), closed, of a thin box of full lengths ``size``; None if not thin.
    Two faces 4 cm apart, seen at a slant, read as two or three parallel lines per edge."""
    thin = int(np.argmin(size))
    if size[thin] > THIN * size.max():
        return None
    u, v = [i for i in range(3) if i != thin]
    corners = np.zeros((5, 3))
    for k, (su, sv) in enumerate(((-1, -1), (1, -1), (1, 1), (-1, 1), (-1, -1))):
        corners[k, u], corners[k, v] = su * size[u] / 2, sv * size[v] / 2
    return corners


def obstacle_lines(obstacle: Obstacle, circle_points: int = 24) -> list[np.ndarray]:
    """Polylines (n,3) outlining an obstacle: box edges (a thin box: the outline of its mid-plane),
    cylinder rims and sides, sphere great circles."""
    pose = np.asarray(obstacle.pose, dtype=float)
    size = np.asarray(obstacle.size, dtype=float)
    a = np.linspace(0, 2 * np.pi, circle_points + 1)
    ring = np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], axis=1)
    if obstacle.type == "box":
        panel = _panel(size)
        c = _CUBE * size / 2
        local = [panel] if panel is not None else [c[[i, j]] for i, j in _EDGES]
    elif obstacle.type == "cylinder":
        r, half = size[0], size[1] / 2
        local = [ring * r + [0, 0, -half], ring * r + [0, 0, half]]
        local += [
            np.array([[r * np.cos(t), r * np.sin(t), -half], [r * np.cos(t), r * np.sin(t), half]])
            for t in np.linspace(0, 2 * np.pi, 4, endpoint=False)
        ]
    else:
        r = size[0]
        local = [ring * r, ring[:, [0, 2, 1]] * r, ring[:, [2, 0, 1]] * r]
    return [p @ pose[:3, :3].T + pose[:3, 3] for p in local]


def obstacle_faces(obstacle: Obstacle, circle_points: int = 24) -> list[np.ndarray]:
    """Polygons (n,3) to fill, translucent, so an obstacle reads as a solid: a thin box's mid-plane,
    a box's six faces, a cylinder's two caps; a sphere has none (its circles suffice)."""
    pose = np.asarray(obstacle.pose, dtype=float)
    size = np.asarray(obstacle.size, dtype=float)
    if obstacle.type == "box":
        panel = _panel(size)
        local = [panel[:4]] if panel is not None else [(_CUBE * size / 2)[f] for f in _FACES]
    elif obstacle.type == "cylinder":
        a = np.linspace(0, 2 * np.pi, circle_points, endpoint=False)
        ring = np.stack([size[0] * np.cos(a), size[0] * np.sin(a), np.zeros_like(a)], axis=1)
        local = [ring + [0, 0, -size[1] / 2], ring + [0, 0, size[1] / 2]]
    else:
        local = []
    return [p @ pose[:3, :3].T + pose[:3, 3] for p in local]


def arm_spheres(robot: Robot) -> np.ndarray:
    """(S,) the spheres of the arm: moved by a planning joint other than those that move every moving
    sphere (Fetch's torso lift carries the head too; its arm is what the shoulder joints move)."""
    rng = np.random.default_rng(0)
    q = robot.lower + rng.uniform(0.3, 0.7, robot.dof) * (robot.upper - robot.lower)
    _, J = robot.sphere_centers_and_jacobians(q[None])
    affected = np.abs(J[0]).max(axis=1) > 1e-9  # (S, d)
    moving = affected.any(axis=1)
    if not moving.any():
        return moving
    body = affected[moving].all(axis=0)  # joints that move every moving sphere
    arm = affected[:, ~body].any(axis=1)
    return arm if arm.any() else moving


def arm_skeleton(robot: Robot, Q: np.ndarray) -> np.ndarray:
    """(n, d+1, 3): the origin of every planning joint, in chain order, then the end effector: the
    arm drawn as bones, light enough to show many poses in one picture."""
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    points = [robot.fk_many(Q, frame=name)[:, :3, 3] for name in robot.joint_names] + [robot.fk_many(Q)[:, :3, 3]]
    return np.stack(points, axis=1)


def path_midpoint(path: np.ndarray) -> np.ndarray:
    """The point half-way along a polyline (n,3) by arc length: where a segment's number goes."""
    step = np.linalg.norm(np.diff(path, axis=0), axis=1)
    if len(step) == 0 or step.sum() == 0:
        return path[len(path) // 2]
    s = np.concatenate([[0.0], np.cumsum(step)])
    i = int(np.clip(np.searchsorted(s, s[-1] / 2), 1, len(path) - 1))
    a = (s[-1] / 2 - s[i - 1]) / max(step[i - 1], 1e-12)
    return path[i - 1] + a * (path[i] - path[i - 1])


def draw_boxes_wireframe(
    ax,
    obstacles: Iterable[Obstacle] | Boxes,
    color: str | None = None,
    lw: float = 1.0,
    alpha: float = 0.9,
    label: bool = False,
):
    """Edges of obstacles (orange if sensed, purple if not, unless ``color``) or of a Boxes set."""
    if isinstance(obstacles, Boxes):
        corners = obstacles.corners()
        segs = [c[[i, j]] for c in corners for i, j in _EDGES]
        ax.add_collection3d(Line3DCollection(segs, colors=color or "k", linewidths=lw, alpha=alpha))
        return
    for ob in obstacles:
        c = color or (SENSED if ob.sensed else UNSEEN)
        for line in obstacle_lines(ob):
            ax.plot(*line.T, color=c, lw=lw, alpha=alpha)
        if label:
            ax.text(*ob.pose[:3, 3], f" {ob.name}", color=c, fontsize=6)


def draw_voxels(ax, centres: np.ndarray, res: float, color: str = VOXEL, alpha: float = 0.35, max_cubes: int = 4000):
    """Voxels as shaded cubes of edge ``res`` (as points when there are more than ``max_cubes``)."""
    centres = np.asarray(centres, dtype=float).reshape(-1, 3)
    if len(centres) == 0:
        return
    if len(centres) > max_cubes:
        ax.scatter(*centres.T, s=2, c=color, alpha=alpha, depthshade=False, linewidths=0)
        return
    corners = centres[:, None, :] + _CUBE[None] * (res / 2)  # (N,8,3)
    faces = corners[:, _FACES].reshape(-1, 4, 3)
    ax.add_collection3d(Poly3DCollection(faces, facecolors=color, edgecolors="0.25", linewidths=0.1, alpha=alpha))


def _sphere_mesh(n: int = 8):
    u = np.linspace(0, 2 * np.pi, n + 1)
    v = np.linspace(0, np.pi, n // 2 + 1)
    return np.outer(np.cos(u), np.sin(v)), np.outer(np.sin(u), np.sin(v)), np.outer(np.ones_like(u), np.cos(v))


def draw_robot_spheres(
    ax,
    robot: Robot,
    q,
    color: str = "#1f77b4",
    alpha: float = 0.25,
    resolution: int = 8,
    only: np.ndarray | None = None,
):
    """The robot's collision spheres at configuration q, as light surfaces (``only``: a mask of spheres)."""
    centres = robot.sphere_centers(np.asarray(q, dtype=float)[None])[0]
    radii = robot.sphere_radii
    if only is not None:
        centres, radii = centres[only], radii[only]
    x, y, z = _sphere_mesh(resolution)
    for c, r in zip(centres, radii):
        ax.plot_surface(c[0] + r * x, c[1] + r * y, c[2] + r * z, color=color, alpha=alpha, linewidth=0, shade=False)


def frustum_corners(camera_pose: np.ndarray, sensor: SensorSpec, depth: float) -> np.ndarray:
    """The four image corners at ``depth`` along the optical axis (camera x), base frame: (4,3)."""
    tx = np.tan(np.deg2rad(sensor.fov_deg) / 2)
    ty = tx * sensor.height / sensor.width
    local = np.array([[1, sy * tx, sz * ty] for sy, sz in ((1, 1), (-1, 1), (-1, -1), (1, -1))]) * depth
    return local @ camera_pose[:3, :3].T + camera_pose[:3, 3]


def draw_frustum(ax, camera_pose: np.ndarray, sensor: SensorSpec, depth: float = 1.0, color: str = "#17becf"):
    """The camera's viewing pyramid out to ``depth`` metres (the real range, 4.5 m, swamps a plot)."""
    camera_pose = np.asarray(camera_pose, dtype=float)
    o = camera_pose[:3, 3]
    c = frustum_corners(camera_pose, sensor, depth)
    segs = [np.stack([o, p]) for p in c] + [np.stack([c[i], c[(i + 1) % 4]]) for i in range(4)]
    ax.add_collection3d(Line3DCollection(segs, colors=color, linewidths=1.0))
    ax.scatter(*o, s=25, c=color, marker="^", depthshade=False)


def set_equal_axes(ax, points: np.ndarray | None = None, pad: float = 0.05):
    """Equal scale on x, y, z around ``points`` (default: the current data limits)."""
    if points is None or len(points) == 0:
        lo = np.array([ax.get_xlim3d()[0], ax.get_ylim3d()[0], ax.get_zlim3d()[0]])
        hi = np.array([ax.get_xlim3d()[1], ax.get_ylim3d()[1], ax.get_zlim3d()[1]])
    else:
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        lo, hi = points.min(axis=0), points.max(axis=0)
    c, r = (lo + hi) / 2, (hi - lo).max() / 2 + pad
    ax.set_xlim3d(c[0] - r, c[0] + r)
    ax.set_ylim3d(c[1] - r, c[1] + r)
    ax.set_zlim3d(c[2] - r, c[2] + r)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
