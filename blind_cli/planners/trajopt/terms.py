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
from numba import njit

from blind_cli.box_distance import swept_pair_into
from blind_cli.collision import box_arrays, sphere_box_pairs_sd
from blind_cli.contracts import Guidance, PlanningProblem
from blind_cli.kinematics import joint_placements

if TYPE_CHECKING:  # pragma: no cover
    from blind_cli.collision import Boxes
    from blind_cli.planners.trajopt.planner import TrajOpt

KINDS = (
    "collision",
    "swept_collision",
    "self_collision",
    "swept_self_collision",
    "pose_position",
    "pose_orientation",
    "joint_limits",
)
#: the constraints that keep the robot clear of the map and of itself (a plan meeting them is free)
CLEARANCE_KINDS = ("collision", "swept_collision", "self_collision", "swept_self_collision", "joint_limits")
#: the guidance poses, eq. (1e)
POSE_KINDS = ("pose_position", "pose_orientation")


@dataclass
class Timer:
    """Seconds spent per part of one plan (PlanResult.timings)."""

    qp: float = 0.0
    collision: float = 0.0
    fk: float = 0.0
    start: float = field(default_factory=time.perf_counter)

    def totals(self) -> dict[str, float]:
        total = time.perf_counter() - self.start
        return {
            "total": total,
            "qp": self.qp,
            "collision": self.collision,
            "fk": self.fk,
            "other": max(total - self.qp - self.collision - self.fk, 0.0),
        }


def sphere_jacobians(robot, Q: np.ndarray, centers: np.ndarray) -> np.ndarray:
    """Point Jacobians ∂c_s/∂q (n,S,3,d) of the sphere centres ``centers`` (n,S,3) at Q (n,d), from
    the compiled joint placements of :mod:`blind_cli.kinematics`: joint j, world axis a_j = R_j a
    through p_j, moves a point c of its subtree with a_j × (c − p_j) (revolute) or a_j (prismatic).
    Equal to pinocchio's (``Robot.sphere_centers_and_jacobians``) to 1e-9 (tests/test_trajopt_terms.py),
    without a pinocchio pass from Python per configuration."""
    chain = robot.chain
    Q = np.ascontiguousarray(Q, dtype=float)
    out = np.zeros((len(Q), len(chain.sphere_joint), 3, Q.shape[1]))
    _sphere_jacobians_into(
        Q,
        np.ascontiguousarray(centers, dtype=float),
        chain.parents,
        chain.placement_R,
        chain.placement_p,
        chain.axis,
        chain.prismatic,
        chain.q_index,
        chain.sphere_joint,
        out,
    )
    return out


@njit(cache=True)
def _sphere_jacobians_into(Q, C, parents, PR, Pp, axis, prismatic, q_index, sphere_joint, out):  # pragma: no cover
    oR, op = np.empty_like(PR), np.empty_like(Pp)
    a = np.empty((len(parents), 3))
    for k in range(len(Q)):
        joint_placements(Q[k], parents, PR, Pp, axis, prismatic, q_index, oR, op)
        for j in range(1, len(parents)):
            for r in range(3):
                a[j, r] = oR[j, r, 0] * axis[j, 0] + oR[j, r, 1] * axis[j, 1] + oR[j, r, 2] * axis[j, 2]
        for s in range(len(sphere_joint)):
            j = sphere_joint[s]
            while j > 0:  # the sphere's joint and its ancestors
                col = q_index[j]
                if prismatic[j]:
                    for r in range(3):
                        out[k, s, r, col] = a[j, r]
                else:
                    lx, ly, lz = C[k, s, 0] - op[j, 0], C[k, s, 1] - op[j, 1], C[k, s, 2] - op[j, 2]
                    out[k, s, 0, col] = a[j, 1] * lz - a[j, 2] * ly
                    out[k, s, 1, col] = a[j, 2] * lx - a[j, 0] * lz
                    out[k, s, 2, col] = a[j, 0] * ly - a[j, 1] * lx
                j = parents[j]


@dataclass(frozen=True)
class SubSteps:
    """How finely the swept terms cut each segment (:class:`Chain`): no joint moves more than
    ``joint_step`` (rad) and no sphere centre more than ``point_step`` (m) between sub-steps;
    both infinite: one capsule per segment, TrajOpt's own continuous collision."""

    joint_step: float = np.inf
    point_step: float = np.inf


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
            C = self.robot.sphere_centers(self.X)
            out = C, sphere_jacobians(self.robot, self.X, C)
            self.timer.fk += time.perf_counter() - tic
            return out

        return self.memo("spheres", compute)

    def chain(self, steps: SubSteps) -> Chain:
        """The trajectory's segments cut into ``steps`` (:class:`Chain`), shared by the swept terms."""
        return self.memo(("chain", steps), lambda: Chain(self, steps.joint_step, steps.point_step))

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


