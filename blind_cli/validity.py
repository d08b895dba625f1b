"""The compiled validity check on a sensed map: configurations, batches and whole motions in one call.

Semantics (the planner's check, :class:`blind_cli.planners.ompl.SensedValidity`): a configuration
is valid when every robot sphere keeps ``margin`` from every box,

    sd(sphere_i, box_b) = sd_box(R_bᵀ (c_i − o_b)) − r_i ≥ margin,

(``sd_box``: the exact box SDF of :mod:`blind_cli.box_distance`) and every allowed self pair keeps
``self_margin`` (|c_i − c_j| − r_i − r_j). A motion q0 → q1 is cut into n equal sub-steps with
|δ|∞ ≤ ``joint_step`` and |δ|₁ ≤ ``bend``; every sub-step configuration (both ends included) must
be valid and every sphere's chord between consecutive sub-steps — a capsule — must keep
``margin`` from every box:

    sd(capsule, box) = min_{s∈[0,1]} sd_box(a + s b) − r       (exact: box_distance.segment_box_sd).

Everything runs in numba-compiled loops over packed arrays (:class:`CompiledValidity`), with the
first failing pair ending the check. Broad phase, which never changes a verdict: a body's spheres
(a cluster of at most :data:`CLUSTER` spheres of one link, :func:`sphere_clusters`) are skipped
against a box when the ball around them cannot come within the margin of the box's circumscribed
ball, or of the box itself (the box SDF at the ball's centre minus its radius: a wall's
circumscribed ball is loose, and this test cut the spheres tested per chord from 392 to 35 on
fetch_box's RRTConnect motions), then each sphere by its own ball; a capsule whose end distances
sa, se and length L give ½ (sa + se − L) ≥ margin cannot come within the margin (the box SDF is
1-Lipschitz), so the exact swept distance is computed only for the others.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from blind_cli.box_distance import box_sd, segment_box_sd
from blind_cli.kinematics import Chain, sphere_centers_into

# --- helpers (compiled) -------------------------------------------------------------------------


@njit(cache=True, inline="always")
def _to_box(c, bc, bR, b, out):
    """R_bᵀ (c − o_b) into out."""
    dx, dy, dz = c[0] - bc[b, 0], c[1] - bc[b, 1], c[2] - bc[b, 2]
    for k in range(3):
        out[k] = bR[b, 0, k] * dx + bR[b, 1, k] * dy + bR[b, 2, k] * dz


@njit(cache=True, inline="always")
def _dist2(x, y):
    return (x[0] - y[0]) ** 2 + (x[1] - y[1]) ** 2 + (x[2] - y[2]) ** 2


# --- configurations and motions (compiled) ----------------------------------------------------


@njit(cache=True)
def _body_balls(C, order, body_start, body_r, ball):
    """The ball around each body's spheres at centres C: the mean of its centres, and the body's
    precomputed radius (every sphere within it; see CompiledValidity)."""
    for k in range(len(body_start) - 1):
        n = body_start[k + 1] - body_start[k]
        for r in range(3):
            m = 0.0
            for i in range(body_start[k], body_start[k + 1]):
                m += C[order[i], r]
            ball[k, r] = m / n
        ball[k, 3] = body_r[k]


@njit(cache=True)
def configuration_ok(
    C,
    radii,
    order,
    body_start,
    body_r,
    ball,
    bc,
    bR,
    bh,
    brad,
    margin,
    pairs,
    pair_r,
    body_pairs,
    pair_start,
    self_margin,
    local,
):
    """Every sphere keeps ``margin`` from every box and every self pair ``self_margin``; ``ball``
    gets the body balls at C (for the swept check)."""
    _body_balls(C, order, body_start, body_r, ball)
    for g in range(len(body_pairs)):  # self pairs, grouped by the two bodies they join
        u, v = body_pairs[g, 0], body_pairs[g, 1]
        if math.sqrt(_dist2(ball[u], ball[v])) - ball[u, 3] - ball[v, 3] >= self_margin:
            continue  # no sphere pair of these two bodies can be closer than their balls
        for p in range(pair_start[g], pair_start[g + 1]):
            i, j = pairs[p, 0], pairs[p, 1]
            if math.sqrt(_dist2(C[i], C[j])) - pair_r[p] < self_margin:
                return False
    for k in range(len(body_start) - 1):
        for b in range(len(bc)):
            reach = ball[k, 3] + brad[b] + margin
            if _dist2(ball[k], bc[b]) >= reach * reach:
                continue
            _to_box(ball[k], bc, bR, b, local)  # the body ball against the box itself (1-Lipschitz)
            if box_sd(local[0], local[1], local[2], bh[b, 0], bh[b, 1], bh[b, 2]) - ball[k, 3] >= margin:
                continue
            for o in range(body_start[k], body_start[k + 1]):
                i = order[o]
                reach = radii[i] + brad[b] + margin
                if _dist2(C[i], bc[b]) >= reach * reach:
                    continue
                _to_box(C[i], bc, bR, b, local)
                if box_sd(local[0], local[1], local[2], bh[b, 0], bh[b, 1], bh[b, 2]) - radii[i] < margin:
                    return False
    return True


@njit(cache=True)
def swept_ok(C0, C1, radii, order, body_start, ball0, ball1, bc, bR, bh, brad, margin, a, e, d):
    """Every sphere's chord C0 → C1 (a capsule) keeps ``margin`` from every box (ball0/ball1: the
    body balls at both ends, from configuration_ok)."""
    for k in range(len(body_start) - 1):
        half = 0.5 * math.sqrt(_dist2(ball0[k], ball1[k]))
        for r in range(3):
            d[r] = 0.5 * (ball0[k, r] + ball1[k, r])
        for b in range(len(bc)):
            reach = ball0[k, 3] + half + brad[b] + margin
            if _dist2(d, bc[b]) >= reach * reach:
                continue
            _to_box(d, bc, bR, b, a)  # every chord of the body lies in the ball (d, r + half): its box SDF
            if box_sd(a[0], a[1], a[2], bh[b, 0], bh[b, 1], bh[b, 2]) - ball0[k, 3] - half >= margin:
                continue
            for o in range(body_start[k], body_start[k + 1]):
                i = order[o]
                L = math.sqrt(_dist2(C0[i], C1[i]))
                for r in range(3):
                    e[r] = 0.5 * (C0[i, r] + C1[i, r])
                reach = radii[i] + 0.5 * L + brad[b] + margin
                if _dist2(e, bc[b]) >= reach * reach:
                    continue
                _to_box(C0[i], bc, bR, b, a)
                _to_box(C1[i], bc, bR, b, e)
                h = bh[b]
                ends = box_sd(a[0], a[1], a[2], h[0], h[1], h[2]) + box_sd(e[0], e[1], e[2], h[0], h[1], h[2])
                if 0.5 * (ends - L) - radii[i] >= margin:  # 1-Lipschitz: no point of the chord is closer
                    continue
                for r in range(3):
                    e[r] -= a[r]
                if segment_box_sd(a, e, h)[0] - radii[i] < margin:
                    return False
    return True


@njit(cache=True)
def batch_ok(
    Q,
    parents,
    PR,
    Pp,
    axis,
    prismatic,
    q_index,
    sphere_joint,
    sphere_local,
    radii,
    order,
    body_start,
    body_r,
    bc,
    bR,
    bh,
    brad,
    margin,
    pairs,
    pair_r,
    body_pairs,
    pair_start,
    self_margin,
    out,
):
    """configuration_ok of every row of Q into out (n,) bool."""
    oR, op = np.empty(PR.shape), np.empty(Pp.shape)
    C = np.empty((len(radii), 3))
    ball = np.empty((len(body_start) - 1, 4))
    local = np.empty(3)
    for k in range(Q.shape[0]):
        sphere_centers_into(Q[k], parents, PR, Pp, axis, prismatic, q_index, sphere_joint, sphere_local, oR, op, C)
        out[k] = configuration_ok(
            C,
            radii,
            order,
            body_start,
            body_r,
            ball,
            bc,
            bR,
            bh,
            brad,
            margin,
            pairs,
            pair_r,
            body_pairs,
            pair_start,
            self_margin,
            local,
        )


@njit(cache=True)
def motion_pieces(q0, q1, joint_step, bend):
    """Sub-steps of q0 → q1: none moves a joint more than joint_step nor all joints more than bend (ℓ1)."""
    big, total = 0.0, 0.0
    for k in range(len(q0)):
        dq = abs(q1[k] - q0[k])
        big = max(big, dq)
        total += dq
    return max(int(math.ceil(max(big / joint_step, total / bend))), 1)


@njit(cache=True)
def bisection_order(n):
    """The indices 0..n in the order a motion's sub-steps are checked: n (the end the planner is
    heading for), then the midpoints of ever finer halvings, breadth first (a van der Corput
    sequence, as OMPL's DiscreteMotionValidator orders its states), and 0 (the start, valid as a
    rule) last. A motion that collides over a stretch fails after a few checks instead of after
    walking to it from the start; every index comes once, so the verdict is the same."""
    out = np.empty(n + 1, dtype=np.int64)
    lo, hi = np.empty(n + 1, dtype=np.int64), np.empty(n + 1, dtype=np.int64)
    out[0], m, head, tail = n, 1, 0, 0
    if n >= 2:
        lo[0], hi[0], tail = 0, n, 1
    while head < tail:  # a queue of intervals (lo, hi), ends ordered, each with a midpoint to order
        a, b = lo[head], hi[head]
        head += 1
        mid = (a + b) // 2
        out[m] = mid
        m += 1
        for u, v in ((a, mid), (mid, b)):
            if v - u >= 2:  # each queued interval orders one index, so the queue holds at most n
                lo[tail], hi[tail] = u, v
                tail += 1
    if n > 0:
        out[m] = 0
    return out


@njit(cache=True)
def motion_ok(
    q0,
    q1,
    joint_step,
    bend,
    parents,
    PR,
    Pp,
    axis,
    prismatic,
    q_index,
    sphere_joint,
    sphere_local,
    radii,
    order,
    body_start,
    body_r,
    bc,
    bR,
    bh,
    brad,
    margin,
    pairs,
    pair_r,
    body_pairs,
    pair_start,
    self_margin,
):
    """The straight motion q0 → q1, both ends included: every sub-step valid, every chord between
    consecutive sub-steps swept clear (module docstring). The sub-steps are checked in
    :func:`bisection_order`, then the chords in the same order; the first failure ends the check."""
    n = motion_pieces(q0, q1, joint_step, bend)
    oR, op = np.empty(PR.shape), np.empty(Pp.shape)
    S, nb = len(radii), len(body_start) - 1
    C = np.empty((n + 1, S, 3))
    ball = np.empty((n + 1, nb, 4))
    a, e, d = np.empty(3), np.empty(3), np.empty(3)
    q = np.empty(len(q0))
    step = 1.0 / n  # as numpy.linspace(0, 1, n + 1): k · (1/n), the last one exactly 1
    for k in bisection_order(n):
        f = k * step if k < n else 1.0
        for j in range(len(q0)):
            q[j] = q0[j] + f * (q1[j] - q0[j])
        sphere_centers_into(q, parents, PR, Pp, axis, prismatic, q_index, sphere_joint, sphere_local, oR, op, C[k])
        if not configuration_ok(
            C[k],
            radii,
            order,
            body_start,
            body_r,
            ball[k],
            bc,
            bR,
            bh,
            brad,
            margin,
            pairs,
            pair_r,
            body_pairs,
            pair_start,
            self_margin,
            a,
        ):
            return False
    if len(bc):
        for k in bisection_order(n - 1):  # chord k: sub-step k → k + 1
            if not swept_ok(
                C[k], C[k + 1], radii, order, body_start, ball[k], ball[k + 1], bc, bR, bh, brad, margin, a, e, d
            ):
                return False
    return True


# --- the packed model --------------------------------------------------------------------------


class CompiledValidity:
    """A robot's spheres and self pairs and a set of boxes packed for the compiled checks.

    ``margin``: distance every sphere (and swept chord) keeps from every box; ``self_margin``:
    distance every allowed self pair keeps; ``joint_step``/``bend``: the motion sub-steps
    (module docstring). ``checks`` counts configurations and motions checked (the work a plan
    has done: ``roadmap.demo_checks`` bounds demos by it).
    """

    def __init__(
        self, robot, boxes, margin: float, self_margin: float = 0.0, joint_step: float = 0.02, bend: float = 0.2
    ):
        self.margin, self.self_margin = float(margin), float(self_margin)
        self.joint_step, self.bend = float(joint_step), float(bend)
        self.checks = 0
        p = robot_pack(robot)
        self._args = (
            *robot.chain.args(),
            p.radii,
            p.order,
            p.body_start,
            p.body_r,
            *_packed(boxes.centers, boxes.rotations, boxes.half, np.linalg.norm(boxes.half, axis=1)),
            self.margin,
            p.pairs,
            p.pair_r,
            p.body_pairs,
            p.pair_start,
            self.self_margin,
        )
        self._one = np.empty(1, dtype=np.bool_)

    def configurations_valid(self, Q) -> np.ndarray:
        """(n,) bool: the configuration check of each row of Q (n, d)."""
        Q = np.ascontiguousarray(np.atleast_2d(np.asarray(Q, dtype=float)))
        out = np.empty(len(Q), dtype=np.bool_)
        batch_ok(Q, *self._args, out)
        self.checks += len(Q)
        return out

    def is_valid(self, q) -> bool:
        """The configuration check of one configuration (d,)."""
        batch_ok(np.ascontiguousarray(q, dtype=float).reshape(1, -1), *self._args, self._one)
        self.checks += 1
        return bool(self._one[0])

    def motion_valid(self, q0, q1) -> bool:
        """The straight motion q0 → q1 (both ends included) is valid, swept (module docstring)."""
        self.checks += 1
        return bool(
            motion_ok(
                np.ascontiguousarray(q0, dtype=float),
                np.ascontiguousarray(q1, dtype=float),
                self.joint_step,
                self.bend,
                *self._args,
            )
        )


CLUSTER = 6  # spheres per body at most: 6–8 checked MBM motions fastest (docs/experiments.md, 2026-12-22i)


def sphere_clusters(joint, local, size: int) -> np.ndarray:
    """(S,) body index of each sphere: the spheres on one joint, split into clusters of at most
    ``size`` by halving along their widest local axis at the median, recursively (deterministic).

    A body of the broad phases is any set of spheres that move rigidly together; a whole link (the
    base's 20 spheres, the torso's 35) gives one loose ball that overlaps everything near it, so
    every sphere pair of two links would be tested. Smaller clusters give tighter balls, and the
    broad phase only ever skips what cannot be within the margin, so the verdicts do not change."""
    out = np.empty(len(joint), dtype=np.int64)
    groups = [np.flatnonzero(joint == j) for j in np.unique(joint)]
    k = 0
    while groups:
        idx = groups.pop(0)
        if len(idx) <= size:
            out[idx] = k
            k += 1
            continue
        P = local[idx]
        axis = int(np.argmax(P.max(axis=0) - P.min(axis=0)))
        by = idx[np.argsort(P[:, axis], kind="stable")]
        groups[:0] = [by[: len(by) // 2], by[len(by) // 2 :]]
    return out


class RobotPack:
    """A robot's spheres grouped into bodies (clusters of the spheres on one joint, which move
    rigidly together: :func:`sphere_clusters`) and its self pairs grouped by the two bodies they
    join, for the broad phases.

    A body's ball is centred at the mean of its sphere centres (a rigid function of the joint's
    placement; linear in τ along a chord) and reaches every sphere's surface; a group of pairs is
    skipped when the two bodies' balls are far enough apart.
    """

    def __init__(self, robot, cluster: int = CLUSTER):
        chain = robot.chain
        radii = np.asarray(robot.sphere_radii, dtype=float)
        body_of = sphere_clusters(chain.sphere_joint, chain.sphere_local, cluster)
        order = np.argsort(body_of, kind="stable")
        bodies = np.unique(body_of)
        body_start = np.append(np.searchsorted(body_of[order], bodies), len(order))
        body_r = np.empty(len(bodies))
        for k in range(len(bodies)):
            idx = order[body_start[k] : body_start[k + 1]]
            local = chain.sphere_local[idx]
            body_r[k] = (np.linalg.norm(local - local.mean(axis=0), axis=1) + radii[idx]).max() * (1 + 1e-9) + 1e-12
        pairs = np.asarray(robot.self_pairs, dtype=np.int64).reshape(-1, 2)
        key = np.sort(body_of[pairs], axis=1)
        by = np.lexsort((key[:, 1], key[:, 0]))
        pairs, key = pairs[by], key[by]
        body_pairs, pair_start = np.unique(key, axis=0, return_index=True) if len(pairs) else (key, np.zeros(0, int))
        (
            self.radii,
            self.order,
            self.body_start,
            self.body_r,
            self.pairs,
            self.pair_r,
            self.body_pairs,
            self.pair_start,
        ) = _packed(
            radii,
            order,
            body_start,
            body_r,
            pairs,
            radii[pairs].sum(axis=1),
            body_pairs.reshape(-1, 2),
            np.append(pair_start, len(pairs)),
        )


def robot_pack(robot) -> RobotPack:
    """The robot's :class:`RobotPack`, built once per robot."""
    pack = getattr(robot, "_pack", None)
    if pack is None:
        pack = robot._pack = RobotPack(robot)
    return pack


