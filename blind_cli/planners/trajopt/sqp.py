"""TrajOpt's penalty / trust-region sequential convex optimisation (Schulman et al., IJRR 2014,
Alg. 1) of eq. (1) from one initial trajectory: linearise (:mod:`.terms`), solve the convex model
in the trust box (:mod:`.qp`), keep or shrink, raise the penalty while constraints stay violated."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from blind_cli.contracts import PlanResult, TimeBudget
from blind_cli.planners.trajopt.evaluation import Evaluation, Terms
from blind_cli.planners.trajopt.qp import ConvexQP
from blind_cli.planners.trajopt.terms import CLEARANCE_KINDS, Timer

if TYPE_CHECKING:  # pragma: no cover
    from blind_cli.planners.trajopt.planner import TrajOpt


@dataclass
class Attempt:
    """One run of the SCP from one initial trajectory."""

    evaluation: Evaluation
    iterations: int
    solver_failed: bool
    timed_out: bool = False  # the time budget ended it
    iteration_limit: bool = False  # it stopped at ``max_iterations`` with a constraint still violated

    def feasible(self, tol: float) -> bool:
        return max(self.evaluation.violations.values()) <= tol

    def clear(self, tol: float) -> bool:
        """Every constraint but the guidance poses within ``tol``: clearances and joint limits."""
        v = self.evaluation.violations
        return max((v.get(k, 0.0) for k in CLEARANCE_KINDS), default=0.0) <= tol

    def status(self, valid: bool, tol: float) -> str:
        """What this attempt's trajectory is (``valid``: free on the sensed map under the dense check),
        or why the SQP stopped short of a solution: the first of :attr:`PlanResult.STATUSES` that holds."""
        if valid and self.feasible(tol):
            return PlanResult.CONVERGED
        if self.timed_out:
            return PlanResult.TIMEOUT
        if valid:
            return PlanResult.POSE_TOLERANCE if self.clear(tol) else PlanResult.CLEARANCE
        if self.solver_failed:
            return PlanResult.FAILURE
        return PlanResult.ITERATION_LIMIT if self.iteration_limit else PlanResult.COLLISION


def optimise(
    terms: Terms, X0: np.ndarray, options: TrajOpt.Options, timer: Timer, budget: TimeBudget | None = None
) -> Attempt:
    """TrajOpt's penalty / trust-region SCP from X0 (x_0 and x_T are never moved); with a
    ``budget``, no linearisation starts after it has expired."""
    o = options
    T, d = terms.T, terms.d
    H = terms.hessian()
    H2 = (2.0 * H).tocsc()  # qpsolvers minimises ½ zᵀPz + qᵀz
    lower = np.tile(terms.lower, T - 1)
    upper = np.tile(terms.upper, T - 1)
    X = X0.copy()
    X[1:T] = np.clip(X[1:T], terms.lower, terms.upper)
    current = terms.evaluate(X)
    mu, delta, iterations, failed, timed_out = o.initial_penalty, o.trust_box_size, 0, False, False
    for _ in range(o.max_penalty_increases + 1):
        while iterations < o.max_iterations:
            if budget is not None and budget.expired():
                timed_out = True
                break
            iterations += 1
            xbar = current.X[1:T].ravel()
            grad = terms.gradient(H, current.X)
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
                model = current.quadratic + grad @ step + step @ (H @ step) + current.linear.model_penalty(step, mu)
                approx = merit - model
                if approx < o.min_approx_improve or approx < o.min_approx_improve_frac * abs(merit):
                    converged = True
                    break
                X = current.X.copy()
                X[1:T] = np.clip(xbar + step, lower, upper).reshape(T - 1, d)
                if o.pose_correction:
                    X = terms.project_poses(X, current.linear, step)
                candidate = terms.evaluate(X)
                if (merit - candidate.merit(mu)) / approx < o.improve_ratio_threshold:
                    delta *= o.trust_shrink_ratio
                else:
                    current, accepted = candidate, True
                    delta *= o.trust_expand_ratio
                    break
            if converged or not accepted:
                break
        if max(current.violations.values()) <= o.constraint_tolerance or iterations >= o.max_iterations or timed_out:
            break
        mu *= o.penalty_increase
        delta = max(delta, o.min_trust_box_size / o.trust_shrink_ratio * 1.5)
    violated = max(current.violations.values()) > o.constraint_tolerance
    return Attempt(current, iterations, failed, timed_out, violated and iterations >= o.max_iterations)


def better(a: Attempt, a_valid: bool, b: Attempt, b_valid: bool, tol: float) -> bool:
    """The better status first (:attr:`PlanResult.STATUSES`), then the smaller penalty, then the shorter path."""
    rank = PlanResult.STATUSES.index
    key = lambda r, v: (rank(r.status(v, tol)), r.evaluation.penalty, r.evaluation.cost)  # noqa: E731
    return key(a, a_valid) < key(b, b_valid)