@njit(cache=True)
def polyline_lengths(centers, first, counts):  # pragma: no cover
    """(T,S): each sphere's polyline length over each segment, the sum of its moves |c_{a+1} − c_a|
    over the segment's ``counts[t]`` intervals (opening points ``first``, in segment order)."""
    T, S = len(counts), centers.shape[1]
    out = np.zeros((T, S))
    m = 0
    for t in range(T):
        for _ in range(counts[t]):
            a = first[m]
            for s in range(S):
                dx = centers[a + 1, s, 0] - centers[a, s, 0]
                dy = centers[a + 1, s, 1] - centers[a, s, 1]
                dz = centers[a + 1, s, 2] - centers[a, s, 2]
                out[t, s] += np.sqrt(dx * dx + dy * dy + dz * dz)
            m += 1
    return out


@njit(cache=True)
def pairs_near(Cw, length, pi, pj, radii, threshold, check_distance):  # pragma: no cover
    """The (segment t, pair p) whose lower bound :meth:`Chain.segment_bound` on the pair's gap
    |c_i − c_j| − r_i − r_j − threshold_p over the segment is below ``check_distance``, in
    (t, p) order: the gaps at the waypoints Cw (T+1,S,3), each sphere travelling at most its
    polyline ``length`` (T,S). One pass over the pairs, no (T+1,P,3) temporaries."""
    T1, P = Cw.shape[0], len(pi)
    gap = np.empty((T1, P))
    for t in range(T1):
        for p in range(P):
            i, j = pi[p], pj[p]
            dx, dy, dz = Cw[t, i, 0] - Cw[t, j, 0], Cw[t, i, 1] - Cw[t, j, 1], Cw[t, i, 2] - Cw[t, j, 2]
            gap[t, p] = np.sqrt(dx * dx + dy * dy + dz * dz) - radii[i] - radii[j] - threshold[p]
    ts, ps, n = np.empty(max(T1 - 1, 0) * P, np.int64), np.empty(max(T1 - 1, 0) * P, np.int64), 0
    for t in range(T1 - 1):
        for p in range(P):
            if 0.5 * (gap[t, p] + gap[t + 1, p] - (length[t, pi[p]] + length[t, pj[p]])) < check_distance:
                ts[n], ps[n], n = t, p, n + 1
    return ts[:n], ps[:n]


