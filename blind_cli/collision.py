"""Signed distance between the robot's spheres and box obstacles, vectorised over spheres × boxes.

The optimizer's collision constraint (paper eq. 1d) is ``sd(A_it, O_j) >= d_s`` with ``sd`` the
signed distance between convex shapes; TrajOpt linearises it with the normal at the closest
points and checks the *swept* volume of a link between waypoints t and t+1. Our links are unions
of spheres, so the swept volume of one sphere is a capsule and

    sd(capsule, box) = min_{s in [0,1]} sd_box(c0 + s (c1 - c0)) - r,

which this module computes exactly (no line search; the formulas, compiled, are in
:mod:`blind_cli.box_distance`): the box SDF restricted to a segment is a convex piecewise quadratic
outside the box and a max of linear functions inside it, so its minimum is at one of a handful of
candidate parameters s.

Everything is numpy broadcasting over (N spheres, B boxes) of those compiled ufuncs; no Python
loop runs per sphere or per box. The true-geometry oracle checks with coal independently of this code.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from blind_cli.box_distance import box_sd, box_sd_values, segment_box_sd_values, sphere_box_pairs, swept_box_pairs
from blind_cli.substeps import substeps

if TYPE_CHECKING:  # pragma: no cover
    from blind_cli.robot import Robot
    from blind_cli.world.scene import Obstacle

_TINY = 1e-12


@dataclass(frozen=True, eq=False)
class Boxes:
    """B oriented boxes: centre, rotation (box frame → base frame) and half extents."""

    centers: np.ndarray  # (B,3)
    rotations: np.ndarray  # (B,3,3)
    half: np.ndarray  # (B,3)

    def __post_init__(self):
        for name, shape in (("centers", (3,)), ("rotations", (3, 3)), ("half", (3,))):
            a = np.array(getattr(self, name), dtype=float).reshape((-1, *shape))
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        if not (len(self.centers) == len(self.rotations) == len(self.half)):
            raise ValueError("Boxes: centers, rotations and half must have the same length")

    def __len__(self) -> int:
        return len(self.centers)

    @classmethod
    def aabb(cls, lo, hi) -> Boxes:
        """Axis-aligned boxes from their lower and upper corners, (B,3) each."""
        lo = np.asarray(lo, dtype=float).reshape(-1, 3)
        hi = np.asarray(hi, dtype=float).reshape(-1, 3)
        return cls((lo + hi) / 2, np.broadcast_to(np.eye(3), (len(lo), 3, 3)).copy(), (hi - lo) / 2)

    @classmethod
    def empty(cls) -> Boxes:
        return cls(np.zeros((0, 3)), np.zeros((0, 3, 3)), np.zeros((0, 3)))

    @classmethod
    def from_obstacles(cls, obstacles: Iterable[Obstacle]) -> Boxes:
        """The box obstacles of a scene; other primitives must be checked with coal."""
        obstacles = list(obstacles)
        other = [o.name for o in obstacles if o.type != "box"]
        if other:
            raise ValueError(f"Boxes.from_obstacles: not boxes: {', '.join(other)} (use coal for these)")
        if not obstacles:
            return cls.empty()
        poses = np.array([o.pose for o in obstacles], dtype=float)
        half = np.array([o.size for o in obstacles], dtype=float) / 2
        return cls(poses[:, :3, 3], poses[:, :3, :3], half)

    def corners(self) -> np.ndarray:
        """(B,8,3) corners in the base frame (for drawing and bounds)."""
        signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1], indexing="ij")).reshape(3, -1).T
        local = signs[None] * self.half[:, None, :]
        return self.centers[:, None, :] + np.einsum("bij,bkj->bki", self.rotations, local)

    def to_local(self, points: np.ndarray) -> np.ndarray:
        """Points (N,3) in every box frame: (N,B,3), R_b^T (p - c_b) as one BLAS product."""
        return self.rotate_to_local(points) - self._local_offsets()

    def rotate_to_local(self, vectors: np.ndarray) -> np.ndarray:
        """Vectors (N,3) in every box frame (no translation): (N,B,3)."""
        v = np.asarray(vectors, dtype=float).reshape(-1, 3)
        return (v @ self.rotations.transpose(1, 0, 2).reshape(3, -1)).reshape(len(v), len(self), 3)

    def _local_offsets(self) -> np.ndarray:
        return np.einsum("bji,bj->bi", self.rotations, self.centers)

    def rotate_to_world(self, local: np.ndarray) -> np.ndarray:
        """Vectors (N,B,3) given in the box frames, in the base frame."""
        return np.matmul(local.transpose(1, 0, 2), self.rotations.transpose(0, 2, 1)).transpose(1, 0, 2)


def _dot3(x, y):
    return np.einsum("...i,...i->...", x, y)


def box_sd_local(p: np.ndarray, half: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The box SDF (:func:`_box_sd_value`) of points p in the box frame, and its gradient: the
    unit vector from the closest surface point toward p; inside the box, the outward normal of
    the nearest face."""
    sign = np.where(p >= 0, 1.0, -1.0)
    q = np.abs(p) - half
    qpos = np.maximum(q, 0.0)
    outside = np.sqrt(_dot3(qpos, qpos))
    f0 = (q[..., 0] >= q[..., 1]) & (q[..., 0] >= q[..., 2])
    f1 = ~f0 & (q[..., 1] >= q[..., 2])
    face = np.stack([f0, f1, ~f0 & ~f1], axis=-1)
    grad = np.where((outside > 0)[..., None], qpos / np.maximum(outside, _TINY)[..., None], face) * sign
    return box_sd_values(p, half), grad


