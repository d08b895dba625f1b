"""The terms of one problem composed: evaluated at a trajectory and assembled, term by term, into
the linear model the QP of :mod:`.qp` is built from (TrajOpt's penalty model of eq. (1))."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

from blind_cli.contracts import Guidance, PlanningProblem
from blind_cli.planners.trajopt.terms import KINDS, Point, QuadraticCost, Rows, Term, Timer, eq1_terms

if TYPE_CHECKING:  # pragma: no cover
    from blind_cli.planners.trajopt.planner import TrajOpt


@dataclass
class Linear:
    """The non-convex terms linearised at x̄ over the free variables Δ (flattened x_1 … x_{T-1}).

    Hinge rows (inequalities, violated when positive): max(0, v + A Δ), weight w.
    Absolute rows (equalities): |h + B Δ|, weight u. A and B are COO triplets. ``w_mu`` and
    ``u_mu`` mark the rows of constraints, whose weight the SQP multiplies by the penalty μ;
    ``blocks`` names each term's rows: name → ("hinge" | "abs", first row, end row).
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
    w_mu: np.ndarray = None  # type: ignore[assignment]
    u_mu: np.ndarray = None  # type: ignore[assignment]
    blocks: dict[str, tuple[str, int, int]] = field(default_factory=dict)

    def __post_init__(self):
        self.w_mu = np.ones(len(self.v), bool) if self.w_mu is None else self.w_mu
        self.u_mu = np.ones(len(self.h), bool) if self.u_mu is None else self.u_mu

    def absolute_model(self, delta: np.ndarray) -> np.ndarray:
        """The linearised equality residuals h + BΔ at a step Δ."""
        return self.h + np.bincount(self.b_rows, self.b_vals * delta[self.b_cols], minlength=len(self.h))

    def hinge_model(self, delta: np.ndarray) -> np.ndarray:
        """The linearised inequality values v + AΔ at a step Δ."""
        return self.v + np.bincount(self.a_rows, self.a_vals * delta[self.a_cols], minlength=len(self.v))

    def penalties(self, hinge: np.ndarray, absolute: np.ndarray) -> tuple[float, float]:
        """(the costs' part, the constraints' part) of Σ w·max(0, hinge) + Σ u·|absolute|."""

        def part(w_rows, u_rows):
            return float(self.w[w_rows] @ np.maximum(hinge[w_rows], 0.0) + self.u[u_rows] @ np.abs(absolute[u_rows]))

        return part(~self.w_mu, ~self.u_mu), part(self.w_mu, self.u_mu)

    def model_penalty(self, delta: np.ndarray, mu: float = 1.0) -> float:
        """The linearised penalty at a step Δ: the costs' rows plus μ times the constraints'."""
        costs, constraints = self.penalties(self.hinge_model(delta), self.absolute_model(delta))
        return costs + mu * constraints

    def weights(self, mu: float) -> tuple[np.ndarray, np.ndarray]:
        """The rows' weights in the QP at penalty μ: ×μ on the constraints' rows."""
        return np.where(self.w_mu, mu * self.w, self.w), np.where(self.u_mu, mu * self.u, self.u)


@dataclass
class Evaluation:
    """Everything known about one trajectory: the costs, the constraints' weighted penalty,
    violations, linearisation. ``quadratic`` is the exact quadratic costs' part of ``cost``."""

    X: np.ndarray
    cost: float
    penalty: float
    violations: dict[str, float]
    linear: Linear
    quadratic: float = 0.0

    def merit(self, mu: float) -> float:
        return self.cost + mu * self.penalty