class Chain:
    """Every segment x_t → x_{t+1} of the trajectory cut into n_t equal sub-steps, the points the
    swept terms see: configurations x(t, s) = (1 − s) x_t + s x_{t+1}, s = k / n_t, k = 0 … n_t
    (each segment keeps both its ends), with their sphere centres; consecutive points of one
    segment bound an *interval*, over which each sphere sweeps a capsule.

    n_t is the fewest sub-steps in which no joint moves more than ``joint_step`` and no sphere
    centre more than ``point_step`` along the chord of its waypoints (the density of the
    planner's own dense check, so a plan that meets the swept constraints passes that check).
    n_t = 1 everywhere is TrajOpt's continuous collision (one capsule per segment).

    Linearisation (the chain rule through the interpolation): a point c(x(t, s)) moves with
    ∂c/∂x_t = (1 − s) J(x(t, s)) and ∂c/∂x_{t+1} = s J(x(t, s)), J the sphere's point Jacobian
    there (exact, computed only at the points some row needs, :meth:`jacobians`).
    """

    def __init__(self, point: Point, joint_step: float, point_step: float):
        from blind_cli.substeps import substeps

        X = point.X
        C, self._J_waypoints = point.spheres()
        joints = np.abs(np.diff(X, axis=0)).max(axis=1) / joint_step
        chords = np.linalg.norm(np.diff(C, axis=0), axis=2).max(axis=1) / point_step
        self.counts = np.maximum(np.ceil(np.maximum(joints, chords) - 1e-9), 1).astype(int)  # (T,)
        self.Q, self.segment, k = substeps(X, self.counts, ends=True)  # (N,d), (N,), (N,)
        self.s = k / self.counts[self.segment]
        N = len(self.Q)
        # the points at a waypoint reuse its centres and Jacobians; FK runs at the inner ones only
        self.waypoint = np.where(k == 0, self.segment, np.where(k == self.counts[self.segment], self.segment + 1, -1))
        inner = self.waypoint < 0
        self.centers = np.empty((N,) + C.shape[1:])
        self.centers[~inner] = C[self.waypoint[~inner]]
        if inner.any():
            tic = time.perf_counter()
            self.centers[inner] = point.robot.sphere_centers(self.Q[inner])
            point.timer.fk += time.perf_counter() - tic
        last = np.cumsum(self.counts + 1) - 1  # each segment's closing point opens no interval
        opens = np.ones(N - 1, dtype=bool)
        opens[last[:-1]] = False
        self.first = np.flatnonzero(opens)  # (M,) the opening point of each interval
        self._robot, self._timer = point.robot, point.timer
        self._J = np.empty(self.centers.shape + (X.shape[1],))
        self._has_J = ~inner
        self._J[~inner] = self._J_waypoints[self.waypoint[~inner]]
        # intervals of segment t: k = opening[t] … opening[t] + counts[t] − 1 (they are in segment order)
        self.opening = np.cumsum(self.counts) - self.counts
        self.length = polyline_lengths(self.centers, self.first, self.counts)  # (T,S)

    @property
    def T(self) -> int:
        return len(self.counts)

    def intervals(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Every interval of the segments ``t`` (m,): (which entry of ``t`` (n,), interval k (n,))."""
        r = np.repeat(np.arange(len(t)), self.counts[t])
        k = (
            self.opening[t][r]
            + np.arange(len(r))
            - np.repeat(np.cumsum(self.counts[t]) - self.counts[t], self.counts[t])
        )
        return r, k

    def segment_bound(self, at_waypoints: np.ndarray, travel: np.ndarray) -> np.ndarray:
        """A lower bound (T,...) over each segment's polyline of a 1-Lipschitz quantity whose
        values at the waypoints are ``at_waypoints`` (T+1,...) and whose argument travels at most
        ``travel`` (T,...) along the segment: (v_t + v_{t+1} − travel) / 2."""
        return 0.5 * (at_waypoints[:-1] + at_waypoints[1:] - travel)

    def jacobians(self, points: np.ndarray, spheres: np.ndarray) -> np.ndarray:
        """Point Jacobians (m,3,d) of ``spheres`` at the chain ``points`` (FK where not yet known)."""
        missing = np.unique(points[~self._has_J[points]])
        if len(missing):
            tic = time.perf_counter()
            self._J[missing] = sphere_jacobians(self._robot, self.Q[missing], self.centers[missing])
            self._timer.fk += time.perf_counter() - tic
            self._has_J[missing] = True
        return self._J[points, spheres]

    def interval_gradients(
        self, k: np.ndarray, sigma: np.ndarray, na: np.ndarray, nb: np.ndarray
    ) -> list[tuple[np.ndarray, np.ndarray]]:
        """Rows' parts for a quantity at σ ∈ [0, 1] along intervals ``k``, (1 − σ)·(its value at the
        interval's first point a) + σ·(at its last point b), whose gradients at a and b are
        ``na``, ``nb`` (m,d): by the chain rule through x(t, s),
        ∂/∂x_t = (1 − σ)(1 − s_a) n_a + σ (1 − s_b) n_b and ∂/∂x_{t+1} = (1 − σ) s_a n_a + σ s_b n_b."""
        a = self.first[k]
        t = self.segment[a]
        sa, sb, sig = self.s[a][:, None], self.s[a + 1][:, None], sigma[:, None]
        wa, wb = (1.0 - sig) * na, sig * nb
        return [(t, (1.0 - sa) * wa + (1.0 - sb) * wb), (t + 1, sa * wa + sb * wb)]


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
        grad[-self.d :] -= 2.0 * X[self.T]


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
        grad -= 2.0 * self.weight * self.reference[1 : self.T].ravel()


# ---------------------------------------------------------------------------------- constraints


def log3(R: np.ndarray) -> np.ndarray:
    """Rotation vectors of a stack of rotations (K,3,3) → (K,3); exact also near θ = π."""
    return np.array([pin.log3(r) for r in R]).reshape(len(R), 3)


def jlog3(R: np.ndarray) -> np.ndarray:
    """d log3(R·exp(δ)) / dδ for a stack of rotations (K,3,3) → (K,3,3)."""
    return np.array([pin.Jlog3(r) for r in R]).reshape(len(R), 3, 3)


def distances(points: np.ndarray, centers: np.ndarray) -> np.ndarray:
    """|p − c| for points (...,3) × centres (B,3) → (...,B), as √(|p|² − 2p·c + |c|²) (one matmul)."""
    sq = (
        np.einsum("...k,...k->...", points, points)[..., None]
        - 2.0 * points @ centers.T
        + np.einsum("bk,bk->b", centers, centers)
    )
    return np.sqrt(np.maximum(sq, 0.0))


def worst_per_group(keys: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Indices of the smallest value of each group of equal ``keys`` (sorted, so each group is one
    run), the first on a tie: one row per (segment, pair) from the many intervals of a segment, the
    one whose constraint is closest to violated (the max over a segment's intervals is one
    constraint; its linearisation is at the argmax). One pass, no sort."""
    if len(keys) == 0:
        return np.zeros(0, dtype=int)
    starts = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1]])
    least = np.minimum.reduceat(values, starts)
    hit = np.flatnonzero(values == np.repeat(least, np.diff(np.r_[starts, len(keys)])))
    return hit[np.r_[True, keys[hit][1:] != keys[hit][:-1]]]