def sphere_box_sd(centers, radii, boxes: Boxes) -> tuple[np.ndarray, np.ndarray]:
    """sd(sphere_i, box_j) for N spheres × B boxes: (N,B), and d sd / d centre (N,B,3), unit."""
    centers = np.asarray(centers, dtype=float).reshape(-1, 3)
    radii = np.broadcast_to(np.asarray(radii, dtype=float), (len(centers),))
    if len(boxes) == 0:
        return np.full((len(centers), 0), np.inf), np.zeros((len(centers), 0, 3))
    sd, grad = box_sd_local(boxes.to_local(centers), boxes.half)
    return sd - radii[:, None], boxes.rotate_to_world(grad)


def segment_box_sd_local(a, b, h) -> tuple[np.ndarray, np.ndarray]:
    """min over s in [0,1] of sd_box(a + s b), for segments given in box frames (exact): value, argmin s
    (:func:`blind_cli.box_distance.segment_box_sd_values`)."""
    return segment_box_sd_values(a, b, h)


def swept_sphere_box_sd(c0, c1, radii, boxes: Boxes) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """sd of the sphere swept from c0 to c1 (a capsule) to each box: sd (N,B), s (N,B), normal (N,B,3).

    This is TrajOpt's continuous-time collision term for a link moving between two waypoints.
    ``s`` locates the closest point c0 + s (c1 - c0); by the envelope theorem
    d sd / d c0 = (1 - s) normal and d sd / d c1 = s normal.
    """
    c0 = np.asarray(c0, dtype=float).reshape(-1, 3)
    c1 = np.asarray(c1, dtype=float).reshape(-1, 3)
    radii = np.broadcast_to(np.asarray(radii, dtype=float), (len(c0),))
    n, nb = len(c0), len(boxes)
    if nb == 0:
        return np.full((n, 0), np.inf), np.zeros((n, 0)), np.zeros((n, 0, 3))
    a = boxes.to_local(c0)  # (N,B,3)
    b = boxes.rotate_to_local(c1 - c0)
    sd, s = segment_box_sd_local(a, b, boxes.half)
    _, grad = box_sd_local(a + s[..., None] * b, boxes.half)
    return sd - radii[:, None], s, boxes.rotate_to_world(grad)


