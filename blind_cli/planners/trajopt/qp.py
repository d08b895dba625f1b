"""The convex subproblem of one SQP iteration: the quadratic costs ((1a) and any other) as a
constant sparse Hessian plus the linearised terms' penalties through slack variables, solved by a
qpsolvers backend (piqp by default)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from blind_cli.planners.trajopt.evaluation import Linear


class ConvexQP:
    """The QP of one SCP iteration over z = [Δ, t (hinge slacks), e (ℓ1 slacks)]::

        min  ΔᵀHΔ + gᵀΔ + μ Σ w t + μ Σ u e      (costs' rows without the μ)
        s.t. v + AΔ ≤ t,   −e ≤ h + BΔ ≤ e,   t, e ≥ 0,
             max(lower − x̄, −δ) ≤ Δ ≤ min(upper − x̄, δ)            (joint limits ∩ trust box)

    Only the trust box changes between solves of one linearisation, so the matrices are built once.
    Every solver, piqp (the default) included, is called through qpsolvers, one fresh setup per
    solve. (Calling piqp directly saved ~10 % of the QP time, 3 % of a guided plan — 173 against
    176 ms on 10 fetch_box problems, benchmarks/bench_trajopt.py — not worth a second path; piqp's
    ``update`` of the bounds alone after a rejected step moves solutions by up to 2e-7, the
    solver's tolerance, which would change the plans of tests/test_trajopt_reference.py.)
    """

    def __init__(self, H2: sp.csc_matrix, grad: np.ndarray, linear: Linear, mu: float):
        nf = H2.shape[0]
        mh, me = len(linear.v), len(linear.h)
        nz = nf + mh + me
        self.nf = nf
        # the slack columns of P are empty: pad the constant Hessian's column pointers
        self.P = sp.csc_matrix(
            (H2.data, H2.indices, np.concatenate([H2.indptr, np.full(mh + me, H2.nnz)])), shape=(nz, nz)
        )
        self.q = np.concatenate([grad, *linear.weights(mu)])  # constraints weighted ×μ, costs as they are
        th = nf + np.arange(mh)
        te = nf + mh + np.arange(me)
        rows = np.concatenate(
            [
                linear.a_rows,
                np.arange(mh),
                mh + linear.b_rows,
                mh + np.arange(me),
                mh + me + linear.b_rows,
                mh + me + np.arange(me),
            ]
        )
        cols = np.concatenate([linear.a_cols, th, linear.b_cols, te, linear.b_cols, te])
        vals = np.concatenate([linear.a_vals, -np.ones(mh), linear.b_vals, -np.ones(me), -linear.b_vals, -np.ones(me)])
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
            return None  # found=False comes with a garbage x (docs/dependencies.md)
        return sol.x[: self.nf]