def hinge_rows(
    chain: Chain, k: np.ndarray, sigma: np.ndarray, na: np.ndarray, nb: np.ndarray, hinge: np.ndarray
) -> Rows:
    """A swept term's rows: one hinge (how far each interval's clearance falls short, ≤ 0 when
    satisfied) per interval ``k``, linearised at σ through :meth:`Chain.interval_gradients` — the
    hinge falls as the clearance rises, hence −gradient; the violation is the largest hinge."""
    parts = [(t, -g) for t, g in chain.interval_gradients(k, sigma, na, nb)]
    return Rows(hinge, parts, max(0.0, float(hinge.max(initial=0.0))))


@dataclass(frozen=True)
class SphereBoxes:
    """Robot spheres against the sensed map's boxes; what :class:`BoxCollision` and
    :class:`SweptBoxCollision` share, and its signed distances computed once per trajectory."""

    boxes: Boxes
    radii: np.ndarray  # (S,)
    safe_distance: float  # d_s
    near: float  # d_s + check distance: pairs farther than this do not enter the QP
    end_ramp: float = 0.0  # segments over which the clearance asked returns to d_s next to a closer fixed end

    @property
    def n_boxes(self) -> int:
        return len(np.asarray(self.boxes.centers))

    def asked(
        self, sd: np.ndarray, tau: np.ndarray, i: np.ndarray | None = None, b: np.ndarray | None = None
    ) -> np.ndarray:
        """The clearance (1d) asks at times ``tau`` (m,) in segments: of every (sphere, box), (m,S,B),
        or of the pairs (i, b) alone, (m,). d_s, except next to a fixed end x_0 or x_T that is itself
        closer than d_s (MotionBenchMaker's goals sit 2–7 mm from the shelf): there half the end's
        own clearance, rising linearly back to d_s over ``end_ramp`` segments. ``sd`` (T+1,S,B) are
        the waypoints' distances (the ends' are constants: (1b), (1c) fix them). ``end_ramp`` 0: d_s."""
        ds, T = self.safe_distance, len(sd) - 1
        tau = np.asarray(tau, dtype=float)
        ends = sd[[0, T]] if i is None else sd[np.array([[0], [T]]), i, b]  # (2,S,B) or (2,m)
        out = np.full(tau.shape + sd.shape[1:] if i is None else tau.shape, ds)
        if self.end_ramp <= 0:
            return out
        for end, dt in ((ends[0], tau), (ends[1], T - tau)):
            base = np.where(end < ds, 0.5 * end, ds)
            ramp = np.minimum(dt / self.end_ramp, 1.0)
            out = np.minimum(out, base + (ds - base) * (ramp[:, None, None] if i is None else ramp))
        return out

    def signed_distances(self, point: Point):
        """sd (T+1,S,B) at the waypoints, exact where the broadphase bound is within ``near``, the
        bound elsewhere; and the (t, i, b) of the exact pairs with their sd and normals."""
        return point.memo(("sphere_boxes", id(self)), lambda: self.of_centers(point.spheres()[0]))

    def of_centers(self, C: np.ndarray):
        """:meth:`signed_distances` of sphere centres C (N,S,3)."""
        # broadphase: |c − centre| − circumradius − r bounds sd from below; only pairs whose
        # bound is within the check distance get the exact distance, the rest keep the bound
        # (enough for every use: they are farther than anything that matters)
        circumradius = np.linalg.norm(np.asarray(self.boxes.half).reshape(-1, 3), axis=1)
        sd = distances(C, self.boxes.centers) - circumradius - self.radii[:, None]  # (N,S,B)
        t, i, b = np.nonzero(sd < self.near)
        exact, normal = sphere_box_pairs_sd(C[t, i], self.radii[i], self.boxes, b)
        sd[t, i, b] = exact
        return sd, t, i, b, exact, normal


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
        T, near = self.T, self.shared.near
        _, J = point.spheres()
        sd, t, i, b, exact, normal = self.shared.signed_distances(point)
        free = (t > 0) & (t < T) & (exact < near)
        t, i, b, normal = t[free], i[free], b[free], normal[free]
        g = np.einsum("mk,mkd->md", normal, J[t, i])
        # what is asked never exceeds d_s: only pairs closer than d_s can violate it
        tv, iv, bv = np.nonzero(sd[1:T] < self.shared.safe_distance)
        tv = tv + 1
        violation = max(0.0, float((self.shared.asked(sd, tv, iv, bv) - sd[tv, iv, bv]).max(initial=0.0)))
        return Rows(self.shared.asked(sd, t, i, b) - sd[t, i, b], [(t, -g)], violation)