# --- validation of whole configurations and paths --------------------------------------------


def robot_clearance(robot: Robot, Q, boxes: Boxes) -> np.ndarray:
    """Smallest sphere–box signed distance of each configuration: (n,) (inf without boxes)."""
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    C = robot.sphere_centers(Q)  # (n,S,3)
    if len(boxes) == 0:
        return np.full(len(Q), np.inf)
    sd, _ = sphere_box_sd(C.reshape(-1, 3), np.tile(robot.sphere_radii, len(Q)), boxes)
    return sd.reshape(len(Q), -1).min(axis=1)


def self_clearance(robot: Robot, Q) -> np.ndarray:
    """Smallest self distance over the robot's allowed pairs for each configuration: (n,)."""
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    d = robot.self_distances(Q)
    return d.min(axis=1) if d.shape[1] else np.full(len(Q), np.inf)


def densify(robot: Robot, Q, max_joint_step: float, max_point_step: float, refine: int = 4):
    """Sub-steps of a joint path so no joint moves more than ``max_joint_step`` and no sphere
    centre more than ``max_point_step`` between consecutive sub-steps.

    Returns the sub-step configurations (M,d), their sphere centres (M,S,3) and, for every
    sub-step transition, the index of the path segment it belongs to ((M-1,) int).
    The sphere criterion is measured on the chords of the sub-steps, refined up to ``refine``
    times where an arc bends more than the first estimate predicted.
    """
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    T = len(Q) - 1
    C = robot.sphere_centers(Q)
    joint_steps = np.abs(np.diff(Q, axis=0)).max(axis=1) / max_joint_step
    point_steps = np.linalg.norm(np.diff(C, axis=0), axis=2).max(axis=1) / max_point_step
    n = np.maximum(np.ceil(np.maximum(joint_steps, point_steps)), 1).astype(int) if T else np.zeros(0, int)
    for _ in range(refine + 1):
        sub, seg, _ = substeps(Q, n)
        Qd = np.vstack([sub, Q[-1:]])
        Cd = robot.sphere_centers(Qd)
        move = np.linalg.norm(np.diff(Cd, axis=0), axis=2).max(axis=1)  # (M-1,)
        worst = np.zeros(T)
        np.maximum.at(worst, seg, move)
        too_far = worst > max_point_step * (1 + 1e-9)
        if not np.any(too_far):
            break
        n = np.where(too_far, np.ceil(n * worst / max_point_step).astype(int), n)
    return Qd, Cd, seg


def sphere_box_pairs_sd(centers, radii, boxes: Boxes, box_index) -> tuple[np.ndarray, np.ndarray]:
    """``sphere_box_sd`` for a list of (sphere, box) pairs: sphere p vs box box_index[p]: sd (P,), normal (P,3)
    (compiled: :func:`blind_cli.box_distance.sphere_box_pairs`)."""
    return sphere_box_pairs(*_pair_arrays(centers, radii, len(box_index)), *box_arrays(boxes), _indices(box_index))


def swept_pairs_sd(c0, c1, radii, boxes: Boxes, box_index) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``swept_sphere_box_sd`` for a list of (capsule, box) pairs: capsule p from c0[p] to c1[p]
    vs box box_index[p]: sd (P,), s (P,), normal (P,3) (compiled: :func:`blind_cli.box_distance.swept_box_pairs`)."""
    c0, radii = _pair_arrays(c0, radii, len(box_index))
    c1 = np.ascontiguousarray(c1, dtype=float).reshape(-1, 3)
    return swept_box_pairs(c0, c1, radii, *box_arrays(boxes), _indices(box_index))


def _pair_arrays(centers, radii, n: int) -> tuple[np.ndarray, np.ndarray]:
    centers = np.ascontiguousarray(centers, dtype=float).reshape(-1, 3)
    return centers, np.ascontiguousarray(np.broadcast_to(np.asarray(radii, dtype=float), (n,)))


def box_arrays(boxes: Boxes) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The boxes' centres, rotations and half extents as contiguous float arrays, as the compiled loops take them."""
    return tuple(np.ascontiguousarray(x, dtype=float) for x in (boxes.centers, boxes.rotations, boxes.half))  # type: ignore[return-value]