@njit(cache=True)
def _swept_self_into(C, first, seg, order, body_start, body_r, pairs, pair_r, body_pairs, pair_start, out):
    """out[seg[m]] = min(out, min over pairs and τ of |e0 + τ Δ| − r_i − r_j) for every interval m
    (C[first[m]] → C[first[m] + 1]); groups whose body balls stay farther apart than ``out`` are skipped."""
    nb = len(body_start) - 1
    ball0, ball1 = np.empty((nb, 4)), np.empty((nb, 4))
    for m in range(len(first)):
        k, t = first[m], seg[m]
        _body_balls(C[k], order, body_start, body_r, ball0)
        _body_balls(C[k + 1], order, body_start, body_r, ball1)
        for g in range(len(body_pairs)):
            u, v = body_pairs[g, 0], body_pairs[g, 1]
            bound = _closest_approach(ball0[u], ball0[v], ball1[u], ball1[v]) - ball0[u, 3] - ball0[v, 3]
            if bound >= out[t]:
                continue
            for p in range(pair_start[g], pair_start[g + 1]):
                gap = (
                    _closest_approach(
                        C[k, pairs[p, 0]], C[k, pairs[p, 1]], C[k + 1, pairs[p, 0]], C[k + 1, pairs[p, 1]]
                    )
                    - pair_r[p]
                )
                if gap < out[t]:
                    out[t] = gap