class SweptBoxCollision(SphereBoxTerm):
    """(1d) between waypoints (TrajOpt's continuous collision, Schulman et al. 2014 §IV-C, made
    dense): each segment cut into the sub-steps of a :class:`Chain`, each sphere swept over each
    interval (a capsule, the convex hull of the sphere at the interval's two points) against each
    box, sd(capsule, box) ≥ d_s, hinge d_s − sd. Linearised at the capsule's closest point
    σ: sd ≈ sd₀ + nᵀ((1 − σ) δc_a + σ δc_b), through :meth:`Chain.interval_gradients`; with one
    sub-step per segment (``joint_step``, ``point_step`` infinite) this is TrajOpt's own
    sd ≈ sd₀ + (1 − σ) nᵀJ_t Δx_t + σ nᵀJ_{t+1} Δx_{t+1}."""

    name = "swept_collision"

    def __init__(
        self,
        shared: SphereBoxes,
        T: int,
        d: int,
        coeff: float = 1.0,
        steps: SubSteps = SubSteps(),
    ):
        super().__init__(shared, T, d, coeff)
        self.steps = steps

    def box_rows(self, point: Point) -> Rows:
        ds, near, radii = self.shared.safe_distance, self.shared.near, self.shared.radii
        chain = point.chain(self.steps)
        C, T = chain.centers, self.T
        sd = self.shared.signed_distances(point)[0]  # (T+1,S,B) at the waypoints
        # sd is 1-Lipschitz: only the (segment, sphere, box) whose bound is within the check
        # distance of what the segment asks need the swept distance of their intervals; what is
        # asked never exceeds d_s, so only those with bound < d_s + check distance can be
        bound = chain.segment_bound(sd, chain.length[..., None])
        t, i, b = np.nonzero(bound < near)
        # per segment: the least it asks (the ramp is monotone), and in the first or last a
        # capsule can be no safer than the fixed end already is
        seg_thr = np.minimum(self.shared.asked(sd, t, i, b), self.shared.asked(sd, t + 1, i, b))
        seg_thr = np.where(t == 0, np.minimum(seg_thr, sd[0, i, b]), seg_thr)
        seg_thr = np.where(t == T - 1, np.minimum(seg_thr, sd[T, i, b]), seg_thr)
        keep = bound[t, i, b] - seg_thr < near - ds
        t, i, b, seg_thr = t[keep], i[keep], b[keep], seg_thr[keep]
        # each interval asks the least of what its two ends ask (the ramp is linear in between);
        # one row per (segment, sphere, box): its closest interval, if near enough
        e, k, sw, sigma, normal, thr = worst_swept_intervals(
            C,
            chain.first,
            chain.s,
            chain.opening,
            chain.counts,
            t,
            i,
            b,
            seg_thr,
            sd,
            ds,
            self.shared.end_ramp,
            near - ds,
            radii,
            *box_arrays(self.shared.boxes),
        )
        a, i = chain.first[k], i[e]
        na = np.einsum("mk,mkd->md", normal, chain.jacobians(a, i))
        nb = np.einsum("mk,mkd->md", normal, chain.jacobians(a + 1, i))
        return hinge_rows(chain, k, sigma, na, nb, thr - sw)


@njit(cache=True, inline="always")
def _asked_at(sd, tau, i, b, ds, end_ramp):
    """:meth:`SphereBoxes.asked` of one (sphere i, box b) at time ``tau``, the same operations."""
    T = sd.shape[0] - 1
    out = ds
    if end_ramp <= 0:
        return out
    for end, dt in ((sd[0, i, b], tau), (sd[T, i, b], T - tau)):
        base = 0.5 * end if end < ds else ds
        out = min(out, base + (ds - base) * min(dt / end_ramp, 1.0))
    return out


@njit(cache=True)
def worst_swept_intervals(
    C, first, s, opening, counts, t, i, b, seg_thr, sd, ds, end_ramp, slack, radii, box_centers, rotations, half
):  # pragma: no cover
    """:class:`SweptBoxCollision`'s intervals in one pass: for each (segment t[e], sphere i[e], box b[e])
    every interval k of the segment, its capsule's swept sd (:func:`.box_distance.swept_pair_into`
    minus the radius) against what it asks, thr = min(asked at its two ends, seg_thr[e]); the
    interval with the least sw − thr (the first of equals) is the entry's row if sw − thr < ``slack``.
    Returns those rows' e, k, sw, σ, normal (m,3) and thr."""
    n = len(t)
    out_e, out_k = np.empty(n, np.int64), np.empty(n, np.int64)
    out_sw, out_sig, out_thr, out_n = np.empty(n), np.empty(n), np.empty(n), np.empty((n, 3))
    a_buf, b_buf, nrm = np.empty(3), np.empty(3), np.empty((1, 3))
    m = 0
    for e in range(n):
        te, ie, be = t[e], i[e], b[e]
        best, bk, bsw, bsig, bthr = np.inf, -1, 0.0, 0.0, 0.0
        bn0, bn1, bn2 = 0.0, 0.0, 0.0
        for k in range(opening[te], opening[te] + counts[te]):
            a = first[k]
            value, sig = swept_pair_into(
                C[a, ie], C[a + 1, ie], box_centers[be], rotations[be], half[be], a_buf, b_buf, nrm, 0
            )
            sw = value - radii[ie]
            thr = min(
                min(_asked_at(sd, te + s[a], ie, be, ds, end_ramp), _asked_at(sd, te + s[a + 1], ie, be, ds, end_ramp)),
                seg_thr[e],
            )
            if sw - thr < best:
                best, bk, bsw, bsig, bthr = sw - thr, k, sw, sig, thr
                bn0, bn1, bn2 = nrm[0, 0], nrm[0, 1], nrm[0, 2]
        if best < slack:
            out_e[m], out_k[m], out_sw[m], out_sig[m], out_thr[m] = e, bk, bsw, bsig, bthr
            out_n[m, 0], out_n[m, 1], out_n[m, 2] = bn0, bn1, bn2
            m += 1
    return out_e[:m], out_k[:m], out_sw[:m], out_sig[:m], out_n[:m], out_thr[:m]


