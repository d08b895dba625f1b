"""The terms of eq. (1), evaluated and linearised at one trajectory (TrajOpt's penalty model).

:class:`Terms` holds every constraint of eq. (1) for one problem and guidance; :meth:`Terms.evaluate`
returns an :class:`Evaluation`: the cost (1a), the weighted penalty, the largest violation per kind
and the :class:`Linear` model over the free waypoints that :mod:`.qp` turns into one sparse QP.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from blind_cli.collision import sphere_box_pairs_sd, swept_pairs_sd
from blind_cli.contracts import Guidance, PlanningProblem

if TYPE_CHECKING:  # pragma: no cover
    from blind_cli.planners.trajopt.planner import TrajOpt

KINDS = ("collision", "swept_collision", "self_collision", "pose_position", "pose_orientation", "joint_limits")


@dataclass
class Linear:
    """Penalty terms linearised at x̄ over the free variables Δ (flattened x_1 … x_{T-1}).

    Hinge terms (inequalities, violated when positive): max(0, v + A Δ), weight w.
    Absolute terms (equalities): |h + B Δ|, weight u. A and B are COO triplets.
    """

    v: np.ndarray
    a_rows: np.ndarray
    a_cols: np.ndarray
    a_vals: np.ndarray
    w: np.ndarray
    h: np.ndarray
    b_rows: np.ndarray
    b_cols: np.ndarray
    b_vals: np.ndarray
    u: np.ndarray

    def absolute_model(self, delta: np.ndarray) -> np.ndarray:
        """The linearised equality residuals h + BΔ at a step Δ."""
        return self.h + np.bincount(self.b_rows, self.b_vals * delta[self.b_cols], minlength=len(self.h))

    def model_penalty(self, delta: np.ndarray) -> float:
        """The linearised penalty Σ w·max(0, v + AΔ) + Σ u·|h + BΔ| at a step Δ."""
        av = self.v + np.bincount(self.a_rows, self.a_vals * delta[self.a_cols], minlength=len(self.v))
        bh = self.absolute_model(delta)
        return float(self.w @ np.maximum(av, 0.0) + self.u @ np.abs(bh))


@dataclass
class Evaluation:
    """Everything known about one trajectory: (1a), the weighted penalty, violations, linearisation."""

    X: np.ndarray
    cost: float
    penalty: float
    violations: dict[str, float]
    linear: Linear

    def merit(self, mu: float) -> float:
        return self.cost + mu * self.penalty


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


def path_cost(X: np.ndarray) -> float:
    """Eq. (1a): Σ_t ‖x_{t+1} − x_t‖²."""
    return float(np.sum(np.diff(X, axis=0) ** 2))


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


class Terms:
    """The constraints of eq. (1) for one problem (and guidance): evaluate and linearise at X."""

    def __init__(self, problem: PlanningProblem, guidance: Guidance | None, options: "TrajOpt.Options", timer: Timer,
                 reference: np.ndarray | None = None):
        self.robot = problem.robot
        self.boxes = problem.sensed.boxes
        self.n_boxes = len(np.asarray(self.boxes.centers))
        self.circumradius = np.linalg.norm(np.asarray(self.boxes.half).reshape(-1, 3), axis=1)
        self.ds = float(problem.safe_distance)
        self.near = self.ds + float(options.check_distance)
        self.options = options
        self.timer = timer
        self.T = problem.waypoints - 1
        self.d = self.robot.dof
        self.radii = np.asarray(self.robot.sphere_radii, dtype=float)
        self.pairs = np.asarray(self.robot.self_pairs, dtype=int).reshape(-1, 2)
        # a pair already closer at the start or goal cannot be asked to be farther next to it
        ends = self.robot.self_distances(np.stack([problem.start, problem.goal])) if len(self.pairs) else np.zeros((2, 0))
        self.thr_self = np.minimum(float(options.self_safe_distance), ends.min(axis=0))
        self.lower = np.asarray(self.robot.lower, dtype=float)
        self.upper = np.asarray(self.robot.upper, dtype=float)
        self.tau = np.zeros(0, dtype=int)
        # the demonstrated postures a guided plan stays near (reference_weight > 0)
        self.reference = reference if guidance is not None and options.reference_weight > 0 else None
        if guidance is not None:
            tau = np.asarray(guidance.timesteps, dtype=int)
            inner = (tau > 0) & (tau < self.T)  # poses at x_0, x_T are fixed by (1b), (1c)
            self.tau = tau[inner]
            self.target = np.asarray(guidance.poses, dtype=float)[inner]

    def columns(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Free-variable columns (m,d) of waypoints t (m,), and a mask of the free ones."""
        cols = (t[:, None] - 1) * self.d + np.arange(self.d)
        free = (t > 0) & (t < self.T)
        return cols, np.broadcast_to(free[:, None], cols.shape)

    def evaluate(self, X: np.ndarray) -> Evaluation:
        """All terms at X, with their linearisation around X (one vectorised call per kind)."""
        T, d, S = self.T, self.d, len(self.radii)
        tic = time.perf_counter()
        C, J = self.robot.sphere_centers_and_jacobians(X)  # (T+1,S,3), (T+1,S,3,d)
        self.timer.fk += time.perf_counter() - tic

        hinge = []  # (kind, value v, rows t (m,), gradient rows (m,d)) per block; v>0 = violated
        violations = dict.fromkeys(KINDS, 0.0)

        if self.n_boxes:
            tic = time.perf_counter()
            # broadphase: |c − centre| − circumradius − r bounds sd from below; only pairs whose
            # bound is within the check distance get the exact distance, the rest keep the bound
            # (enough for every use below: they are farther than anything that matters)
            sd = distances(C, self.boxes.centers) - self.circumradius - self.radii[:, None]  # (T+1,S,B)
            t, i, b = np.nonzero(sd < self.near)
            exact, normal = sphere_box_pairs_sd(C[t, i], self.radii[i], self.boxes, b)
            sd[t, i, b] = exact

            # (1d) at the free waypoints
            free = (t > 0) & (t < T) & (exact < self.near)
            t, i, b, normal = t[free], i[free], b[free], normal[free]
            g = np.einsum("mk,mkd->md", normal, J[t, i])
            hinge.append(("collision", self.ds - sd[t, i, b], [(t, -g)]))
            violations["collision"] = max(0.0, self.ds - float(sd[1:T].min(initial=np.inf)))

            if self.options.swept:
                # a capsule touching a fixed end can be no safer than that end already is
                thr = np.full((T, S, self.n_boxes), self.ds)
                thr[0] = np.minimum(thr[0], sd[0])
                thr[-1] = np.minimum(thr[-1], sd[T])
                # sd is 1-Lipschitz, so sd(capsule) >= (sd_t + sd_{t+1} - |c_{t+1} - c_t|) / 2:
                # only pairs whose bound is within the check distance need the exact swept distance
                step = np.sqrt(np.einsum("tsk,tsk->ts", dc := C[1:] - C[:-1], dc))[..., None]
                bound = 0.5 * (sd[:-1] + sd[1:] - step)
                t, i, b = np.nonzero(bound - thr < self.near - self.ds)
                sw, s, n_tib = swept_pairs_sd(C[t, i], C[t + 1, i], self.radii[i], self.boxes, b)
                thr = thr[t, i, b]
                close = sw - thr < self.near - self.ds
                t, i, sw, s, n_tib, thr = t[close], i[close], sw[close], s[close, None], n_tib[close], thr[close]
                g0 = (1.0 - s) * np.einsum("mk,mkd->md", n_tib, J[t, i])
                g1 = s * np.einsum("mk,mkd->md", n_tib, J[t + 1, i])
                hinge.append(("swept_collision", thr - sw, [(t, -g0), (t + 1, -g1)]))
                violations["swept_collision"] = max(0.0, float((thr - sw).max(initial=0.0)))
            self.timer.collision += time.perf_counter() - tic

        if len(self.pairs):
            # self-collision between sphere pairs at the free waypoints: |c_i − c_j| − r_i − r_j ≥ d_self
            pi, pj = self.pairs[:, 0], self.pairs[:, 1]
            diff = C[1:T, pi] - C[1:T, pj]  # (T-1,P,3)
            dist = np.sqrt(np.einsum("tpk,tpk->tp", diff, diff))
            dsd = dist - self.radii[pi] - self.radii[pj] - self.thr_self  # ≥ 0 required
            t, p = np.nonzero(dsd < self.options.check_distance)
            nvec = diff[t, p] / np.maximum(dist[t, p], 1e-12)[:, None]
            t = t + 1
            g = np.einsum("mk,mkd->md", nvec, J[t, pi[p]] - J[t, pj[p]])
            hinge.append(("self_collision", -dsd[t - 1, p], [(t, -g)]))
            violations["self_collision"] = max(0.0, -float(dsd.min(initial=np.inf)))

        absolute = []  # (value h (m,), t (m,), gradient rows (m,d), weight)
        if len(self.tau):
            ep, er, Jp, Jr = self.pose_error(X[self.tau])
            K = len(self.tau)
            violations["pose_position"] = float(np.linalg.norm(ep, axis=1).max())
            absolute.append((ep.ravel(), np.repeat(self.tau, 3), Jp.reshape(3 * K, d), self.options.pose_coeff))
            if er is not None:
                violations["pose_orientation"] = float(np.linalg.norm(er, axis=1).max())
                w = self.options.orientation_weight
                absolute.append((w * er.ravel(), np.repeat(self.tau, 3), w * Jr.reshape(3 * K, d), self.options.pose_coeff))

        violations["joint_limits"] = float(max(0.0, (self.lower - X).max(), (X - self.upper).max()))
        linear = self.assemble(hinge, absolute)
        penalty = float(linear.w @ np.maximum(linear.v, 0.0) + linear.u @ np.abs(linear.h))
        cost = path_cost(X)
        if self.reference is not None:
            cost += self.options.reference_weight * float(np.sum((X[1:T] - self.reference[1:T]) ** 2))
        return Evaluation(X, cost, penalty, violations, linear)

    def pose_error(self, Q: np.ndarray):
        """(1e) at the guidance waypoints Q = X[τ] (K,d): position error p(x) − p_k (K,3) and
        orientation error log3(R_kᵀ R(x)) (K,3, None with ``position_only``), with Jacobians (K,3,d)."""
        tic = time.perf_counter()
        F = self.robot.fk_many(Q)
        Jee = np.array([self.robot.jacobian(q) for q in Q])  # (K,6,d) [v; ω] world-aligned; K is small
        self.timer.fk += time.perf_counter() - tic
        ep = F[:, :3, 3] - self.target[:, :3, 3]
        if self.options.position_only:
            return ep, None, Jee[:, :3], None
        # Ṙ = [ω]×R gives d/dt log3(R_kᵀR) = Jlog3(R_kᵀR) Rᵀ ω
        E = np.einsum("kji,kjl->kil", self.target[:, :3, :3], F[:, :3, :3])
        Jr = np.einsum("kab,kcb,kcd->kad", jlog3(E), F[:, :3, :3], Jee[:, 3:])
        return ep, log3(E), Jee[:, :3], Jr

    def project_poses(self, X: np.ndarray, model: np.ndarray, damping: float = 1e-6) -> np.ndarray:
        """Second-order correction (Nocedal & Wright §18.3): one Gauss–Newton step of every
        guidance waypoint toward the pose error the QP model predicted (``model``, the rows
        h + BΔ), x_τ ← x_τ − Jᵀ(JJᵀ + λI)⁻¹ (e − e_model).

        A QP step meets its linearised (1e) only to first order; without this the O(Δ²)
        residual of every accepted step piles up, the ratio test then rejects steps and the
        trust box collapses. Aiming at the model's residual (not at zero) keeps the trade-off
        the QP made where a pose conflicts with a collision constraint.
        """
        if not len(self.tau):
            return X
        ep, er, Jp, Jr = self.pose_error(X[self.tau])
        K, w = len(self.tau), self.options.orientation_weight
        e = ep if er is None else np.concatenate([ep, w * er], axis=1)  # (K,m), rows as in evaluate
        e = e - model.reshape(-1, K, 3).transpose(1, 0, 2).reshape(K, -1)
        J = Jp if Jr is None else np.concatenate([Jp, w * Jr], axis=1)  # (K,m,d)
        JJt = J @ J.transpose(0, 2, 1) + damping * np.eye(J.shape[1])
        step = -np.einsum("kmd,km->kd", J, np.linalg.solve(JJt, e[..., None])[..., 0])
        X = X.copy()
        X[self.tau] = np.clip(X[self.tau] + step, self.lower, self.upper)
        return X

    def assemble(self, hinge, absolute) -> Linear:
        """Stack the blocks into COO triplets over the free variables (no loops over pairs)."""
        coeff = {"collision": self.options.collision_coeff, "swept_collision": self.options.collision_coeff,
                 "self_collision": self.options.collision_coeff}

        def stack(blocks, with_kind):
            vals, rows, cols, data, weights, offset = [], [], [], [], [], 0
            for block in blocks:
                if with_kind:
                    kind, v, parts = block
                    w = coeff[kind]
                else:
                    v, t, g, w = block
                    parts = [(t, g)]
                m = len(v)
                for t, g in parts:
                    c, free = self.columns(t)
                    r = np.broadcast_to((offset + np.arange(m))[:, None], c.shape)
                    rows.append(r[free])
                    cols.append(c[free])
                    data.append(g[free])
                vals.append(v)
                weights.append(np.full(m, w))
                offset += m
            cat = lambda xs, dt=float: np.concatenate(xs).astype(dt) if xs else np.zeros(0, dt)  # noqa: E731
            return cat(vals), cat(rows, int), cat(cols, int), cat(data), cat(weights)

        v, ar, ac, av, w = stack(hinge, True)
        h, br, bc, bv, u = stack(absolute, False)
        return Linear(v, ar, ac, av, w, h, br, bc, bv, u)
