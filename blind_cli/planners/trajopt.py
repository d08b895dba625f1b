"""Guided TrajOpt (paper Sec. III-A) and plain TrajOpt (P-TrajOpt): sequential convex optimisation.

The problem, eq. (1) of the paper, over waypoints x_0 … x_T in the planning joints::

    minimise_{x_0..x_T}   Σ_{t=0}^{T-1} ‖x_{t+1} − x_t‖²                                (1a)
    subject to            x_0 = x_St                                                  (1b)
                          x_T = x_G                                                   (1c)
                          sd(A_it, O_j) ≥ d_s   ∀ i, j, t                             (1d)
                          F_k⁻¹ FK(x_τ) = 0     ∀ (k, τ) ∈ P                          (1e)
                          lower ≤ x_t ≤ upper   (joint limits)

A_it are the robot's collision spheres at waypoint t AND swept from t to t+1 (TrajOpt's
continuous collision: the convex hull of a sphere at t and t+1, a capsule), O_j the boxes of
the SENSED map, d_s the safe distance. Self-collision (sphere pairs of the robot) is a further
(1d)-type constraint. (1e) is split into position p(x_τ) − p_k = 0 and orientation
log3(R_kᵀ R(x_τ)) = 0 (weighted by ``orientation_weight``; dropped with ``position_only``).
Plain TrajOpt is the same problem without (1e).

How it is solved (Schulman et al., TrajOpt, IJRR 2014, Alg. 1): x_0 and x_T are eliminated;
around the current trajectory x̄ every non-convex term is linearised (sd ≈ sd₀ + nᵀJ Δx; for a
swept sphere sd ≈ sd₀ + (1−s) nᵀJ_t Δx_t + s nᵀJ_{t+1} Δx_{t+1}; pose error e ≈ e₀ + J_e Δx),
inequalities enter as hinge penalties μ·max(0, d_s − sd) and equalities as ℓ1 penalties μ·|e|,
both through slack variables, and the convex model (1a) + penalties is minimised in one sparse
QP inside a box trust region |Δx| ≤ δ. A step is kept when the true merit improves by at least
``improve_ratio_threshold`` of what the model promised (δ ×``trust_expand_ratio``), else δ
shrinks (×``trust_shrink_ratio``). When the model stops improving while constraints are still
violated, μ is raised ×``penalty_increase`` (at most ``max_penalty_increases`` times).

Two additions to TrajOpt, both measured on fetch_box (benchmarks/bench_trajopt.py): after each
QP step the guidance waypoints get one Gauss–Newton correction toward the pose error the model
predicted (a second-order correction; without it the O(Δ²) pose residual of each step piles up
and the trust box collapses: median 40 instead of ~10 iterations), and the guided initial
trajectory runs through the vertices' stored configurations moved onto one branch
(:func:`nearest_twins`), each optionally re-solved by IK (``init_ik``). Only the pairs within ``check_distance`` of
the safe distance enter the QP; a Lipschitz bound picks them without computing the rest.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import pinocchio as pin
import scipy.sparse as sp
from pydantic import BaseModel, ConfigDict, Field, field_validator

from blind_cli.collision import sphere_box_pairs_sd, swept_pairs_sd
from blind_cli.contracts import Guidance, PlanningProblem, PlanResult
from blind_cli.errors import BlindError

KINDS = ("collision", "swept_collision", "self_collision", "pose_position", "pose_orientation", "joint_limits")


# ----------------------------------------------------------------------------------------------
# the terms of eq. (1), evaluated and linearised at one trajectory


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


def smoothness_hessian(T: int, d: int) -> sp.csc_matrix:
    """H with (1a) = const + gᵀΔ + ΔᵀHΔ over the free waypoints x_1 … x_{T-1} (x_0, x_T fixed)."""
    n = T - 1
    tri = sp.diags([2.0 * np.ones(n), -np.ones(n - 1), -np.ones(n - 1)], [0, 1, -1])
    return sp.kron(tri, sp.identity(d), format="csc")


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


# ----------------------------------------------------------------------------------------------
# the convex subproblem


class ConvexQP:
    """The QP of one SCP iteration over z = [Δ, t (hinge slacks), e (ℓ1 slacks)]::

        min  ΔᵀHΔ + gᵀΔ + μ Σ w t + μ Σ u e
        s.t. v + AΔ ≤ t,   −e ≤ h + BΔ ≤ e,   t, e ≥ 0,
             max(lower − x̄, −δ) ≤ Δ ≤ min(upper − x̄, δ)            (joint limits ∩ trust box)

    Only the trust box changes between solves of one linearisation, so the matrices are built once.
    """

    def __init__(self, H2: sp.csc_matrix, grad: np.ndarray, linear: Linear, mu: float):
        nf = H2.shape[0]
        mh, me = len(linear.v), len(linear.h)
        nz = nf + mh + me
        self.nf = nf
        # the slack columns of P are empty: pad the constant Hessian's column pointers
        self.P = sp.csc_matrix((H2.data, H2.indices, np.concatenate([H2.indptr, np.full(mh + me, H2.nnz)])),
                               shape=(nz, nz))
        self.q = np.concatenate([grad, mu * linear.w, mu * linear.u])
        th = nf + np.arange(mh)
        te = nf + mh + np.arange(me)
        rows = np.concatenate([linear.a_rows, np.arange(mh),
                               mh + linear.b_rows, mh + np.arange(me),
                               mh + me + linear.b_rows, mh + me + np.arange(me)])
        cols = np.concatenate([linear.a_cols, th, linear.b_cols, te, linear.b_cols, te])
        vals = np.concatenate([linear.a_vals, -np.ones(mh), linear.b_vals, -np.ones(me),
                               -linear.b_vals, -np.ones(me)])
        self.G = sp.csc_matrix((vals, (rows, cols)), shape=(mh + 2 * me, nz))
        self.hvec = np.concatenate([-linear.v, -linear.h, linear.h])
        self.slack_lb = np.zeros(mh + me)
        self.slack_ub = np.full(mh + me, np.inf)

    def solve(self, lo: np.ndarray, hi: np.ndarray, solver: str) -> np.ndarray | None:
        """Δ of the QP with bounds lo ≤ Δ ≤ hi, or None when the solver finds no solution."""
        from qpsolvers import Problem, solve_problem

        lb = np.concatenate([lo, self.slack_lb])
        ub = np.concatenate([hi, self.slack_ub])
        G = self.G if self.G.shape[0] else None
        hv = self.hvec if self.G.shape[0] else None
        try:
            sol = solve_problem(Problem(self.P, self.q, G, hv, None, None, lb, ub), solver=solver)
        except Exception:  # a solver crash is a failed step, never a failed plan
            return None
        if not sol.found or sol.x is None or not np.all(np.isfinite(sol.x)):
            return None  # found=False comes with a garbage x (NOTES-deps.md)
        return sol.x[: self.nf]


# ----------------------------------------------------------------------------------------------
# the planner


@dataclass
class Attempt:
    """One run of the SCP from one initial trajectory."""

    evaluation: Evaluation
    iterations: int
    solver_failed: bool

    def feasible(self, tol: float) -> bool:
        return max(self.evaluation.violations.values()) <= tol


class TrajOpt:
    """Guided TrajOpt (guidance given) and plain TrajOpt (guidance None) for eq. (1)."""

    class Options(BaseModel):
        """Defaults follow TrajOpt's BasicTrustRegionSQP (trajopt/sco/optimizers.cpp), except
        μ₀ = 20 (TrajOpt 10; the paper's range is 10–20: fewer penalty rounds with guidance) and
        40 iterations (TrajOpt 50)."""

        model_config = ConfigDict(extra="forbid")

        trust_box_size: float = Field(default=0.1, gt=0, description="initial trust box half-width δ (rad)")
        min_trust_box_size: float = Field(default=1e-4, gt=0, description="converged once δ is below this")
        trust_shrink_ratio: float = Field(default=0.1, gt=0, lt=1, description="δ factor after a rejected step")
        trust_expand_ratio: float = Field(default=1.5, ge=1, description="δ factor after an accepted step")
        improve_ratio_threshold: float = Field(
            default=0.25, gt=0, lt=1, description="accept a step when true/model merit improvement exceeds this")
        min_approx_improve: float = Field(default=1e-4, ge=0, description="converged once the model improves less")
        max_iterations: int = Field(default=40, gt=0, description="linearisations (SCP iterations) per attempt")
        initial_penalty: float = Field(default=20.0, gt=0, description="μ₀, penalty coefficient of the constraints")
        penalty_increase: float = Field(default=10.0, gt=1, description="μ factor while constraints are violated")
        max_penalty_increases: int = Field(default=5, ge=0, description="how often μ may be raised")
        constraint_tolerance: float = Field(default=1e-4, gt=0, description="largest violation counted as satisfied")
        collision_coeff: float = Field(default=1.0, gt=0, description="weight of collision hinge terms")
        pose_coeff: float = Field(default=1.0, gt=0, description="weight of the guidance pose ℓ1 terms (per m)")
        orientation_weight: float = Field(default=1.0, ge=0, description="weight of the orientation error (m per rad)")
        position_only: bool = Field(default=False, description="enforce guidance positions only, not orientations")
        check_distance: float = Field(
            default=0.04, ge=0, description="pairs closer than d_s + this enter the QP (TrajOpt: dist_pen + 0.04)")
        self_safe_distance: float = Field(default=0.01, ge=0, description="clearance between robot spheres (m)")
        swept: bool = Field(default=True, description="continuous collision between waypoints (swept spheres)")
        qp_solver: str = Field(default="piqp", description="qpsolvers solver name")
        pose_correction: bool = Field(
            default=True, description="second-order correction: a Gauss-Newton step back onto the guidance poses after each QP step")
        reference_weight: float = Field(
            default=0.0, ge=0,
            description="guided: weight of Σ‖x_t − x̄_t‖² toward the initial trajectory through the "
                        "vertices' demonstrated configurations (0: eq. (1a) alone)")
        init_ik: Literal["off", "line", "chain"] = Field(
            default="line",
            description="guided initial trajectory: the vertices' stored configurations (off), or each guidance pose "
                        "re-solved by IK seeded on the start-goal line (line) or at the previous pose's configuration (chain)")
        restarts: int = Field(default=2, ge=0, description="retries from a perturbed initial trajectory")
        random_init_blend: float = Field(
            default=0.5, ge=0, le=1,
            description="plain mode / restarts: mid-time waypoint moved this far toward a random configuration")
        validate_joint_step: float = Field(default=0.05, gt=0, description="dense validation joint step (rad)")
        validate_point_step: float = Field(default=0.03, gt=0, description="dense validation sphere step (m)")

        @field_validator("init_ik", mode="before")
        @classmethod
        def _init_ik_bool(cls, value):  # the earlier boolean form: true = line, false = off
            return {True: "line", False: "off"}.get(value, value) if isinstance(value, bool) else value

    def __init__(self, options: "TrajOpt.Options | None" = None, scenario=None):
        import qpsolvers

        self.options = options if options is not None else TrajOpt.Options()
        self.scenario = scenario
        if self.options.qp_solver not in qpsolvers.available_solvers:
            raise BlindError(f"planner.options.qp_solver: {self.options.qp_solver!r} is not installed; "
                             f"available: {', '.join(sorted(qpsolvers.available_solvers))}")

    # -- initial trajectories --------------------------------------------------------------

    @staticmethod
    def straight_line(start: np.ndarray, goal: np.ndarray, n: int) -> np.ndarray:
        s = np.linspace(0.0, 1.0, n)[:, None]
        return (1.0 - s) * start + s * goal

    def guided_initial(self, problem: PlanningProblem, guidance: Guidance, rng: np.random.Generator) -> np.ndarray:
        """Through one configuration per guidance pose at its timestep, linearly in between.

        The vertices' stored configurations come from other demonstrations, often on another IK
        branch than this problem's start and goal (a roll joint π away), which would make the
        initial trajectory jump several radians in one step. With ``init_ik`` each pose is
        re-solved by IK seeded where the start→goal line is at τ_k, keeping the branch of the
        neighbours; the stored configuration is kept when that IK fails.
        """
        T = problem.waypoints - 1
        tau = np.asarray(guidance.timesteps, dtype=int)
        if len(tau) < 2 or tau[0] != 0 or tau[-1] != T or np.any(np.diff(tau) <= 0):
            raise BlindError(f"guidance timesteps must rise strictly from 0 to T={T}, got {tau.tolist()}")
        Q = np.array(guidance.configurations, dtype=float)
        Q[0], Q[-1] = problem.start, problem.goal
        Q = nearest_twins(problem.robot, Q, tau)
        if self.options.init_ik == "line":
            line = self.straight_line(Q[0], Q[-1], T + 1)
            for k in range(1, len(tau) - 1):  # one IK per guidance pose, K is small
                q = problem.robot.ik(guidance.poses[k], rng, seed_q=line[tau[k]],
                                     position_only=self.options.position_only, attempts=1)
                if q is not None:
                    Q[k] = q
        elif self.options.init_ik == "chain":
            Q = self.chained(problem, guidance, Q, tau, rng)
        t = np.arange(T + 1)
        k = np.clip(np.searchsorted(tau, t, side="right") - 1, 0, len(tau) - 2)
        s = ((t - tau[k]) / (tau[k + 1] - tau[k]))[:, None]
        return (1.0 - s) * Q[k] + s * Q[k + 1]

    def chained(self, problem: PlanningProblem, guidance: Guidance, Q: np.ndarray, tau: np.ndarray,
                rng: np.random.Generator) -> np.ndarray:
        """Each inner guidance pose solved by IK twice, along a chain from the start (seeded at the
        previous pose's solution) and along one back from the goal; per pose the candidates are
        those two and the stored configuration's twins, and the shortest trajectory through them
        wins (:func:`shortest_through`). The backward chain keeps the last poses on the goal's
        branch, so the arm does not switch branches in the final segment."""
        robot, K = problem.robot, len(Q)

        def solve(k, seed):
            return robot.ik(guidance.poses[k], rng, seed_q=seed, position_only=self.options.position_only, attempts=1)

        forward, backward = Q.copy(), Q.copy()
        for k in range(1, K - 1):
            q = solve(k, forward[k - 1])
            forward[k] = q if q is not None else Q[k]
        for k in range(K - 2, 0, -1):
            q = solve(k, backward[k + 1])
            backward[k] = q if q is not None else Q[k]
        options = [Q[:1]] + [np.vstack([forward[k], backward[k], twins_of(robot, Q[k])])
                             for k in range(1, K - 1)] + [Q[-1:]]
        return shortest_through(options, tau)

    def perturbed(self, problem: PlanningProblem, X: np.ndarray, rng: np.random.Generator, tries: int = 20) -> np.ndarray:
        """X with its mid-time waypoint pulled toward a random configuration, a hat in between.

        The moved waypoint is drawn again (up to ``tries`` times) while it collides on the sensed
        map or with itself: a start inside an obstacle is the local minimum SCP cannot leave.
        """
        from blind_cli.collision import robot_clearance, self_clearance

        robot, T = problem.robot, len(X) - 1
        hat = 1.0 - np.abs(np.arange(T + 1) - T / 2.0) / (T / 2.0)
        for _ in range(tries):
            shift = self.options.random_init_blend * (robot.random_configuration(rng) - X[T // 2])
            mid = np.clip(X[T // 2] + shift, robot.lower, robot.upper)[None]
            if (robot_clearance(robot, mid, problem.sensed.boxes)[0] >= problem.safe_distance
                    and self_clearance(robot, mid)[0] >= self.options.self_safe_distance):
                break
        return X + hat[:, None] * shift

    # -- the SCP ------------------------------------------------------------------------------

    def optimise(self, terms: Terms, X0: np.ndarray, timer: Timer) -> Attempt:
        """TrajOpt's penalty / trust-region SCP from X0 (x_0 and x_T are never moved)."""
        o = self.options
        T, d = terms.T, terms.d
        H = smoothness_hessian(T, d)
        w_ref = o.reference_weight if terms.reference is not None else 0.0
        if w_ref:
            H = (H + w_ref * sp.identity(H.shape[0], format="csc")).tocsc()
        H2 = (2.0 * H).tocsc()  # qpsolvers minimises ½ zᵀPz + qᵀz
        lower = np.tile(terms.lower, T - 1)
        upper = np.tile(terms.upper, T - 1)
        X = X0.copy()
        X[1:T] = np.clip(X[1:T], terms.lower, terms.upper)
        current = terms.evaluate(X)
        mu, delta, iterations, failed = o.initial_penalty, o.trust_box_size, 0, False
        for _ in range(o.max_penalty_increases + 1):
            while iterations < o.max_iterations:
                iterations += 1
                xbar = current.X[1:T].ravel()
                grad = 2.0 * (H @ xbar)
                grad[:d] -= 2.0 * current.X[0]  # the fixed ends enter (1a) linearly
                grad[-d:] -= 2.0 * current.X[T]
                if w_ref:  # H already holds w_ref·I: remove its x̄ part, keep −2w·ref
                    grad -= 2.0 * w_ref * terms.reference[1:T].ravel()
                qp = ConvexQP(H2, grad, current.linear, mu)
                merit = current.merit(mu)
                accepted = False
                converged = False
                while delta >= o.min_trust_box_size:
                    tic = time.perf_counter()
                    step = qp.solve(np.maximum(lower - xbar, -delta), np.minimum(upper - xbar, delta), o.qp_solver)
                    timer.qp += time.perf_counter() - tic
                    if step is None:
                        failed = True
                        delta *= o.trust_shrink_ratio
                        continue
                    failed = False
                    model = (current.cost + grad @ step + step @ (H @ step)
                             + mu * current.linear.model_penalty(step))
                    approx = merit - model
                    if approx < o.min_approx_improve:
                        converged = True
                        break
                    X = current.X.copy()
                    X[1:T] = np.clip(xbar + step, lower, upper).reshape(T - 1, d)
                    if o.pose_correction:
                        X = terms.project_poses(X, current.linear.absolute_model(step))
                    candidate = terms.evaluate(X)
                    if (merit - candidate.merit(mu)) / approx < o.improve_ratio_threshold:
                        delta *= o.trust_shrink_ratio
                    else:
                        current, accepted = candidate, True
                        delta *= o.trust_expand_ratio
                        break
                if converged or not accepted:
                    break
            if max(current.violations.values()) <= o.constraint_tolerance or iterations >= o.max_iterations:
                break
            mu *= o.penalty_increase
            delta = max(delta, o.min_trust_box_size / o.trust_shrink_ratio * 1.5)
        return Attempt(current, iterations, failed)

    def plan(self, problem: PlanningProblem, guidance: Guidance | None, rng: np.random.Generator) -> PlanResult:
        """Eq. (1) for one problem (guided when ``guidance`` is given), from the sensed map only.

        Plain mode starts from a seeded random trajectory (the straight line with its middle
        pulled toward a random collision-free configuration); guided mode from the guidance.
        Up to ``restarts`` more attempts start from perturbed trajectories while the result is
        infeasible or not free on the sensed map (dense validation); the best is returned, its
        ``iterations`` and ``timings`` counting every attempt.
        """
        from blind_cli import collision

        o = self.options
        timer = Timer()
        start, goal = np.asarray(problem.start, float), np.asarray(problem.goal, float)
        n = int(problem.waypoints)
        if n < 3:
            raise BlindError(f"planner.waypoints must be at least 3, got {n}")
        base = (self.guided_initial(problem, guidance, rng) if guidance is not None
                else self.straight_line(start, goal, n))
        terms = Terms(problem, guidance, o, timer, reference=base)
        best: Attempt | None = None
        best_valid, iterations = False, 0
        for attempt in range(o.restarts + 1):
            X0 = base if guidance is not None and attempt == 0 else self.perturbed(problem, base, rng)
            result = self.optimise(terms, X0, timer)
            iterations += result.iterations
            tic = time.perf_counter()
            valid, _ = collision.path_is_free(problem.robot, result.evaluation.X, problem.sensed.boxes, 0.0,
                                              o.validate_joint_step, o.validate_point_step)
            timer.collision += time.perf_counter() - tic
            if best is None or _better(result, valid, best, best_valid, o.constraint_tolerance):
                best, best_valid = result, bool(valid)
            if best.feasible(o.constraint_tolerance) and best_valid:
                break
        ev = best.evaluation
        if best.feasible(o.constraint_tolerance):
            status = PlanResult.CONVERGED
        elif best.solver_failed:
            status = PlanResult.FAILURE
        else:
            status = PlanResult.VIOLATION
        return PlanResult(waypoints=ev.X, status=status, violations=dict(ev.violations),
                          iterations=iterations, timings=timer.totals(), valid_on_sensed_map=best_valid)


def nearest_twins(robot, Q: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Q (K,d) with every inner configuration replaced by the twin (same end-effector pose,
    ``robot.equivalent_configurations``) that makes the piecewise-linear trajectory through them
    shortest in (1a), Σ_k ‖q_{k+1} − q_k‖² / (τ_{k+1} − τ_k); Viterbi over the twins, ends fixed.

    Vertices from different demonstrations sit on different twins: a forearm roll π away would
    make the initial trajectory spin the wrist through the box between two guidance poses.
    """
    if len(Q) < 3:
        return Q
    return shortest_through([Q[:1]] + [twins_of(robot, q) for q in Q[1:-1]] + [Q[-1:]], tau)


def twins_of(robot, q: np.ndarray) -> np.ndarray:
    """(m,d) ``robot.equivalent_configurations(q)``; just ``q`` for a robot that has none."""
    twins = getattr(robot, "equivalent_configurations", None)
    return twins(q) if twins is not None else np.asarray(q, dtype=float)[None]


def shortest_through(options: list[np.ndarray], tau: np.ndarray) -> np.ndarray:
    """One configuration per guidance vertex from its candidates ``options[k]`` (m_k,d), the first
    and last lists holding the fixed start and goal: the choice minimising (1a) of the
    piecewise-linear trajectory, Σ_k ‖q_{k+1} − q_k‖² / (τ_{k+1} − τ_k), by Viterbi."""
    gap = np.diff(np.asarray(tau, dtype=float))
    cost, back = np.zeros(1), []
    for k in range(1, len(options)):
        step = ((options[k][None, :, :] - options[k - 1][:, None, :]) ** 2).sum(axis=2) / gap[k - 1]
        total = cost[:, None] + step  # (previous twin, this twin)
        back.append(total.argmin(axis=0))
        cost = total.min(axis=0)
    pick = [0]
    for b in reversed(back):
        pick.append(int(b[pick[-1]]))
    pick = pick[::-1]
    return np.array([options[k][i] for k, i in enumerate(pick)])


def _better(a: Attempt, a_valid: bool, b: Attempt, b_valid: bool, tol: float) -> bool:
    """Feasible and valid first, then the smaller penalty, then the shorter path."""
    key = lambda r, v: (not r.feasible(tol), not v, r.evaluation.penalty, r.evaluation.cost)  # noqa: E731
    return key(a, a_valid) < key(b, b_valid)