def _indices(box_index) -> np.ndarray:
    return np.ascontiguousarray(box_index, dtype=np.int64)


PRIMITIVES = ("box", "cylinder", "sphere")  # the obstacle types, in the order of their codes


@dataclass(frozen=True, eq=False)
class Primitives:
    """Obstacles (box, cylinder, sphere) packed for the compiled distance: type code, pose, size."""

    kind: np.ndarray  # (O,) int64: index into PRIMITIVES
    rotations: np.ndarray  # (O,3,3) obstacle frame → base frame
    origins: np.ndarray  # (O,3)
    size: np.ndarray  # (O,3): box full lengths; cylinder (radius, length, 0); sphere (radius, 0, 0)

    @classmethod
    def of(cls, obstacles) -> Primitives:
        obstacles = list(obstacles)
        poses = np.array([np.asarray(o.pose, dtype=float) for o in obstacles]).reshape(-1, 4, 4)
        size = np.zeros((len(obstacles), 3))
        for k, o in enumerate(obstacles):
            size[k, : len(o.size)] = o.size
        kind = np.array([PRIMITIVES.index(o.type) for o in obstacles], dtype=np.int64)
        return cls(kind, np.ascontiguousarray(poses[:, :3, :3]), np.ascontiguousarray(poses[:, :3, 3]), size)

    def args(self) -> tuple:
        return self.kind, self.rotations, self.origins, self.size


@njit(cache=True)
def primitive_sd(kind, R, t, size, o, x, y, z):
    """Exact signed distance of the point (x, y, z) to obstacle o of a :class:`Primitives` (compiled)."""
    dx, dy, dz = x - t[o, 0], y - t[o, 1], z - t[o, 2]
    px = R[o, 0, 0] * dx + R[o, 1, 0] * dy + R[o, 2, 0] * dz  # in the obstacle frame: Rᵀ (p − t)
    py = R[o, 0, 1] * dx + R[o, 1, 1] * dy + R[o, 2, 1] * dz
    pz = R[o, 0, 2] * dx + R[o, 1, 2] * dy + R[o, 2, 2] * dz
    if kind[o] == 0:
        return box_sd(px, py, pz, 0.5 * size[o, 0], 0.5 * size[o, 1], 0.5 * size[o, 2])
    if kind[o] == 1:  # the 2-D box SDF in (radial distance, axial coordinate)
        qr, qz = math.sqrt(px * px + py * py) - size[o, 0], abs(pz) - 0.5 * size[o, 1]
        ur, uz = max(qr, 0.0), max(qz, 0.0)
        return math.sqrt(ur * ur + uz * uz) + min(max(qr, qz), 0.0)
    return math.sqrt(px * px + py * py + pz * pz) - size[o, 0]


@njit(cache=True)
def _point_sd_into(P, kind, R, t, size, out):
    for i in range(P.shape[0]):
        for o in range(len(kind)):
            out[i, o] = primitive_sd(kind, R, t, size, o, P[i, 0], P[i, 1], P[i, 2])


def point_signed_distance(points: np.ndarray, obstacles) -> np.ndarray:
    """Exact signed distance from points (..., 3) to each convex obstacle (box, cylinder, sphere): (..., O).

    A sphere of radius r at c is at exactly ``point_signed_distance(c) - r`` from a convex body,
    penetration included. ``obstacles``: scene obstacles or their :class:`Primitives`.
    """
    packed = obstacles if isinstance(obstacles, Primitives) else Primitives.of(obstacles)
    points = np.asarray(points, dtype=float)
    flat = np.ascontiguousarray(points.reshape(-1, 3))
    out = np.empty((len(flat), len(packed.kind)))
    _point_sd_into(flat, *packed.args(), out)
    return out.reshape(points.shape[:-1] + (len(packed.kind),))


