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

The package, one concern per module: :mod:`.terms` (the costs and constraints of eq. (1), each a
composable object that linearises itself at a trajectory), :mod:`.evaluation` (the terms of one
problem evaluated and assembled into the QP's linear model), :mod:`.qp` (the convex subproblem),
:mod:`.sqp` (the trust-region / penalty loop), :mod:`.initial` (initial trajectories and the
IK-branch Viterbi), :mod:`.planner` (the ``TrajOpt`` plugin and its ``Options``; its
``problem_terms`` lists the terms, so a planner with one more term overrides only that).
"""

from blind_cli.planners.trajopt.evaluation import Evaluation, Linear, Terms  # noqa: F401
from blind_cli.planners.trajopt.initial import nearest_twins, shortest_through, straight_line, twins_of  # noqa: F401
from blind_cli.planners.trajopt.planner import TrajOpt  # noqa: F401
from blind_cli.planners.trajopt.qp import ConvexQP  # noqa: F401
from blind_cli.planners.trajopt.sqp import Attempt, optimise  # noqa: F401
from blind_cli.planners.trajopt.terms import (  # noqa: F401
    KINDS,
    BoxCollision,
    Chain,
    GuidanceTube,
    JointLimits,
    JointVelocityCost,
    JointVelocityLimit,
    Point,
    PoseOrientation,
    PosePosition,
    QuadraticCost,
    ReferenceCost,
    Rows,
    SelfCollision,
    SweptBoxCollision,
    SweptSelfCollision,
    Term,
    Timer,
    closest_on_motion,
    distances,
    eq1_terms,
    jlog3,
    log3,
    path_cost,
    smoothness_hessian,
)