@njit(cache=True, inline="always")
def _closest_approach(a0, b0, a1, b1):
    """min over τ ∈ [0,1] of |e0 + τ Δ|, e0 = a0 − b0, Δ = (a1 − b1) − e0 (closed form:
    τ* = clip(−e0·Δ / |Δ|², 0, 1))."""
    e0x, e0y, e0z = a0[0] - b0[0], a0[1] - b0[1], a0[2] - b0[2]
    dx, dy, dz = a1[0] - b1[0] - e0x, a1[1] - b1[1] - e0y, a1[2] - b1[2] - e0z
    tau = min(max(-(e0x * dx + e0y * dy + e0z * dz) / max(dx * dx + dy * dy + dz * dz, 1e-18), 0.0), 1.0)
    x, y, z = e0x + tau * dx, e0y + tau * dy, e0z + tau * dz
    return math.sqrt(x * x + y * y + z * z)


def swept_self_clearance(robot, centers, first, segment, T: int) -> np.ndarray:
    """Per segment t < T, the smallest self distance over the sweeps of the intervals m that belong
    to it (segment[m]); both centres of a pair move linearly along an interval (C[first[m]] →
    C[first[m] + 1]), so their distance's minimum is closed-form."""
    out = np.full(T, np.inf)
    p = robot_pack(robot)
    if len(p.pairs):
        _swept_self_into(
            np.ascontiguousarray(centers, dtype=float),
            *_packed(first, segment),
            p.order,
            p.body_start,
            p.body_r,
            p.pairs,
            p.pair_r,
            p.body_pairs,
            p.pair_start,
            out,
        )
    return out