@njit(cache=True)
def smallest_self_gaps(C, pi, pj, radii):  # pragma: no cover
    """(M,): at each configuration's sphere centres C (M,S,3), the smallest gap |c_i − c_j| − r_i − r_j
    over the self pairs (pi, pj) — one pass, no (M,P,3) temporaries (a dense path has ~10⁵ of them)."""
    out = np.full(C.shape[0], np.inf)
    for m in range(C.shape[0]):
        for p in range(len(pi)):
            i, j = pi[p], pj[p]
            dx, dy, dz = C[m, i, 0] - C[m, j, 0], C[m, i, 1] - C[m, j, 1], C[m, i, 2] - C[m, j, 2]
            out[m] = min(out[m], np.sqrt(dx * dx + dy * dy + dz * dz) - radii[i] - radii[j])
    return out


def path_clearance(
    robot: Robot, Q, boxes: Boxes, max_joint_step: float = 0.02, max_point_step: float = 0.01
) -> tuple[np.ndarray, np.ndarray]:
    """Per path segment: the smallest SWEPT sphere–box signed distance and the smallest self
    distance over the segment's dense sub-steps, (T,) each.

    Each sub-step is checked as the capsule swept between its ends, so a wall thinner than the
    step cannot be jumped; self distances are checked at every sub-step configuration.
    The exact swept distance is computed only for pairs that could lower a segment's minimum:
    the box SDF is 1-Lipschitz, so a capsule of length L is at least min(sd(c0), sd(c1)) - L/2
    from a box, and a pair whose bound exceeds the segment's smallest end-point distance cannot
    be the minimum.
    """
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    T = len(Q) - 1
    Qd, Cd, seg = densify(robot, Q, max_joint_step, max_point_step)
    M, S = Cd.shape[:2]
    obstacle = np.full(T, np.inf)
    if len(boxes) and T:
        D = (
            box_sd_values(boxes.to_local(Cd.reshape(-1, 3)), boxes.half).reshape(M, S, -1)
            - robot.sphere_radii[None, :, None]
        )
        ends = np.minimum(D[:-1], D[1:])  # (M-1,S,B)
        np.minimum.at(obstacle, seg, ends.reshape(M - 1, -1).min(axis=1))
        half_len = np.linalg.norm(Cd[1:] - Cd[:-1], axis=2)[..., None] / 2  # (M-1,S,1)
        k, sph, box = np.nonzero(ends - half_len <= obstacle[seg][:, None, None])
        if len(k):
            sd, _, _ = swept_pairs_sd(Cd[k, sph], Cd[k + 1, sph], robot.sphere_radii[sph], boxes, box)
            np.minimum.at(obstacle, seg[k], sd)
    self_d = np.full(T, np.inf)
    if T and len(robot.self_pairs):
        # Robot.self_distances from the centres already at hand (no second FK pass), compiled
        sc = smallest_self_gaps(Cd, robot.self_pairs[:, 0], robot.self_pairs[:, 1], robot.sphere_radii)
        # a sub-step transition covers its two end configurations
        np.minimum.at(self_d, seg, np.minimum(sc[:-1], sc[1:]))
    return obstacle, self_d


def path_is_free(
    robot: Robot, Q, boxes: Boxes, margin: float = 0.0, max_joint_step: float = 0.02, max_point_step: float = 0.01
) -> tuple[bool, np.ndarray]:
    """Dense path validation: (ok, per-segment smallest obstacle signed distance (T,)).

    ok: every segment keeps ``margin`` from every box (swept check) and no sub-step is in
    self-collision (self distance < 0).
    """
    obstacle, self_d = path_clearance(robot, Q, boxes, max_joint_step, max_point_step)
    ok = bool(np.all(obstacle >= margin) and np.all(self_d >= 0.0))
    return ok, obstacle