class Terms:
    """The costs and constraints of one problem (eq. (1) by default, :func:`eq1_terms`, plus any
    ``extra`` terms): evaluate and linearise them at X, and the QP's constant Hessian."""

    def __init__(
        self,
        problem: PlanningProblem,
        guidance: Guidance | None,
        options: TrajOpt.Options,
        timer: Timer,
        reference: np.ndarray | None = None,
        terms: tuple[Sequence[QuadraticCost], Sequence[Term]] | None = None,
        extra: Sequence[Term] = (),
    ):
        self.robot = problem.robot
        self.timer = timer
        self.T = problem.waypoints - 1
        self.d = self.robot.dof
        self.lower = np.asarray(self.robot.lower, dtype=float)
        self.upper = np.asarray(self.robot.upper, dtype=float)
        costs, constraints = terms if terms is not None else eq1_terms(problem, guidance, options, reference)
        self.quadratic: list[QuadraticCost] = list(costs)
        self.terms: list[Term] = list(constraints) + list(extra)
        names = [t.name for t in self.quadratic + self.terms]
        if len(set(names)) != len(names):
            raise ValueError(f"two TrajOpt terms share a name: {names}")

    def columns(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Free-variable columns (m,d) of waypoints t (m,), and a mask of the free ones."""
        cols = (t[:, None] - 1) * self.d + np.arange(self.d)
        free = (t > 0) & (t < self.T)
        return cols, np.broadcast_to(free[:, None], cols.shape)

    def rows(self, point: Point, term: Term) -> Rows:
        """One term's rows, its time counted where the term says."""
        if term.timing is None:
            return term.rows(point)
        tic = time.perf_counter()
        out = term.rows(point)
        setattr(self.timer, term.timing, getattr(self.timer, term.timing) + time.perf_counter() - tic)
        return out

    def evaluate(self, X: np.ndarray) -> Evaluation:
        """Every term at X, with its linearisation around X (one vectorised call per term)."""
        point = Point(X, self.robot, self.timer)
        point.spheres()  # first, so its time counts as FK alone, not inside the first term that needs it
        rows = [self.rows(point, term) for term in self.terms]
        violations = dict.fromkeys(KINDS, 0.0)
        for term, r in zip(self.terms, rows):
            if term.constraint:
                violations[term.name] = r.violation
        linear = self.assemble(rows)
        cost_rows, penalty = linear.penalties(linear.v, linear.h)
        quadratic = 0.0
        for q in self.quadratic:
            quadratic += q.value(X)
        return Evaluation(X, quadratic + cost_rows, penalty, violations, linear, quadratic)

    def hessian(self) -> sp.csc_matrix:
        """H of the quadratic costs over the free waypoints (the QP's is 2H)."""
        H = self.quadratic[0].hessian()
        for q in self.quadratic[1:]:
            H = (H + q.hessian()).tocsc()
        return H

    def gradient(self, H: sp.csc_matrix, X: np.ndarray) -> np.ndarray:
        """The quadratic costs' gradient at X over the free waypoints, 2HX̄ + b."""
        grad = 2.0 * (H @ X[1 : self.T].ravel())
        for q in self.quadratic:
            q.add_linear(grad, X)
        return grad

    def project_poses(self, X: np.ndarray, linear: Linear, delta: np.ndarray, damping: float = 1e-6) -> np.ndarray:
        """Second-order correction (Nocedal & Wright §18.3): one Gauss–Newton step of every
        waypoint of the ``second_order`` terms (the guidance poses) toward the residual the QP
        model predicted for them at the step ``delta`` (the rows h + BΔ),
        x_τ ← x_τ − Jᵀ(JJᵀ + λI)⁻¹ (e − e_model).

        A QP step meets its linearised (1e) only to first order; without this the O(Δ²)
        residual of every accepted step piles up, the ratio test then rejects steps and the
        trust box collapses. Aiming at the model's residual (not at zero) keeps the trade-off
        the QP made where a pose conflicts with a collision constraint.
        """
        terms = [t for t in self.terms if t.second_order]
        if not terms:
            return X
        model = linear.absolute_model(delta)
        point = Point(X, self.robot, self.timer)
        e, g, ts = [], [], []
        for term in terms:
            r = self.rows(point, term)
            ((t, grad),) = r.parts  # one waypoint per row
            _, first, end = linear.blocks[term.name]
            e.append(r.values - model[first:end])
            g.append(grad)
            ts.append(t)
        t = np.concatenate(ts)
        order = np.argsort(t, kind="stable")  # rows grouped by waypoint, in term order within one
        steps, counts = np.unique(t, return_counts=True)
        if len(steps) == 0 or np.any(counts != counts[0]):
            raise ValueError("second-order terms must cover the same waypoints")
        K, m = len(steps), int(counts[0])
        residual = np.concatenate(e)[order].reshape(K, m)
        J = np.concatenate(g)[order].reshape(K, m, self.d)
        JJt = J @ J.transpose(0, 2, 1) + damping * np.eye(m)
        step = -np.einsum("kmd,km->kd", J, np.linalg.solve(JJt, residual[..., None])[..., 0])
        X = X.copy()
        X[steps] = np.clip(X[steps] + step, self.lower, self.upper)
        return X

    def assemble(self, rows: list[Rows]) -> Linear:
        """Stack the terms' rows into COO triplets over the free variables (no loops over pairs)."""
        out = {}
        blocks: dict[str, tuple[str, int, int]] = {}
        for penalty in ("hinge", "abs"):
            vals, r_idx, cols, data, weights, scaled, offset = [], [], [], [], [], [], 0
            for term, r in zip(self.terms, rows):
                if term.penalty != penalty:
                    continue
                m = len(r.values)
                for t, g in r.parts:
                    c, free = self.columns(t)
                    ri = np.broadcast_to((offset + np.arange(m))[:, None], c.shape)
                    r_idx.append(ri[free])
                    cols.append(c[free])
                    data.append(g[free])
                vals.append(r.values)
                weights.append(np.full(m, term.coeff))
                scaled.append(np.full(m, term.constraint))
                blocks[term.name] = (penalty, offset, offset + m)
                offset += m
            cat = lambda xs, dt=float: np.concatenate(xs).astype(dt) if xs else np.zeros(0, dt)  # noqa: E731
            out[penalty] = (cat(vals), cat(r_idx, int), cat(cols, int), cat(data), cat(weights), cat(scaled, bool))
        v, ar, ac, av, w, w_mu = out["hinge"]
        h, br, bc, bv, u, u_mu = out["abs"]
        return Linear(v, ar, ac, av, w, h, br, bc, bv, u, w_mu, u_mu, blocks)