def _packed(*arrays) -> tuple:
    """Writable C-contiguous copies (float64 or int64): the argument types the kernels are compiled
    for (a read-only or strided array would compile them again)."""
    return tuple(np.array(a, dtype=np.int64 if np.asarray(a).dtype.kind in "iu" else float, order="C") for a in arrays)


def _load_compiled() -> None:
    """Compile the kernels (first process after an install or edit) or load them from numba's
    cache, at import: a worker forked after this (the demos' forkserver preloads this module) starts
    with machine code, instead of loading it again per demo."""
    from types import SimpleNamespace

    from blind_cli.collision import Boxes

    chain = Chain(
        np.array([0, 0]),
        np.stack([np.eye(3)] * 2),
        np.zeros((2, 3)),
        np.array([[0.0, 0, 0], [0, 0, 1.0]]),
        np.array([False, False]),
        np.array([-1, 0]),
        np.array([0, 1]),
        np.array([[0.0, 0, 0], [1.0, 0, 0]]),
    )
    robot = SimpleNamespace(chain=chain, sphere_radii=np.array([0.1, 0.1]), self_pairs=np.array([[0, 1]]))
    check = CompiledValidity(robot, Boxes.aabb([[0.5, 0.5, 0.5]], [[0.6, 0.6, 0.6]]), 0.005)
    check.is_valid(np.zeros(1))
    check.configurations_valid(np.zeros((2, 1)))
    check.motion_valid(np.zeros(1), np.ones(1))
    chain.centers(np.zeros((1, 1)))
    swept_self_clearance(robot, np.zeros((2, 2, 3)), np.array([0]), np.array([0]), 1)


_load_compiled()
