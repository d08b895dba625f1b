"""The emulated human of the paper (Sec. IV): a collision checker that sees the full TRUE scene.

"A segment is the volume swept by the robot between two consecutive configurations of the
discretized trajectory" (Sec. III). The oracle checks exactly that volume, never only the
waypoints: every segment is subdivided until no joint moves more than ``max_joint_step`` and
no collision-sphere centre (nor the end effector) more than ``max_point_step`` per sub-step, and
between two sub-steps each robot sphere is checked SWEPT, as the capsule from its centre at one
sub-step to its centre at the next. A wall thinner than a segment cannot be jumped.

The distances to the scene come from coal (exact GJK/EPA on the true primitives: box, cylinder,
sphere), independently of the distances the planner uses (:mod:`blind_cli.validity`).
Far pairs are culled first with exact bounds (compiled point distances to the primitives), so coal
is called only on the pairs that can hold a segment's minimum. Self-collision is sphere against sphere, in closed form.

This class is part of the public plugin API: third-party critics (e.g. ``blind-noisy-critic``)
build on :class:`Oracle`, :class:`Oracle.Options`, :meth:`Oracle.review` and
:meth:`Oracle.clearances`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import coal
import numpy as np
from numba import njit
from pydantic import BaseModel, ConfigDict, Field

from blind_cli import validity
from blind_cli.collision import Primitives, primitive_sd
from blind_cli.contracts import Critique, Guidance, Problem
from blind_cli.errors import BlindError
from blind_cli.substeps import substeps


@dataclass(frozen=True)
class Clearances:
    """Per trajectory segment (T,): smallest signed distance to the true scene and between links."""

    scene: np.ndarray  # (T,) min over the swept volume of sd(robot sphere, true obstacle)
    self: np.ndarray  # (T,) min over the sweep of |c_i - c_j| - r_i - r_j over robot.self_pairs
    substeps: np.ndarray  # (T,) sub-steps each segment was cut into


@dataclass(frozen=True)
class Subdivision:
    """A trajectory cut into sub-steps: configurations, their segment, and the intervals between."""

    configurations: np.ndarray  # (N, d)
    centers: np.ndarray  # (N, S, 3) sphere centres at each sub-step
    segment: np.ndarray  # (N,) trajectory segment of each sub-step
    first: np.ndarray  # (M,) index of the sub-step opening each interval (the next one closes it)
    counts: np.ndarray  # (T,) intervals per segment


def subdivide(
    robot, trajectory: np.ndarray, max_joint_step: float, max_point_step: float, max_rounds: int = 4
) -> Subdivision:
    """Cut every segment into equal sub-steps: no joint moves more than ``max_joint_step`` and no
    sphere centre or end effector more than ``max_point_step`` from one sub-step to the next.

    The joint bound and the chords between waypoints give a first count; the point bound is then
    measured on the sub-steps themselves (an arc is longer than its chord) and the count raised
    where it fails, at most ``max_rounds`` times.
    """
    Q = np.asarray(trajectory, dtype=float)
    dq = np.abs(np.diff(Q, axis=0)).max(axis=1)
    ends = np.concatenate([robot.sphere_centers(Q), robot.fk_many(Q)[:, None, :3, 3]], axis=1)
    chord = np.linalg.norm(np.diff(ends, axis=0), axis=2).max(axis=1)  # a first guess of the point motion
    counts = np.maximum(1, np.ceil(np.maximum(dq / max_joint_step, chord / max_point_step) - 1e-9)).astype(int)
    for _ in range(max_rounds):
        sub = _cut(robot, Q, counts)
        points = np.concatenate([sub.centers, robot.fk_many(sub.configurations)[:, None, :3, 3]], axis=1)
        step = np.linalg.norm(points[sub.first + 1] - points[sub.first], axis=2).max(axis=1)  # (M,)
        worst = np.zeros(len(counts))
        np.maximum.at(worst, sub.segment[sub.first], step)
        if np.all(worst <= max_point_step):
            return sub
        counts = np.where(worst > max_point_step, np.ceil(counts * worst / max_point_step * 1.05), counts).astype(int)
    return _cut(robot, Q, counts)


def _cut(robot, Q: np.ndarray, counts: np.ndarray) -> Subdivision:
    configurations, segment, k = substeps(Q, counts, ends=True)
    first = np.flatnonzero(k < counts[segment])
    return Subdivision(configurations, robot.sphere_centers(configurations), segment, first, counts)


def obstacle_geometry(obstacle) -> tuple[coal.ShapeBase, coal.Transform3s]:
    """The coal primitive of a true obstacle (``size``: box full lengths, cylinder (r, length), sphere (r,))."""
    size = obstacle.size
    if obstacle.type == "box":
        shape = coal.Box(float(size[0]), float(size[1]), float(size[2]))
    elif obstacle.type == "cylinder":
        shape = coal.Cylinder(float(size[0]), float(size[1]))
    elif obstacle.type == "sphere":
        shape = coal.Sphere(float(size[0]))
    else:
        raise BlindError(
            f"obstacle {obstacle.name!r}: unknown type {obstacle.type!r} (expected box, cylinder or sphere)"
        )
    pose = np.asarray(obstacle.pose, dtype=float)
    return shape, coal.Transform3s(pose[:3, :3].copy(), pose[:3, 3].copy())


def _frames_along(u: np.ndarray) -> np.ndarray:
    """Rotations (n, 3, 3) whose z axis is the unit vector u (n, 3): coal's capsules lie along z."""
    helper = np.where(np.abs(u[:, [0]]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    x = np.cross(helper, u)
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    return np.stack([x, np.cross(u, x), u], axis=2)


@njit(cache=True)
def _bounds(C, first, seg, radii, T, kind, R, t, size):
    """The cull's bounds (compiled): per segment the smallest upper bound U_t = min d_p(c0) − r,
    and per interval, sphere and obstacle the lower bound d_p(mid) − |c1 − c0|/2 − r, (M, S, O)."""
    M, S, n_obstacles = len(first), C.shape[1], len(kind)
    best = np.full(T, np.inf)
    lower = np.empty((M, S, n_obstacles))
    for i in range(M):
        a = first[i]
        for s in range(S):
            x0, y0, z0 = C[a, s, 0], C[a, s, 1], C[a, s, 2]
            x1, y1, z1 = C[a + 1, s, 0], C[a + 1, s, 1], C[a + 1, s, 2]
            half = 0.5 * math.sqrt((x1 - x0) ** 2 + (y1 - y0) ** 2 + (z1 - z0) ** 2)
            for o in range(n_obstacles):
                upper = primitive_sd(kind, R, t, size, o, x0, y0, z0) - radii[s]  # c1 is the next interval's c0
                if upper < best[seg[i]]:
                    best[seg[i]] = upper
                mid = primitive_sd(kind, R, t, size, o, 0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.5 * (z0 + z1))
                lower[i, s, o] = mid - half - radii[s]
    return best, lower


def swept_scene_clearance(sub: Subdivision, radii: np.ndarray, obstacles) -> np.ndarray:
    """Per segment, the smallest signed distance between a swept robot sphere and a true obstacle.

    Between sub-steps sphere s sweeps the capsule from c_s(k) to c_s(k+1), radius r_s. With
    d_p(x) the signed distance of a point to an obstacle, exact bounds on the capsule's
    distance are  d_p(mid) − (|c1 − c0|/2 + r) ≤ sd ≤ d_p(c0) − r.  Let U_t be the smallest upper
    bound in segment t: a pair whose lower bound exceeds U_t cannot hold the minimum, so coal
    runs only on the rest, and the minimum it returns is exact.
    """
    T = len(sub.counts)
    if not obstacles:
        return np.full(T, np.inf)
    seg = sub.segment[sub.first]
    best, lower = _bounds(sub.centers, sub.first, seg, radii, T, *Primitives.of(obstacles).args())
    m, s, o = np.nonzero(lower <= best[seg][:, None, None] + 1e-9)
    c0, c1 = sub.centers[sub.first], sub.centers[sub.first + 1]  # (M, S, 3)

    shapes = [obstacle_geometry(ob) for ob in obstacles]
    a, b = c0[m, s], c1[m, s]
    length = np.linalg.norm(b - a, axis=1)
    moving = length > 1e-9
    u = np.where(moving[:, None], (b - a) / np.maximum(length, 1e-12)[:, None], [[0.0, 0.0, 1.0]])
    rotations = _frames_along(u)
    centres = 0.5 * (a + b)
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    exact = np.empty(len(m))
    for i in range(len(m)):  # only the pairs that survived the cull
        shape = coal.Capsule(float(radii[s[i]]), float(length[i])) if moving[i] else coal.Sphere(float(radii[s[i]]))
        geometry, pose = shapes[o[i]]
        res.clear()
        exact[i] = coal.distance(shape, coal.Transform3s(rotations[i], centres[i]), geometry, pose, req, res)
    clearance = np.full(T, np.inf)
    np.minimum.at(clearance, seg[m], exact)
    return clearance


def swept_self_clearance(sub: Subdivision, robot) -> np.ndarray:
    """Per segment, min over the sweep of |c_i − c_j| − r_i − r_j for the robot's self pairs.

    Between sub-steps both centres move linearly, so their difference e(τ) = e0 + τ(e1 − e0) does
    too and its smallest norm over τ ∈ [0, 1] is closed-form (τ* = clip(−e0·Δ/|Δ|², 0, 1));
    compiled, with a broad phase over the robot's bodies (:func:`blind_cli.validity.swept_self_clearance`).
    """
    return validity.swept_self_clearance(robot, sub.centers, sub.first, sub.segment[sub.first], len(sub.counts))


class Oracle:
    """The paper's emulated human: labels each swept segment by its clearance in the TRUE scene.

    A segment is bad if its clearance to the true scene is below ``safety_margin`` (a scenario's
    ``critic.safety_margin``) or two robot links come closer than ``self_margin``; the trajectory is accepted iff no segment
    is bad. ``Critique.clearance`` is the smaller of the two clearances of each segment.
    """

    class Options(BaseModel):
        model_config = ConfigDict(extra="forbid", frozen=True)

        max_joint_step: float = Field(
            default=0.02, gt=0, description="largest joint motion (rad or m) between checked sub-steps"
        )
        max_point_step: float = Field(
            default=0.01,
            gt=0,
            description="largest motion of a sphere centre or the end effector between sub-steps (m)",
        )
        self_collision: bool = Field(default=True, description="also label segments where the robot hits itself")
        self_margin: float = Field(
            default=0.0, ge=0, description="link-to-link clearance below which a segment is bad (m)"
        )
        safety_margin: float = Field(
            default=0.0,
            ge=0,
            description="clearance to the true scene below which a segment is bad (m); "
            "a scenario's critic.safety_margin",
        )

    def __init__(self, options: Oracle.Options | None = None):
        self.options = options if options is not None else Oracle.Options()

    def clearances(self, problem: Problem, trajectory: np.ndarray) -> Clearances:
        """Swept clearances of each segment t → t+1 against the true scene and the robot itself."""
        robot = problem.robot
        Q = _check_trajectory(trajectory, robot.dof)
        sub = subdivide(robot, Q, self.options.max_joint_step, self.options.max_point_step)
        radii = np.asarray(robot.sphere_radii, dtype=float)
        scene = swept_scene_clearance(sub, radii, tuple(problem.scene.obstacles))
        own = swept_self_clearance(sub, robot) if self.options.self_collision else np.full(len(scene), np.inf)
        return Clearances(scene, own, sub.counts)

    def review(self, problem: Problem, trajectory: np.ndarray, guidance: Guidance | None = None) -> Critique:
        """Label every segment (True = good); accept iff all are good. ``guidance`` is not needed."""
        c = self.clearances(problem, trajectory)
        good = (c.scene >= self.options.safety_margin) & (c.self >= self.options.self_margin)
        return Critique(accepted=bool(good.all()), segment_labels=good, clearance=np.minimum(c.scene, c.self))


def _check_trajectory(trajectory, dof: int) -> np.ndarray:
    Q = np.asarray(trajectory, dtype=float)
    if Q.ndim != 2 or Q.shape[1] != dof or len(Q) < 2:
        raise BlindError(f"trajectory: expected shape (T+1, {dof}) with T >= 1, got {Q.shape}")
    if not np.all(np.isfinite(Q)):
        raise BlindError("trajectory: contains NaN or infinite joint values")
    return Q