class SelfCollision(Term):
    """Self-collision between sphere pairs at the free waypoints, |c_i − c_j| − r_i − r_j ≥ d_self;
    a pair already closer at the start or goal is asked for no more than it has there."""

    name = "self_collision"

    def __init__(
        self,
        pairs: np.ndarray,
        radii: np.ndarray,
        threshold: np.ndarray,
        check_distance: float,
        T: int,
        d: int,
        coeff: float = 1.0,
    ):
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


@njit(cache=True, inline="always")
def _closest_tau(e0x, e0y, e0z, dx, dy, dz):
    """τ* = clip(−e0·Δ / |Δ|², 0, 1): the τ ∈ [0, 1] minimising |e0 + τΔ|."""
    return min(max(-(e0x * dx + e0y * dy + e0z * dz) / max(dx * dx + dy * dy + dz * dz, 1e-18), 0.0), 1.0)


@njit(cache=True)
def _closest_on_motion(e0, e1):  # pragma: no cover
    out = np.empty(len(e0))
    for m in range(len(e0)):
        out[m] = _closest_tau(
            e0[m, 0], e0[m, 1], e0[m, 2], e1[m, 0] - e0[m, 0], e1[m, 1] - e0[m, 1], e1[m, 2] - e0[m, 2]
        )
    return out


def closest_on_motion(e0: np.ndarray, e1: np.ndarray) -> np.ndarray:
    """τ* ∈ [0, 1] minimising |e0 + τ(e1 − e0)| for stacks of vectors (...,3): the closest
    approach of two points that move linearly (τ* = clip(−e0·Δ / |Δ|², 0, 1), Δ = e1 − e0)."""
    e0, e1 = np.broadcast_arrays(np.asarray(e0, dtype=float), np.asarray(e1, dtype=float))
    flat = (np.ascontiguousarray(x).reshape(-1, 3) for x in (e0, e1))
    return _closest_on_motion(*flat).reshape(e0.shape[:-1])


@njit(cache=True)
def closest_approach(C, a, si, sj):  # pragma: no cover
    """For rows m, the pair of spheres si[m], sj[m] over the interval from sub-step a[m] to a[m] + 1
    of centres C (N,S,3), along which their difference moves linearly from e0 to e1: the time of
    its closest approach τ* (:func:`closest_on_motion`), the difference there e(τ*) and its length."""
    n = len(a)
    tau, e, dist = np.empty(n), np.empty((n, 3)), np.empty(n)
    for m in range(n):
        k, i, j = a[m], si[m], sj[m]
        e0x, e0y, e0z = C[k, i, 0] - C[k, j, 0], C[k, i, 1] - C[k, j, 1], C[k, i, 2] - C[k, j, 2]
        dx = (C[k + 1, i, 0] - C[k + 1, j, 0]) - e0x
        dy = (C[k + 1, i, 1] - C[k + 1, j, 1]) - e0y
        dz = (C[k + 1, i, 2] - C[k + 1, j, 2]) - e0z
        t = _closest_tau(e0x, e0y, e0z, dx, dy, dz)
        ex, ey, ez = e0x + t * dx, e0y + t * dy, e0z + t * dz
        tau[m], e[m, 0], e[m, 1], e[m, 2] = t, ex, ey, ez
        dist[m] = np.sqrt(ex * ex + ey * ey + ez * ez)
    return tau, e, dist


