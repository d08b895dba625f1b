"""The terms of eq. (1) as composable objects, the shape of TrajOpt's own problem description (and
tesseract's): each term has a name, is a cost or a constraint, applies at some timesteps with a
coefficient, and returns its linearisation at a trajectory as ONE batched block of rows, so a term
costs one vectorised call however many pairs or timesteps it covers.

Two shapes of term:

- :class:`QuadraticCost`: exact in the free waypoints z = (x_1 … x_{T-1}), value(X) = const + bᵀz +
  zᵀHz; it enters the QP as is. (1a) is :class:`JointVelocityCost`; the guided plan's pull toward
  its initial trajectory is :class:`ReferenceCost`.
- :class:`Term`: non-convex, linearised at x̄ into rows value + Σ g·Δx_t (:class:`Rows`), each row
  a hinge max(0, ·) (inequality, violated when positive) or an absolute value |·| (equality),
  times the term's ``coeff``; a constraint's rows are further multiplied by the SQP's penalty μ.
  (1d) is :class:`BoxCollision` at the waypoints and :class:`SweptBoxCollision` between them,
  plus :class:`SelfCollision`; (1e) is :class:`PosePosition` and :class:`PoseOrientation`;
  :class:`JointLimits` reports the limits the QP's bounds enforce.

A new term is a new class (see :class:`JointVelocityLimit`), added to the list
:func:`eq1_terms` builds (``TrajOpt.terms``); nothing else changes. What several terms need at
one trajectory (sphere centres and Jacobians, end-effector poses, sphere–box distances) is
computed once per trajectory through :class:`Point`.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

import numpy as np
import pinocchio as pin
import scipy.sparse as sp

from blind_cli.collision import sphere_box_pairs_sd, swept_pairs_sd
from blind_cli.contracts import Guidance, PlanningProblem

if TYPE_CHECKING:  # pragma: no cover
    from blind_cli.collision import Boxes
    from blind_cli.planners.trajopt.planner import TrajOpt

KINDS = ("collision", "swept_collision", "self_collision", "pose_position", "pose_orientation", "joint_limits")


@dataclass
class Timer:
    """Seconds spent per part of one plan (PlanResult.timings)."""

    qp: float = 0.0
    collision: float = 0.0
    fk: float = 0.0
    start: float = field(default_factory=time.perf_counter)

    def totals(self) -> dict[str, float]:
        total = time.perf_counter() - self.start
        return {"total": total, "qp": self.qp, "collision": self.collision, "fk": self.fk,
                "other": max(total - self.qp - self.collision - self.fk, 0.0)}


class Point:
    """One trajectory X (T+1,d) under evaluation, and what several terms need at it, computed once."""

    def __init__(self, X: np.ndarray, robot, timer: Timer):
        self.X, self.robot, self.timer = X, robot, timer
        self._memo: dict = {}

    def memo(self, key, compute: Callable):
        """``compute()`` the first time ``key`` is asked for at this trajectory, the same value after."""
        if key not in self._memo:
            self._memo[key] = compute()
        return self._memo[key]

    def spheres(self) -> tuple[np.ndarray, np.ndarray]:
        """Collision-sphere centres (T+1,S,3) and their Jacobians (T+1,S,3,d) at every waypoint."""
        def compute():
            tic = time.perf_counter()
            out = self.robot.sphere_centers_and_jacobians(self.X)
            self.timer.fk += time.perf_counter() - tic
            return out
        return self.memo("spheres", compute)

    def end_effector(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """End-effector poses (K,4,4) and Jacobians (K,6,d) [v; ω] (world-aligned) at waypoints t."""
        def compute():
            tic = time.perf_counter()
            Q = self.X[t]
            F = self.robot.fk_many(Q)
            Jee = np.array([self.robot.jacobian(q) for q in Q])  # K is small
            self.timer.fk += time.perf_counter() - tic
            return F, Jee
        return self.memo(("end_effector", t.tobytes()), compute)


@dataclass
class Rows:
    """A term linearised at x̄: m rows value + Σ_parts gradient·Δx_t over the waypoint steps Δ.

    ``parts`` is a list of (t (m,), gradient (m,d)): one part for a row that involves one waypoint,
    two for a swept sphere (t and t+1). Gradients at the fixed ends x_0, x_T are dropped when the
    rows are assembled. ``violation`` is the term's largest violation (constraints; 0 for costs).
    """

    values: np.ndarray
    parts: list[tuple[np.ndarray, np.ndarray]]
    violation: float = 0.0

    @classmethod
    def empty(cls, d: int, violation: float = 0.0) -> Rows:
        return cls(np.zeros(0), [(np.zeros(0, dtype=int), np.zeros((0, d)))], violation)


class Term:
    """A non-convex term of the problem: its rows at a trajectory (:meth:`rows`).

    ``penalty``: "hinge" (an inequality, violated where a row is positive) or "abs" (an equality).
    ``constraint``: True for a constraint of eq. (1) (its rows weighted ×μ by the SQP and its
    violation reported in ``PlanResult.violations``), False for a cost. ``coeff``: the rows' weight.
    ``timing``: the :class:`Timer` field its evaluation counts toward (None: "other").
    ``second_order``: an equality at single waypoints whose residual the SQP corrects after a step
    (``TrajOpt.Options.pose_correction``).
    """

    name: str = ""
    penalty: Literal["hinge", "abs"] = "hinge"
    constraint: bool = True
    coeff: float = 1.0
    timing: str | None = None
    second_order: bool = False

    def rows(self, point: Point) -> Rows:
        raise NotImplementedError


class QuadraticCost:
    """An exact quadratic cost of the free waypoints z: value(X) = const + bᵀz + zᵀHz."""

    name: str = ""

    def value(self, X: np.ndarray) -> float:
        raise NotImplementedError

    def hessian(self) -> sp.csc_matrix:
        """H (n,n) over z, n = (T−1)·d."""
        raise NotImplementedError

    def add_linear(self, grad: np.ndarray, X: np.ndarray) -> None:
        """grad += b (the part of the gradient 2Hz̄ + b that does not depend on z)."""
        raise NotImplementedError


# ---------------------------------------------------------------------------------------- costs


def path_cost(X: np.ndarray) -> float:
    """Eq. (1a): Σ_t ‖x_{t+1} − x_t‖²."""
    return float(np.sum(np.diff(X, axis=0) ** 2))


def smoothness_hessian(T: int, d: int) -> sp.csc_matrix:
    """H with (1a) = const + gᵀΔ + ΔᵀHΔ over the free waypoints x_1 … x_{T-1} (x_0, x_T fixed)."""
    n = T - 1
    tri = sp.diags([2.0 * np.ones(n), -np.ones(n - 1), -np.ones(n - 1)], [0, 1, -1])
    return sp.kron(tri, sp.identity(d), format="csc")


class JointVelocityCost(QuadraticCost):
    """Eq. (1a), Σ_t ‖x_{t+1} − x_t‖² (TrajOpt's JointVelCost with coefficient 1)."""

    name = "joint_velocity"

    def __init__(self, T: int, d: int):
        self.T, self.d = T, d

    def value(self, X: np.ndarray) -> float:
        return path_cost(X)

    def hessian(self) -> sp.csc_matrix:
        return smoothness_hessian(self.T, self.d)

    def add_linear(self, grad: np.ndarray, X: np.ndarray) -> None:
        grad[: self.d] -= 2.0 * X[0]  # the fixed ends enter (1a) linearly
        grad[-self.d:] -= 2.0 * X[self.T]


class ReferenceCost(QuadraticCost):
    """``weight`` · Σ_t ‖x_t − x̄_t‖² over the free waypoints, toward a reference trajectory x̄
    (the guided initial trajectory through the vertices' demonstrated configurations)."""

    name = "reference"

    def __init__(self, reference: np.ndarray, weight: float):
        self.reference, self.weight = reference, float(weight)
        self.T = len(reference) - 1

    def value(self, X: np.ndarray) -> float:
        T = self.T
        return self.weight * float(np.sum((X[1:T] - self.reference[1:T]) ** 2))

    def hessian(self) -> sp.csc_matrix:
        return self.weight * sp.identity((self.T - 1) * self.reference.shape[1], format="csc")

    def add_linear(self, grad: np.ndarray, X: np.ndarray) -> None:
        grad -= 2.0 * self.weight * self.reference[1:self.T].ravel()


# ---------------------------------------------------------------------------------- constraints


def log3(R: np.ndarray) -> np.ndarray:
    """Rotation vectors of a stack of rotations (K,3,3) → (K,3); exact also near θ = π."""
    return np.array([pin.log3(r) for r in R]).reshape(len(R), 3)


def jlog3(R: np.ndarray) -> np.ndarray:
    """d log3(R·exp(δ)) / dδ for a stack of rotations (K,3,3) → (K,3,3)."""
    return np.array([pin.Jlog3(r) for r in R]).reshape(len(R), 3, 3)


def distances(points: np.ndarray, centers: np.ndarray) -> np.ndarray:
    """|p − c| for points (...,3) × centres (B,3) → (...,B), as √(|p|² − 2p·c + |c|²) (one matmul)."""
    sq = np.einsum("...k,...k->...", points, points)[..., None] - 2.0 * points @ centers.T + np.einsum("bk,bk->b", centers, centers)
    return np.sqrt(np.maximum(sq, 0.0))


@dataclass(frozen=True)
class SphereBoxes:
    """Robot spheres against the sensed map's boxes; what :class:`BoxCollision` and
    :class:`SweptBoxCollision` share, and its signed distances computed once per trajectory."""

    boxes: Boxes
    radii: np.ndarray  # (S,)
    safe_distance: float  # d_s
    near: float  # d_s + check distance: pairs farther than this do not enter the QP

    @property
    def n_boxes(self) -> int:
        return len(np.asarray(self.boxes.centers))

    def signed_distances(self, point: Point):
        """sd (T+1,S,B), exact where the broadphase bound is within ``near``, the bound elsewhere;
        and the (t, i, b) of the exact pairs with their sd and normals."""
        def compute():
            C, _ = point.spheres()
            # broadphase: |c − centre| − circumradius − r bounds sd from below; only pairs whose
            # bound is within the check distance get the exact distance, the rest keep the bound
            # (enough for every use: they are farther than anything that matters)
            circumradius = np.linalg.norm(np.asarray(self.boxes.half).reshape(-1, 3), axis=1)
            sd = distances(C, self.boxes.centers) - circumradius - self.radii[:, None]  # (T+1,S,B)
            t, i, b = np.nonzero(sd < self.near)
            exact, normal = sphere_box_pairs_sd(C[t, i], self.radii[i], self.boxes, b)
            sd[t, i, b] = exact
            return sd, t, i, b, exact, normal
        return point.memo(("sphere_boxes", id(self)), compute)


class SphereBoxTerm(Term):
    """A term of the robot's spheres against the sensed map's boxes (no rows without boxes)."""

    timing = "collision"

    def __init__(self, shared: SphereBoxes, T: int, d: int, coeff: float = 1.0):
        self.shared, self.T, self.d, self.coeff = shared, T, d, float(coeff)

    def rows(self, point: Point) -> Rows:
        return self.box_rows(point) if self.shared.n_boxes else Rows.empty(self.d)

    def box_rows(self, point: Point) -> Rows:
        raise NotImplementedError


class BoxCollision(SphereBoxTerm):
    """(1d) at the free waypoints: sd(sphere i at x_t, box j) ≥ d_s, hinge d_s − sd."""

    name = "collision"

    def box_rows(self, point: Point) -> Rows:
        T, ds, near = self.T, self.shared.safe_distance, self.shared.near
        _, J = point.spheres()
        sd, t, i, b, exact, normal = self.shared.signed_distances(point)
        free = (t > 0) & (t < T) & (exact < near)
        t, i, b, normal = t[free], i[free], b[free], normal[free]
        g = np.einsum("mk,mkd->md", normal, J[t, i])
        return Rows(ds - sd[t, i, b], [(t, -g)], max(0.0, ds - float(sd[1:T].min(initial=np.inf))))


class SweptBoxCollision(SphereBoxTerm):
    """(1d) between waypoints (TrajOpt's continuous collision): each sphere swept from x_t to x_{t+1}
    (a capsule, the convex hull of the sphere at t and t+1) against each box; linearised
    sd ≈ sd₀ + (1−s) nᵀJ_t Δx_t + s nᵀJ_{t+1} Δx_{t+1}."""

    name = "swept_collision"

    def box_rows(self, point: Point) -> Rows:
        T, ds, near, radii = self.T, self.shared.safe_distance, self.shared.near, self.shared.radii
        C, J = point.spheres()
        sd = self.shared.signed_distances(point)[0]
        # a capsule touching a fixed end can be no safer than that end already is
        thr = np.full((T, len(radii), self.shared.n_boxes), ds)
        thr[0] = np.minimum(thr[0], sd[0])
        thr[-1] = np.minimum(thr[-1], sd[T])
        # sd is 1-Lipschitz, so sd(capsule) >= (sd_t + sd_{t+1} - |c_{t+1} - c_t|) / 2:
        # only pairs whose bound is within the check distance need the exact swept distance
        step = np.sqrt(np.einsum("tsk,tsk->ts", dc := C[1:] - C[:-1], dc))[..., None]
        bound = 0.5 * (sd[:-1] + sd[1:] - step)
        t, i, b = np.nonzero(bound - thr < near - ds)
        sw, s, n_tib = swept_pairs_sd(C[t, i], C[t + 1, i], radii[i], self.shared.boxes, b)
        thr = thr[t, i, b]
        close = sw - thr < near - ds
        t, i, sw, s, n_tib, thr = t[close], i[close], sw[close], s[close, None], n_tib[close], thr[close]
        g0 = (1.0 - s) * np.einsum("mk,mkd->md", n_tib, J[t, i])
        g1 = s * np.einsum("mk,mkd->md", n_tib, J[t + 1, i])
        return Rows(thr - sw, [(t, -g0), (t + 1, -g1)], max(0.0, float((thr - sw).max(initial=0.0))))


class SelfCollision(Term):
    """Self-collision between sphere pairs at the free waypoints, |c_i − c_j| − r_i − r_j ≥ d_self;
    a pair already closer at the start or goal is asked for no more than it has there."""

    name = "self_collision"

    def __init__(self, pairs: np.ndarray, radii: np.ndarray, threshold: np.ndarray, check_distance: float,
                 T: int, d: int, coeff: float = 1.0):
        self.pairs, self.radii, self.threshold = pairs, radii, threshold
        self.check_distance, self.T, self.d, self.coeff = float(check_distance), T, d, float(coeff)

    def rows(self, point: Point) -> Rows:
        if not len(self.pairs):
            return Rows.empty(self.d)
        T = self.T
        C, J = point.spheres()
        pi, pj = self.pairs[:, 0], self.pairs[:, 1]
        diff = C[1:T, pi] - C[1:T, pj]  # (T-1,P,3)
        dist = np.sqrt(np.einsum("tpk,tpk->tp", diff, diff))
        dsd = dist - self.radii[pi] - self.radii[pj] - self.threshold  # ≥ 0 required
        t, p = np.nonzero(dsd < self.check_distance)
        nvec = diff[t, p] / np.maximum(dist[t, p], 1e-12)[:, None]
        t = t + 1
        g = np.einsum("mk,mkd->md", nvec, J[t, pi[p]] - J[t, pj[p]])
        return Rows(-dsd[t - 1, p], [(t, -g)], max(0.0, -float(dsd.min(initial=np.inf))))


class PosePosition(Term):
    """(1e), position part: p(x_τ) − p_k = 0 at the guidance waypoints τ (ℓ1 rows, 3 per pose)."""

    name = "pose_position"
    penalty = "abs"
    second_order = True

    def __init__(self, timesteps: np.ndarray, targets: np.ndarray, d: int, coeff: float = 1.0):
        self.timesteps, self.targets, self.d, self.coeff = timesteps, targets, d, float(coeff)

    def rows(self, point: Point) -> Rows:
        F, Jee = point.end_effector(self.timesteps)
        ep = F[:, :3, 3] - self.targets[:, :3, 3]
        K = len(self.timesteps)
        return Rows(ep.ravel(), [(np.repeat(self.timesteps, 3), Jee[:, :3].reshape(3 * K, self.d))],
                    float(np.linalg.norm(ep, axis=1).max()))


class PoseOrientation(Term):
    """(1e), orientation part: log3(R_kᵀ R(x_τ)) = 0 at the guidance waypoints, ``weight`` metres
    per radian (ℓ1 rows, 3 per pose; the violation is reported in radians)."""

    name = "pose_orientation"
    penalty = "abs"
    second_order = True

    def __init__(self, timesteps: np.ndarray, targets: np.ndarray, d: int, weight: float = 1.0, coeff: float = 1.0):
        self.timesteps, self.targets, self.d = timesteps, targets, d
        self.weight, self.coeff = float(weight), float(coeff)

    def rows(self, point: Point) -> Rows:
        F, Jee = point.end_effector(self.timesteps)
        # Ṙ = [ω]×R gives d/dt log3(R_kᵀR) = Jlog3(R_kᵀR) Rᵀ ω
        E = np.einsum("kji,kjl->kil", self.targets[:, :3, :3], F[:, :3, :3])
        Jr = np.einsum("kab,kcb,kcd->kad", jlog3(E), F[:, :3, :3], Jee[:, 3:])
        er = log3(E)
        K, w = len(self.timesteps), self.weight
        return Rows(w * er.ravel(), [(np.repeat(self.timesteps, 3), w * Jr.reshape(3 * K, self.d))],
                    float(np.linalg.norm(er, axis=1).max()))


class JointLimits(Term):
    """lower ≤ x_t ≤ upper: enforced exactly by the QP's variable bounds, so no rows; the term
    reports the violation (of the ends, which the bounds do not move)."""

    name = "joint_limits"

    def __init__(self, lower: np.ndarray, upper: np.ndarray, d: int):
        self.lower, self.upper, self.d = lower, upper, d

    def rows(self, point: Point) -> Rows:
        X = point.X
        return Rows.empty(self.d, float(max(0.0, (self.lower - X).max(), (X - self.upper).max())))


class JointVelocityLimit(Term):
    """|x_{t+1,j} − x_{t,j}| ≤ ``limit`` for every segment t and joint j (a joint-velocity limit at
    a fixed time step): two hinge rows per segment and joint, ±(x_{t+1,j} − x_{t,j}) − limit.
    Not part of eq. (1); a planner adds it to :meth:`TrajOpt.terms` (linear, so exact)."""

    name = "joint_velocity_limit"

    def __init__(self, limit: float | np.ndarray, T: int, d: int, coeff: float = 1.0):
        self.limit = np.broadcast_to(np.asarray(limit, dtype=float), (d,))
        self.T, self.d, self.coeff = T, d, float(coeff)

    def rows(self, point: Point) -> Rows:
        T, d = self.T, self.d
        step = np.diff(point.X, axis=0)  # (T,d)
        values = np.concatenate([(step - self.limit).ravel(), (-step - self.limit).ravel()])
        t = np.tile(np.repeat(np.arange(T), d), 2)
        unit = np.tile(np.eye(d), (T, 1))  # row (t, j) has gradient e_j
        g = np.concatenate([unit, -unit])
        return Rows(values, [(t + 1, g), (t, -g)], max(0.0, float(values.max(initial=0.0))))


def eq1_terms(problem: PlanningProblem, guidance: Guidance | None, options: TrajOpt.Options,
              reference: np.ndarray | None = None) -> tuple[list[QuadraticCost], list[Term]]:
    """The costs and constraints of eq. (1) for one problem (and guidance) with ``options``: (1a)
    and, guided with ``reference_weight``, the pull toward ``reference``; (1d) at and between the
    waypoints and between the robot's own spheres; (1e) at the inner guidance waypoints (x_0 and
    x_T are fixed by (1b), (1c)); the joint limits."""
    robot = problem.robot
    T, d = problem.waypoints - 1, robot.dof
    costs: list[QuadraticCost] = [JointVelocityCost(T, d)]
    if guidance is not None and options.reference_weight > 0 and reference is not None:
        costs.append(ReferenceCost(reference, options.reference_weight))
    radii = np.asarray(robot.sphere_radii, dtype=float)
    ds = float(problem.safe_distance)
    shared = SphereBoxes(problem.sensed.boxes, radii, ds, ds + float(options.check_distance))
    terms: list[Term] = [BoxCollision(shared, T, d, options.collision_coeff)]
    if options.swept:
        terms.append(SweptBoxCollision(shared, T, d, options.collision_coeff))
    pairs = np.asarray(robot.self_pairs, dtype=int).reshape(-1, 2)
    # a pair already closer at the start or goal cannot be asked to be farther next to it
    ends = robot.self_distances(np.stack([problem.start, problem.goal])) if len(pairs) else np.zeros((2, 0))
    threshold = np.minimum(float(options.self_safe_distance), ends.min(axis=0))
    terms.append(SelfCollision(pairs, radii, threshold, options.check_distance, T, d, options.collision_coeff))
    if guidance is not None:
        tau = np.asarray(guidance.timesteps, dtype=int)
        inner = (tau > 0) & (tau < T)
        tau, targets = tau[inner], np.asarray(guidance.poses, dtype=float)[inner]
        if len(tau):
            terms.append(PosePosition(tau, targets, d, options.pose_coeff))
            if not options.position_only:
                terms.append(PoseOrientation(tau, targets, d, options.orientation_weight, options.pose_coeff))
    terms.append(JointLimits(np.asarray(robot.lower, dtype=float), np.asarray(robot.upper, dtype=float), d))
    return costs, terms
