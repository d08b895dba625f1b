"""Registering demonstrations to a new scene from what the sensor saw (ours, ``roadmap.register_demos``).

The paper's test scenes move the box ±10 cm in x and y and turn it ±15° (Sec. IV), while the task
model keeps every demonstration where its own box stood. A route that cleared the unseen walls of
its box by a few centimetres then cuts through the moved box. The sensor sees part of the box in
both scenes, so the planar motion between them can be read off the two sensed maps alone: the
footprint of the occupied voxels (their xy positions) has a principal axis and an extent along it,
which fix a heading and a centre. Each demonstration's poses are moved by the transform taking
its scene's footprint frame onto the problem's.

No true scene is involved: a footprint comes from a ``SensedMap``'s occupied voxels.
Limitations: the footprint must be elongated (a wall, not a pillar), and a heading is a line's,
so two scenes more than 90° apart cannot be told from their mirror image.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial.transform import Rotation

if TYPE_CHECKING:  # pragma: no cover
    from blind_cli.roadmap.graph import Roadmap

MIN_POINTS = 3  # fewer occupied voxels fix no axis; the demonstration then stays where it was


def footprint_frame(occupied: np.ndarray) -> np.ndarray | None:
    """(cx, cy, heading) of the occupied voxels' xy footprint, None with fewer than MIN_POINTS.

    Heading: the angle of the principal axis (direction of largest spread), in [0, π). Centre:
    the midpoint of the 1st–99th percentile extent along that axis, placed on the mean's line
    across it (robust to a few stray voxels at either end).
    """
    xy = np.asarray(occupied, dtype=float).reshape(-1, 3)[:, :2]
    if len(xy) < MIN_POINTS:
        return None
    mean = xy.mean(axis=0)
    _, _, vt = np.linalg.svd(xy - mean, full_matrices=False)
    axis = vt[0] if vt[0][1] > 0 or (vt[0][1] == 0 and vt[0][0] > 0) else -vt[0]
    along = (xy - mean) @ axis
    lo, hi = np.percentile(along, [1.0, 99.0])
    centre = mean + axis * 0.5 * (lo + hi)
    return np.array([centre[0], centre[1], np.arctan2(axis[1], axis[0]) % np.pi])


def planar_transform(source: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(4,4) rotation about z and translation taking footprint frame ``source`` onto ``target``;
    the heading difference is taken modulo π into [−π/2, π/2) (an axis has no sign)."""
    yaw = (target[2] - source[2] + np.pi / 2) % np.pi - np.pi / 2
    c, s = np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:2, 3] = target[:2] - T[:2, :2] @ source[:2]
    return T


def registered(roadmap: Roadmap, frames: list, sensed) -> Roadmap:
    """A copy of ``roadmap`` whose vertex poses are moved, demonstration by demonstration, from
    the footprint frame of its training scene (``frames[d]``, None: unknown) to that of ``sensed``.
    Edges, times and stored configurations are unchanged."""
    target = footprint_frame(sensed.occupied)
    if target is None:
        return roadmap
    positions, quaternions = roadmap.positions.copy(), roadmap.quaternions.copy()
    for d, frame in enumerate(frames):
        if frame is None:
            continue
        T = planar_transform(np.asarray(frame, dtype=float), target)
        mine = roadmap.demo == d
        positions[mine] = positions[mine] @ T[:3, :3].T + T[:3, 3]
        quaternions[mine] = (Rotation.from_matrix(T[:3, :3]) * Rotation.from_quat(quaternions[mine])).as_quat()
    return replace(roadmap, positions=positions, quaternions=quaternions)