class SweptSelfCollision(SelfCollision):
    """Self-collision between waypoints, the (1d)-type constraint of the robot's own sphere pairs
    made continuous: over every interval of the :class:`Chain` both centres of a pair move
    linearly, so their difference e(τ) = e_a + τ(e_b − e_a) does too, and the pair's smallest
    distance on the interval, |e(τ*)| − r_i − r_j (:func:`closest_on_motion`), must stay ≥ the
    pair's threshold. Linearised at τ*: δ|e| = nᵀ((1 − τ*) δe_a + τ* δe_b), n = e(τ*)/|e(τ*)|,
    δe = (J_i − J_j) δx at each point, through :meth:`Chain.interval_gradients`. The intervals
    include the waypoints, so this replaces :class:`SelfCollision` there."""

    name = "swept_self_collision"

    def __init__(
        self,
        pairs: np.ndarray,
        radii: np.ndarray,
        threshold: np.ndarray,
        check_distance: float,
        T: int,
        d: int,
        coeff: float = 1.0,
        steps: SubSteps = SubSteps(),
    ):
        super().__init__(pairs, radii, threshold, check_distance, T, d, coeff)
        self.steps = steps

    def rows(self, point: Point) -> Rows:
        if not len(self.pairs):
            return Rows.empty(self.d)
        chain = point.chain(self.steps)
        C, first = chain.centers, chain.first
        pi, pj = self.pairs[:, 0], self.pairs[:, 1]
        # |e| is 1-Lipschitz and e travels at most the two spheres' polylines over a segment:
        # only the (segment, pair) whose bound is within the check distance need their intervals
        t, p = pairs_near(point.spheres()[0], chain.length, pi, pj, self.radii, self.threshold, self.check_distance)
        r, k = chain.intervals(t)
        a, p = first[k], p[r]
        tau, e, dist = closest_approach(C, a, pi[p], pj[p])
        dsd = dist - self.radii[pi[p]] - self.radii[pj[p]] - self.threshold[p]  # ≥ 0 required
        worst = worst_per_group(r, dsd)  # one row per (segment, pair): its closest interval
        close = worst[dsd[worst] < self.check_distance]
        k, a, p, tau, e, dist, dsd = k[close], a[close], p[close], tau[close], e[close], dist[close], dsd[close]
        n = e / np.maximum(dist, 1e-12)[:, None]
        na = np.einsum("mk,mkd->md", n, chain.jacobians(a, pi[p]) - chain.jacobians(a, pj[p]))
        nb = np.einsum("mk,mkd->md", n, chain.jacobians(a + 1, pi[p]) - chain.jacobians(a + 1, pj[p]))
        return hinge_rows(chain, k, tau, na, nb, -dsd)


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
        return Rows(
            ep.ravel(),
            [(np.repeat(self.timesteps, 3), Jee[:, :3].reshape(3 * K, self.d))],
            float(np.linalg.norm(ep, axis=1).max()),
        )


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
        return Rows(
            w * er.ravel(),
            [(np.repeat(self.timesteps, 3), w * Jr.reshape(3 * K, self.d))],
            float(np.linalg.norm(er, axis=1).max()),
        )


def off_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points p (n,3) from their nearest points on the segments a → b (n,3): the offsets, their norms."""
    u = b - a
    s = np.clip(np.einsum("ij,ij->i", p - a, u) / np.maximum(np.einsum("ij,ij->i", u, u), 1e-12), 0.0, 1.0)
    off = p - (a + s[:, None] * u)
    return off, np.linalg.norm(off, axis=1)


class GuidanceTube(Term):
    """Ours, not in eq. (1): between two guidance poses the end effector stays within ``radius`` of
    the straight segment joining their positions, ‖p(x_t) − proj_k(p(x_t))‖ − r ≤ 0 at every waypoint
    t strictly inside guidance edge k (one hinge row each; the gradient is the unit direction away
    from the segment through the position Jacobian).

    Eq. (1e) pins the end effector at the guidance waypoints only; in between, (1a) alone shapes
    the motion, and where the arm changes posture between two poses the end effector swings off
    the edge the person will judge — on fetch_box's first queries the end effector strayed more
    than 5 cm from its guidance segment on 58 of the 76 edges the oracle called bad, and on 86 of
    856 good ones (docs/experiments.md). A learner's labels are about the edge; this keeps the
    motion on it. Experimental: on problems 31-60 it raised first-query acceptance from 14 to 17
    of 30, not significantly; on the sub-steps too (:class:`SweptGuidanceTube`) it fell to 10."""

    name = "guidance_tube"

    def __init__(self, timesteps: np.ndarray, positions: np.ndarray, T: int, d: int, radius: float, coeff: float = 1.0):
        tau = np.asarray(timesteps, dtype=int)
        k = np.searchsorted(tau, np.arange(1, T), side="right") - 1  # the edge each inner waypoint is on
        inner = np.flatnonzero(tau[k] != np.arange(1, T)) + 1  # not a guidance waypoint itself
        self.t = inner
        self.a = np.asarray(positions, dtype=float)[k[inner - 1]]
        self.b = np.asarray(positions, dtype=float)[k[inner - 1] + 1]
        self.d, self.radius, self.coeff = d, float(radius), float(coeff)

    def rows(self, point: Point) -> Rows:
        if not len(self.t):
            return Rows.empty(self.d)
        F, Jee = point.end_effector(self.t)
        off, dist = off_segment(F[:, :3, 3], self.a, self.b)
        n = off / np.maximum(dist, 1e-9)[:, None]
        values = dist - self.radius
        return Rows(values, [(self.t, np.einsum("ij,ijk->ik", n, Jee[:, :3]))], max(0.0, float(values.max())))


class SweptGuidanceTube(GuidanceTube):
    """:class:`GuidanceTube` on the sub-steps of every segment (:class:`Chain`, as the swept
    collision terms see the motion), not only at the waypoints: where the arm changes posture
    within one segment, the end effector swings off the edge between two waypoints. Each point
    x(t, s) = (1 − s) x_t + s x_{t+1} of a segment on guidance edge k gives one row, its gradient
    (1 − s) nᵀJ(x(t, s)) at x_t and s nᵀJ(x(t, s)) at x_{t+1}."""

    def __init__(
        self,
        timesteps: np.ndarray,
        positions: np.ndarray,
        T: int,
        d: int,
        radius: float,
        coeff: float = 1.0,
        steps: SubSteps = SubSteps(),
    ):
        self.tau = np.asarray(timesteps, dtype=int)
        self.positions = np.asarray(positions, dtype=float)
        self.d, self.radius, self.coeff = d, float(radius), float(coeff)
        self.steps = steps

    def rows(self, point: Point) -> Rows:
        chain = point.chain(self.steps)
        k = np.searchsorted(self.tau, chain.segment, side="right") - 1  # the guidance edge of each point
        a, b = self.positions[k], self.positions[k + 1]
        robot = point.robot
        tic = time.perf_counter()
        off, dist = off_segment(robot.fk_many(chain.Q)[:, :3, 3], a, b)
        values = dist - self.radius
        near = np.flatnonzero(values > -0.5 * self.radius)  # only the points near the wall of the tube enter
        J = np.array([robot.jacobian(q)[:3] for q in chain.Q[near]]).reshape(len(near), 3, self.d)
        point.timer.fk += time.perf_counter() - tic
        n = off[near] / np.maximum(dist[near], 1e-9)[:, None]
        g = np.einsum("ij,ijk->ik", n, J)
        t, w = chain.segment[near], chain.s[near][:, None]
        return Rows(
            values[near],
            [(t, (1.0 - w) * g), (t + 1, w * g)],
            max(0.0, float(values.max(initial=0.0))),
        )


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


def eq1_terms(
    problem: PlanningProblem, guidance: Guidance | None, options: TrajOpt.Options, reference: np.ndarray | None = None
) -> tuple[list[QuadraticCost], list[Term]]:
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
    shared = SphereBoxes(problem.sensed.boxes, radii, ds, ds + float(options.check_distance), options.end_ramp)
    steps = SubSteps(float(options.swept_joint_step), float(options.swept_point_step))
    terms: list[Term] = [BoxCollision(shared, T, d, options.collision_coeff)]
    if options.swept:
        terms.append(SweptBoxCollision(shared, T, d, options.collision_coeff, steps))
    pairs = np.asarray(robot.self_pairs, dtype=int).reshape(-1, 2)
    # a pair already closer at the start or goal cannot be asked to be farther next to it
    ends = robot.self_distances(np.stack([problem.start, problem.goal])) if len(pairs) else np.zeros((2, 0))
    threshold = np.minimum(float(options.self_safe_distance), ends.min(axis=0))
    self_args = (pairs, radii, threshold, options.check_distance, T, d, options.collision_coeff)
    terms.append(
        SweptSelfCollision(*self_args, steps) if options.swept and options.swept_self else SelfCollision(*self_args)
    )
    if guidance is not None:
        tau = np.asarray(guidance.timesteps, dtype=int)
        inner = (tau > 0) & (tau < T)
        tau, targets = tau[inner], np.asarray(guidance.poses, dtype=float)[inner]
        if len(tau):
            terms.append(PosePosition(tau, targets, d, options.pose_coeff))
            if not options.position_only:
                terms.append(PoseOrientation(tau, targets, d, options.orientation_weight, options.pose_coeff))
        if options.guidance_tube > 0:
            all_tau = np.asarray(guidance.timesteps, dtype=int)
            positions = np.asarray(guidance.poses, dtype=float)[:, :3, 3]
            if options.guidance_tube_swept:
                terms.append(
                    SweptGuidanceTube(all_tau, positions, T, d, options.guidance_tube, options.pose_coeff, steps)
                )
            else:
                terms.append(GuidanceTube(all_tau, positions, T, d, options.guidance_tube, options.pose_coeff))
    terms.append(JointLimits(np.asarray(robot.lower, dtype=float), np.asarray(robot.upper, dtype=float), d))
    return costs, terms
