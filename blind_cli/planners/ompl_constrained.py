"""Guided OMPL on constrained state spaces: each leg of the guidance planned inside a tube.

GuidedMP of Alg. 1 line 4 with OMPL's constrained planning (Kingston, Moll & Kavraki,
"Exploring implicit spaces for constrained sampling-based planning", IJRR 2019). The guidance
poses F_0 … F_K (start and goal included) become configurations by IK, and each leg between two
consecutive kept poses F_i → F_j is planned on the manifold

    f(q) = 0,   f(q) = [ e₁ · (p(q) − p_i),  e₂ · (p(q) − p_i),  w · log₃(R_ref(s(q))ᵀ R(q)) ]

where p(q), R(q) are the end effector's position and orientation, u = (p_j − p_i)/L the
direction of the straight segment between the two poses, e₁, e₂ ⊥ u an orthonormal pair (the
position's offset from the segment's line), s(q) = clip(u · (p(q) − p_i) / L, 0, 1) how far
along the segment the end effector is, and R_ref(s) = R_i exp(s log₃(R_iᵀ R_j)) the guidance
orientation slerped along the leg (the orientation rows only with ``orientation: true``).

OMPL accepts a state when ‖f(q)‖ ≤ its constraint tolerance, and that tolerance is the tube's
radius r: every state keeps its end effector within r of the segment's line, and, with the
weight w = r / ``orientation_tolerance``, within that angle of the slerped guidance orientation.
The line is capped at the segment's ends by the validity checker (the end effector within r of
the segment itself), so the tube is the capsule around the segment. The Jacobian is analytic,
from pinocchio (:class:`EndEffector`, as :meth:`Robot.jacobian`: LOCAL_WORLD_ALIGNED): the offset rows are
[e₁; e₂]ᵀ J_v, the orientation rows Jlog₃(E)(Rᵀ J_ω − Eᵀ ω ∂s/∂q) with E = R_refᵀ R, ω =
log₃(R_iᵀ R_j) and ∂s/∂q = uᵀ J_v / L inside the segment.

Validity is the SENSED map's (:class:`blind_cli.planners.ompl.SensedValidity`), during the
search and again on the returned waypoints with the same swept segment test and the same
dense whole-path check as every other plan. OMPL's constrained spaces interpolate along
discrete geodesics (steps of ``delta``), so the solution is interpolated densely, resampled to the
leg's waypoints by joint arc length (choosing geodesic states, which lie on the manifold) and
each waypoint is checked against the constraint with our own forward kinematics.

The legs' ends. Each inner pose has candidate configurations: IK along a chain from the start,
along a chain back from the goal and from the vertex's stored configuration, and every twin of
those (``Robot.equivalent_configurations``), valid on the sensed map. Which one each leg ends in
is a shortest path over the candidates (dynamic programming back from the goal): fewest *branch
switches* first (legs whose straight joint segment leaves the tube: the start's, the
demonstrations' and the goal's IK branches differ, and moving between two branches moves the
end effector far from the guidance), made as early as possible (``switch_early``: before the arm
reaches in among the obstacles near the goal), then the smoothest, Σ‖Δq‖²/Δτ as in (1a). A leg
whose straight segment stays in the tube and is valid is taken as it is ("direct"); otherwise
OMPL plans it in the tube toward the best candidates at once.

A leg that cannot be planned in its tube falls back as ``fallback`` says: the tube ``relax_factor``
times wider (``relax_steps`` times), and/or an unconstrained OMPL leg; ``PlanResult.details["legs"]``
records each leg's mode, the plans it tried and whether it is a switch. A leg that no mode plans
drops its end pose, as the plain guided OMPL planner does.

Determinism: the same seed gives the same plan on any machine at any load. Each OMPL solve is
bounded by WORK, not time (:func:`work_termination`: ``work_per_leg`` validity checks and
constraint evaluations, ``unconstrained_work`` validity checks of a fallback leg), so a solve cut
off by its limit stops at the same state of its search whatever the clock says; and OMPL's
process-wide generator is re-seeded before every solve (:func:`reseed_ompl`) from the plan's own
generator, so a leg depends on its seed alone, not on the plans the process made before. Two
exceptions, both documented in the options: PRM and PRMstar (:data:`THREADED`) are bounded by wall
time (``time_per_leg``) and are not reproducible, and a plan given a ``TimeBudget`` (``blind plan
--time-limit``) may be cut off by it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import pinocchio as pin
from ompl import base as ob, geometric as og, util as ou
from pydantic import BaseModel, ConfigDict, Field, field_validator

from blind_cli.contracts import Guidance, PlanningProblem, PlanResult, TimeBudget
from blind_cli.errors import BlindError
from blind_cli.planners.ompl import (
    GEOMETRIC_PLANNERS,
    THREADED_PLANNERS,
    SensedValidity,
    _rotation_angle,
    plan_on_sensed_map,
    planner_class,
    recheck,
    reseed_ompl,
    simplify,
    subdivide,
)
from blind_cli.planners.trajopt import twins_of

ou.setLogLevel(ou.LogLevel.LOG_WARN)

SPACES = ("projected", "atlas", "tangent-bundle")
#: Bound planners that do not work on OMPL 2.0.1's constrained spaces: AORRTC returned zero-length
#: paths on every Fetch leg tried and did not stop at its time limit on a projected sphere.
UNSUPPORTED = {"AORRTC": "returns zero-length paths and overruns its time limit on constrained spaces (OMPL 2.0.1)"}
#: Planners that never stop on their own before the time limit unless told a first solution is enough.
_OPTIMISING = {"RRTstar", "InformedRRTstar", "SORRTstar", "BITstar", "PRMstar"}
#: PRM and PRMstar grow their roadmap in one thread while a second thread checks it for a solution
#: (OMPL's PRM::solve): a Python termination condition deadlocks them (:mod:`blind_cli.planners.ompl`),
#: so they get ``time_per_leg`` seconds of wall time; and they are not reproducible whatever the
#: condition: the solution thread reads the roadmap when the clock says.
THREADED = THREADED_PLANNERS
#: Wall seconds after which a work-bounded solve stops even with work left: a backstop against a
#: search that hangs, never the bound that decides (a plan's ``TimeBudget`` is the one to set).
BACKSTOP = 60.0
#: In the choice of a leg's end configuration, ends whose cost (rad², :meth:`ConstrainedOMPL.step_costs`
#: plus the cost to go) exceeds the best end's by at most this are tried too.
END_SLACK = 1.0


# --- the end effector's kinematics, one configuration at a time ------------------------------


class EndEffector:
    """Pose and Jacobian of a robot's end effector for ONE configuration in one pinocchio pass.

    OMPL asks for the constraint at one state at a time, tens of thousands of times a plan;
    :meth:`Robot.fk` + :meth:`Robot.jacobian` convert q twice through their batched (n, d) path,
    ~40 µs, where pinocchio's own ``computeFrameJacobian`` (which also places the frame) takes
    ~2 µs. The planning joints' places in pinocchio's q and v are read from the robot's public
    model (continuous joints are stored as (cos, sin)); the data is this object's own.
    """

    def __init__(self, robot):
        model = robot.model
        joints = [model.joints[model.getJointId(name)] for name in robot.joint_names]
        self.model, self.data = model, model.createData()
        self.frame = model.getFrameId(robot.ee_frame)
        self.v_index = np.array([j.idx_v for j in joints])
        rot = np.array([j.nq == 2 for j in joints])
        q_index = np.array([j.idx_q for j in joints])
        self.lin_u, self.lin_q = np.flatnonzero(~rot), q_index[~rot]
        self.rot_u, self.rot_q = np.flatnonzero(rot), q_index[rot]
        self.qp = pin.neutral(model)

    def __call__(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(4,4) pose in the base frame and (6,d) Jacobian [v; ω], LOCAL_WORLD_ALIGNED (as Robot.jacobian)."""
        qp = self.qp
        qp[self.lin_q] = q[self.lin_u]
        angle = q[self.rot_u]
        qp[self.rot_q] = np.cos(angle)
        qp[self.rot_q + 1] = np.sin(angle)
        J = pin.computeFrameJacobian(self.model, self.data, qp, self.frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        return self.data.oMf[self.frame].homogeneous, J[:, self.v_index]

    def positions(self, Q: np.ndarray) -> np.ndarray:
        """(n,3) end-effector positions of configurations (n,d)."""
        return np.array([self(q)[0][:3, 3] for q in np.atleast_2d(Q)])

    def reach(
        self,
        target: np.ndarray,
        seed: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        iterations: int = 100,
        damping: float = 1e-4,
        max_step: float = 0.5,
        tol_pos: float = 1e-3,
        tol_rot: float = 1e-2,
    ) -> tuple[np.ndarray, float, float]:
        """The configuration nearest ``target`` (4,4) that damped Gauss–Newton finds from ``seed``
        within the joint limits, with its position (m) and orientation (rad) errors: an exact IK
        solution when both are within tolerance, else the closest it came (a pose just out of
        reach, e.g. with the torso at its limit, is still approached). Deterministic."""
        q = np.clip(np.asarray(seed, float), lower, upper)
        best = (q, np.inf, np.inf)
        for _ in range(iterations):
            F, J = self(q)
            E = target[:3, :3].T @ F[:3, :3]
            r = np.concatenate([F[:3, 3] - target[:3, 3], pin.log3(E)])
            pos, rot = float(np.linalg.norm(r[:3])), float(np.linalg.norm(r[3:]))
            if pos + rot < best[1] + best[2]:
                best = (q, pos, rot)
            if pos <= tol_pos and rot <= tol_rot:
                break
            A = np.vstack([J[:3], pin.Jlog3(E) @ (F[:3, :3].T @ J[3:])])
            dq = -A.T @ np.linalg.solve(A @ A.T + damping * np.eye(6), r)
            dq *= min(1.0, max_step / (np.abs(dq).max() + 1e-12))
            q = np.clip(q + dq, lower, upper)
        return best


# --- the constraint ----------------------------------------------------------------------------


class TubeConstraint(ob.Constraint):
    """The leg's tube (module docstring): f(q) = 0 is the segment's line (and the slerped
    orientation); OMPL's tolerance, the tube radius, is how far a state may be from it."""

    def __init__(
        self,
        robot,
        start_pose: np.ndarray,
        end_pose: np.ndarray,
        radius: float,
        orientation_tolerance: float | None = None,
        kinematics: EndEffector | None = None,
    ):
        self.robot = robot
        self.kinematics = kinematics if kinematics is not None else EndEffector(robot)
        self.a = np.asarray(start_pose, float)[:3, 3].copy()
        b = np.asarray(end_pose, float)[:3, 3]
        self.length = float(np.linalg.norm(b - self.a))
        if self.length > 1e-9:
            self.u = (b - self.a) / self.length
            # rows of the position residual: a basis of the plane normal to the segment
            self.normal = np.linalg.svd(np.eye(3) - np.outer(self.u, self.u))[0][:, :2].T
        else:  # the two poses share a position: the end effector is held at that point
            self.u, self.normal = np.zeros(3), np.eye(3)
        self.orientation = orientation_tolerance is not None
        self.R_a = np.asarray(start_pose, float)[:3, :3].copy()
        self.omega = pin.log3(self.R_a.T @ np.asarray(end_pose, float)[:3, :3])
        self.weight = radius / orientation_tolerance if orientation_tolerance is not None else 0.0
        self.radius = float(radius)
        co_dim = len(self.normal) + (3 if self.orientation else 0)
        super().__init__(robot.dof, co_dim, float(radius))
        self._key: bytes | None = None
        self.evaluations = 0  # configurations evaluated (work_termination counts them)
        self._f = np.zeros(co_dim)
        self._J = np.zeros((co_dim, robot.dof))

    def along(self, p: np.ndarray) -> np.ndarray:
        """s of positions (…,3): the fraction of the segment at which their projection lies, unclipped."""
        return (p - self.a) @ self.u / self.length if self.length > 1e-9 else np.zeros(p.shape[:-1])

    def segment_distance(self, p: np.ndarray) -> np.ndarray:
        """Distance of positions (…,3) from the segment (not its line)."""
        s = np.clip(self.along(p), 0.0, 1.0)
        return np.linalg.norm(p - (self.a + s[..., None] * self.length * self.u), axis=-1)

    def reference_rotation(self, s: float) -> np.ndarray:
        return self.R_a @ pin.exp3(s * self.omega)

    def _evaluate(self, q) -> tuple[np.ndarray, np.ndarray]:
        """f(q) and its Jacobian, cached for the last q (OMPL asks for both at one state)."""
        q = np.asarray(q, dtype=float)
        key = q.tobytes()
        if key != self._key:
            self.evaluations += 1
            F, J = self.kinematics(q)
            p, R = F[:3, 3], F[:3, :3]
            n = len(self.normal)
            self._f[:n] = self.normal @ (p - self.a)
            self._J[:n] = self.normal @ J[:3]
            if self.orientation:
                s_raw = float(self.along(p))
                s = min(max(s_raw, 0.0), 1.0)
                E = self.reference_rotation(s).T @ R
                body = R.T @ J[3:]
                if 0.0 < s_raw < 1.0:
                    body = body - np.outer(E.T @ self.omega, self.u @ J[:3] / self.length)
                self._f[n:] = self.weight * pin.log3(E)
                self._J[n:] = self.weight * (pin.Jlog3(E) @ body)
            self._key = key
        return self._f, self._J

    def evaluate(self, q) -> tuple[np.ndarray, np.ndarray]:
        """f(q) (co_dim,) and its Jacobian (co_dim, d), from our own FK."""
        f, J = self._evaluate(q)
        return f.copy(), J.copy()

    def function(self, x, out):
        out[:] = self._evaluate(x)[0]

    def jacobian(self, x, out):
        out[:, :] = self._evaluate(x)[1]

    def residual_norms(self, Q: np.ndarray) -> np.ndarray:
        """‖f(q)‖ of configurations (n,d), from our own FK (what OMPL compares with the radius)."""
        return np.array([np.linalg.norm(self._evaluate(q)[0]) for q in np.atleast_2d(Q)])

    def within(self, Q: np.ndarray, slack: float = 1.0) -> np.ndarray:
        """(n,) whether each configuration is within the tube (radius × ``slack``): the end
        effector within it of the segment, and, with orientation, ‖f‖ within it too."""
        Q = np.atleast_2d(Q)
        inside = self.segment_distance(self.kinematics.positions(Q)) <= self.radius * slack
        if self.orientation:
            inside[inside] = self.residual_norms(Q[inside]) <= self.radius * slack
        return inside

    def in_tube(self, Q: np.ndarray, slack: float = 1.0) -> bool:
        """Every configuration within the tube (:meth:`within`)."""
        return bool(self.within(Q, slack).all())


# --- one leg -----------------------------------------------------------------------------------


@dataclass
class Leg:
    """How one leg went: ``path`` (n,d) unless it failed; ``mode`` direct | constrained |
    relaxed | unconstrained | failed; ``radius`` of the tube it was planned in (None: unconstrained)."""

    path: np.ndarray | None
    mode: str
    radius: float | None = None
    status: str = ""
    seconds: float = 0.0
    solve_seconds: float = 0.0
    charts: int = 0
    work: int = 0  # validity checks and constraint evaluations of its OMPL solves
    checks: int = 0  # of which validity checks (of the last tube tried)
    tries: list = field(default_factory=list)  # (radius or None, status, seconds) of every plan tried
    tube: TubeConstraint | None = None  # the tube it was planned in

    def record(self, start: int, end: int) -> dict:
        return {
            "from": start,
            "to": end,
            "mode": self.mode,
            "radius": self.radius,
            "status": self.status,
            "seconds": round(self.seconds, 6),
            "work": self.work,
            "tries": self.tries,
        }


def _resample(states: np.ndarray, n: int) -> np.ndarray:
    """n of the states (m,d), m ≥ n, evenly spaced in joint arc length, ends kept (states, not
    interpolations: geodesic states lie on the manifold, points between them need not)."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(states, axis=0), axis=1))])
    idx = np.searchsorted(s, np.linspace(0.0, s[-1], n))
    idx = np.clip(idx, 0, len(states) - 1)
    idx[0], idx[-1] = 0, len(states) - 1
    for k in range(1, n):  # strictly increasing, leaving room for the rest
        idx[k] = min(max(idx[k], idx[k - 1] + 1), len(states) - (n - k))
    return states[idx]


class _Space:
    """An ambient joint box wrapped in one of OMPL's constrained state spaces, with its setup."""

    def __init__(self, kind: str, lower: np.ndarray, upper: np.ndarray, constraint: TubeConstraint, delta: float):
        d = len(lower)
        ambient = ob.RealVectorStateSpace(d)
        bounds = ob.RealVectorBounds(d)
        for j in range(d):
            bounds.setLow(j, float(lower[j]))
            bounds.setHigh(j, float(upper[j]))
        ambient.setBounds(bounds)
        self.kind, self.d = kind, d
        if kind == "projected":
            self.css = ob.ProjectedStateSpace(ambient, constraint)
            self.si = ob.ConstrainedSpaceInformation(self.css)
        elif kind == "atlas":
            self.css = ob.AtlasStateSpace(ambient, constraint)
            self.si = ob.ConstrainedSpaceInformation(self.css)
        elif kind == "tangent-bundle":
            self.css = ob.TangentBundleStateSpace(ambient, constraint)
            self.si = ob.TangentBundleSpaceInformation(self.css)
        else:
            raise BlindError(f"unknown constrained space {kind!r}; one of {', '.join(SPACES)}")
        self.css.setDelta(float(delta))
        self.css.setup()
        self._keep = (ambient, bounds, constraint)  # the wrapped objects must outlive the space

    def state(self, q: np.ndarray):
        st = self.css.allocState()
        st.copy([float(x) for x in q])
        if self.kind != "projected":
            self.css.anchorChart(st)  # an atlas grows from charts at the start and the goal
        return st

    @property
    def charts(self) -> int:
        return int(self.css.getChartCount()) if self.kind != "projected" else 0


def work_termination(done, limit: int, wall: float = math.inf):
    """OMPL's termination once ``done()`` (a count of work: checks, evaluations) reaches ``limit``,
    or after ``wall`` seconds of wall time (a plan's time budget), whichever comes first. Work,
    not time: a loaded machine runs the same search as an idle one, to the same state."""
    work = ob.PlannerTerminationCondition(lambda: done() >= limit)
    return (
        work if math.isinf(wall) else ob.plannerOrTerminationCondition(work, ob.timedPlannerTerminationCondition(wall))
    )


def plan_tube_leg(
    robot,
    qa: np.ndarray,
    goals: np.ndarray,
    end_pose: np.ndarray,
    n: int,
    validity: SensedValidity,
    *,
    radius: float,
    orientation_tolerance: float | None,
    space: str = "atlas",
    planner: str = "RRTConnect",
    work: int = 1000,
    timeout: float = 0.1,
    wall: float = math.inf,
    delta: float = 0.05,
    first_solution: bool = True,
    direct_first: bool = True,
    attempts: int = 2,
    margin: float = np.inf,
    samples: int = 50,
    resolution: float = 0.02,
    seed: int = 0,
    kinematics: EndEffector | None = None,
) -> Leg:
    """qa → any of ``goals`` (m,d), configurations at ``end_pose``, in ``n`` waypoints, the end
    effector in the tube of ``radius`` m around FK(qa) → end_pose.

    First the straight joint segment to each goal in turn (nearest first), if ``direct_first``,
    taken when it is valid and in the tube every ``resolution`` rad of joint motion; else OMPL on the
    constrained space, toward every goal at once (``ob.GoalStates``): solve within ``work``
    validity checks and constraint evaluations (and ``wall`` seconds, :func:`work_termination`;
    :data:`THREADED` planners: ``timeout`` wall seconds), OMPL seeded with ``seed``,
    simplify, interpolate along the geodesics, resample, re-check (validity and tube); a re-check
    failure starts a new attempt (``attempts``), a timeout ends the leg. ``Leg.work`` counts
    the checks and evaluations of every attempt.
    """
    t0 = time.perf_counter()
    qa = np.asarray(qa, float)
    goals = np.atleast_2d(np.asarray(goals, float))
    ee = kinematics if kinematics is not None else EndEffector(robot)
    constraint = TubeConstraint(robot, ee(qa)[0], end_pose, radius, orientation_tolerance, ee)
    if direct_first:
        for qb in goals:  # the tube first: a few FK calls, where the swept check costs a sphere pass per sub-step
            if constraint.in_tube(subdivide(qa, qb, resolution)) and validity.segment_valid(qa, qb):
                path = qa + np.linspace(0.0, 1.0, n)[:, None] * (qb - qa)
                path[-1] = qb  # exactly: qa + (qb − qa) may round past a joint limit qb is at
                return Leg(path, "direct", radius, "exact", time.perf_counter() - t0, tube=constraint)
    reseed_ompl(seed)
    span = np.vstack([qa[None], goals])
    lower = np.minimum(span.min(axis=0), np.maximum(robot.lower, span.min(axis=0) - margin))
    upper = np.maximum(span.max(axis=0), np.minimum(robot.upper, span.max(axis=0) + margin))
    sp = _Space(space, lower, upper, constraint, delta)
    d = sp.d

    checks = [0]

    def valid(s) -> bool:  # projections onto the manifold may leave the ambient box: limits are checked here
        checks[0] += 1
        q = np.array([s[j] for j in range(d)])
        return (
            bool(np.all(q >= lower) and np.all(q <= upper))
            and bool(constraint.segment_distance(ee(q)[0][:3, 3]) <= radius)
            and validity.is_valid(q)
        )

    ss = og.SimpleSetup(sp.si)
    ss.setStateValidityChecker(valid)
    ss.setStartState(sp.state(qa))
    goal = ob.GoalStates(sp.si)
    for qb in goals:
        goal.addState(sp.state(qb))
    ss.setGoal(goal)
    p = planner_class(planner)(sp.si)
    if space != "projected" and hasattr(p, "setRange"):
        p.setRange(sp.css.getRho_s())  # OMPL's demos: an extension no longer than a chart's radius
    if hasattr(p, "setNumSamples"):
        p.setNumSamples(int(samples))
    ss.setPlanner(p)
    if first_solution and planner in _OPTIMISING:
        objective = ob.PathLengthOptimizationObjective(sp.si)
        objective.setCostThreshold(ob.Cost(float("inf")))  # any solution satisfies: stop at the first
        ss.setOptimizationObjective(objective)
    ss.setup()
    leg = Leg(None, "failed", radius, "timeout", tube=constraint)
    done = lambda: checks[0] + constraint.evaluations  # noqa: E731
    for _ in range(attempts):
        ss.clear()
        t = time.perf_counter()
        left = wall - (time.perf_counter() - t0)
        if planner in THREADED:
            ss.solve(ob.timedPlannerTerminationCondition(float(min(timeout, left))))
        else:
            ss.solve(work_termination(done, done() + int(work), min(left, BACKSTOP)))
        leg.solve_seconds += time.perf_counter() - t
        if not ss.haveExactSolutionPath():
            leg.status = "timeout"
            break
        path = ss.getSolutionPath()
        simplify(og.PathSimplifier(sp.si), path)
        end = goals[np.argmin(np.abs(goals - np.array([path.getStates()[-1][j] for j in range(d)])).max(axis=1))]
        states = _states(path, d)
        if len(states) < n:  # too few geodesic states for n waypoints: subdivide further
            states = _states(path, d, 4 * n)
        states[0], states[-1] = qa, end
        if len(states) < n:
            leg.status = "too_few_states"
            continue
        W = _resample(states, n)
        if not constraint.in_tube(W, slack=1.0 + 1e-6):
            leg.status = "off_constraint"
            continue
        if recheck(W, validity.is_valid, resolution, validity.segment_valid):
            leg.path, leg.mode, leg.status = W, "constrained", "exact"
            break
        leg.status = "recheck_failed"
    leg.charts = sp.charts
    leg.work, leg.checks = done(), checks[0]
    leg.seconds = time.perf_counter() - t0
    return leg


def _states(path, d: int, count: int | None = None) -> np.ndarray:
    """The states of an OMPL path, interpolated along its geodesics first (OMPL's resolution, or
    at least ``count`` states), as an (m,d) array."""
    path.interpolate() if count is None else path.interpolate(count)
    return np.array([[s[j] for j in range(d)] for s in path.getStates()])


# --- the guided planner ------------------------------------------------------------------------


class ConstrainedOMPL:
    """GuidedMP of Alg. 1 line 4 with OMPL's constrained planners (module docstring): every leg
    between consecutive guidance poses inside a tube around their straight segment, on the
    sensed map only. Without guidance: one unconstrained OMPL plan start → goal."""

    class Options(BaseModel):
        model_config = ConfigDict(extra="forbid")

        space: Literal["projected", "atlas", "tangent-bundle"] = Field(
            default="atlas", description="OMPL's constrained state space: projection, atlas or tangent bundle"
        )
        planner: str = Field(default="RRTConnect", description="OMPL geometric planner (class name), any bound one")
        tube_radius: float = Field(
            default=0.03,
            gt=0,
            description="radius of the tube around each guidance segment the end effector keeps "
            "to (m): OMPL's constraint tolerance",
        )
        orientation: bool = Field(
            default=True,
            description="also hold the end effector's orientation near the guidance orientation "
            "(slerped along the leg)",
        )
        orientation_tolerance: float = Field(
            default=0.3, gt=0, description="largest angle from the slerped guidance orientation (rad), with orientation"
        )
        work_per_leg: int = Field(
            default=1000,
            ge=1,
            description="work of one OMPL solve of one leg: validity checks plus constraint "
            "evaluations (work, not time: the same seed gives the same leg at any load)",
        )
        time_per_leg: float = Field(
            default=0.1,
            gt=0,
            description="PRM and PRMstar only: wall seconds per OMPL solve of one leg (their "
            "solution thread makes them time-bounded and not reproducible)",
        )
        fallback: Literal["none", "relax", "unconstrained", "relax-then-unconstrained"] = Field(
            default="unconstrained",
            description="a leg not planned in its tube: given up (none), planned in wider tubes (relax), planned "
            "without the tube (unconstrained), or wider tubes first, then without",
        )
        relax_factor: float = Field(default=2.0, gt=1, description="tube radius factor of each relaxation")
        relax_steps: int = Field(default=1, ge=1, description="relaxations before giving up or going unconstrained")
        direct_first: bool = Field(
            default=True, description="take the straight joint segment of a leg when it is valid and in the tube"
        )
        first_solution: bool = Field(
            default=True,
            description="optimising planners (RRTstar, BITstar...) stop at their first solution "
            "instead of using the whole time per leg",
        )
        delta: float = Field(default=0.05, gt=0, description="step of OMPL's discrete geodesics (rad)")
        samples: int = Field(
            default=50,
            ge=2,
            description="FMT and BFMT: states they sample up front (each projected onto the "
            "manifold through Python callbacks: OMPL's 1000 take seconds)",
        )
        leg_margin: float = Field(
            default=0.5,
            gt=0,
            description="each leg is planned in the joint box spanned by its ends, this much wider "
            "(rad): projections start near the manifold's useful part",
        )
        attempts: int = Field(default=2, ge=1, description="OMPL solves per leg and tube while re-checks fail")
        switch_cost: float = Field(
            default=100.0,
            ge=0,
            description="cost, in the choice of each leg's end configuration, of a leg whose "
            "straight joint segment leaves the tube (rad²): fewest such legs first",
        )
        switch_early: float = Field(
            default=0.5,
            ge=0,
            description="each later leg makes a switch this much dearer (× switch_cost): the arm "
            "reconfigures early, before it reaches in among the obstacles near the goal",
        )
        tube_samples: int = Field(default=5, ge=1, description="interior points at which that choice tests a segment")
        goal_candidates: int = Field(
            default=6,
            ge=1,
            description="configurations at a leg's end pose it may end in (IK solutions and their "
            "twins, nearest first): OMPL plans toward all of them at once",
        )
        unconstrained_work: int = Field(
            default=150,
            ge=1,
            description="validity checks (states and swept segments) of an unconstrained "
            "fallback leg's solve, and of the unguided plan's",
        )
        unconstrained_timeout: float = Field(
            default=0.5, gt=0, description="PRM and PRMstar only: wall seconds of an unconstrained solve"
        )
        ik_attempts: int = Field(
            default=3, gt=0, description="IK random restarts for a guidance pose no seeded IK reaches"
        )
        reach_tolerance: float = Field(
            default=0.03,
            ge=0,
            description="a guidance pose no IK reaches is approached when the closest "
            "configuration comes this near (m; and within orientation_tolerance)",
        )
        clearance: float = Field(default=0.0, ge=0, description="distance kept from sensed obstacles (m)")
        check_resolution: float = Field(default=0.02, gt=0, description="joint step of every validity check (rad)")

        @field_validator("planner")
        @classmethod
        def _bound(cls, name: str) -> str:
            usable = [p for p in GEOMETRIC_PLANNERS if p not in UNSUPPORTED]
            if name in UNSUPPORTED:
                raise ValueError(f"{name} {UNSUPPORTED[name]}; use one of {', '.join(usable)}")
            if name not in GEOMETRIC_PLANNERS:
                raise ValueError(f"unknown OMPL planner; this OMPL binding has: {', '.join(usable)}")
            return name

    def __init__(self, options: ConstrainedOMPL.Options | None = None):
        self.options = options if options is not None else ConstrainedOMPL.Options()

    # -- the legs' ends --------------------------------------------------------------------

    def candidates(
        self, problem: PlanningProblem, guidance: Guidance, validity: SensedValidity, rng: np.random.Generator
    ) -> tuple[list[np.ndarray], list[np.ndarray], dict[int, float]]:
        """Per guidance pose, configurations reaching it that are valid on the sensed map, (m_k,d)
        (start and goal: themselves alone; a pose without any: (0,d)), the pose each leg there
        ends at, and the timesteps of poses only approached, with the distance left (m).

        IK (:meth:`EndEffector.reach`) is solved along a chain from the start (each pose seeded
        at the previous one's solution), along a chain back from the goal, and seeded from the
        vertex's stored configuration (the demonstration's branch); random restarts (which land
        on any branch: ``ik_attempts``) only when none converges. Every twin of the solutions
        (``Robot.equivalent_configurations``: the same pose, another branch of Fetch's
        roll-flex-roll joints) is a candidate. A pose no IK reaches (registration may move a
        vertex out of reach) is approached: the closest solution, within ``reach_tolerance`` and
        ``orientation_tolerance``, and its twins stand in for it, and its legs end at the pose
        it reaches.
        """
        robot, o = problem.robot, self.options
        T = problem.waypoints - 1
        tau = guidance.timesteps_for(T)
        K = len(tau)
        memo = self._memo(problem)

        def reach(k, seed):  # deterministic (no random draw), so memoised across the episode's queries
            key = ("reach", guidance.poses[k].tobytes(), np.asarray(seed, float).tobytes())
            if key not in memo:
                memo[key] = self.ee.reach(guidance.poses[k], seed, robot.lower, robot.upper)
            return memo[key]

        exact = lambda r: r[1] <= 1e-3 and r[2] <= 1e-2  # noqa: E731  (Robot.ik's tolerances)
        found: list[list[tuple]] = [[] for _ in range(K)]
        chains = ((range(1, K - 1), problem.start), (range(K - 2, 0, -1), problem.goal))
        for order, previous in chains:
            for k in order:
                r = reach(k, previous)
                found[k].append(r)
                previous = r[0]
        out, ends, approached = [np.asarray(problem.start, float)[None]], [robot.fk(problem.start)], {}
        for k in range(1, K - 1):
            found[k].append(reach(k, guidance.configurations[k]))
            solutions = [r[0] for r in found[k] if exact(r)]
            end_pose = guidance.poses[k]
            if not solutions:
                key = ("restart", guidance.poses[k].tobytes())
                if key not in memo:
                    memo[key] = robot.ik(guidance.poses[k], rng, attempts=o.ik_attempts)
                if memo[key] is not None:
                    solutions = [memo[key]]
            if not solutions:
                q, position, angle = min(
                    found[k], key=lambda r: r[1] / o.reach_tolerance + r[2] / o.orientation_tolerance
                )
                if position <= o.reach_tolerance and angle <= o.orientation_tolerance:
                    solutions, end_pose = [q], self.ee(q)[0].copy()
                    approached[int(tau[k])] = position
            out.append(self.valid_twins(robot, solutions, validity, memo))
            ends.append(end_pose)
        out.append(np.asarray(problem.goal, float)[None])
        ends.append(robot.fk(problem.goal))
        return out, ends, approached

    def _memo(self, problem: PlanningProblem) -> dict:
        """Seeded IK solutions and validity verdicts of one problem (its sensed map and ends), kept
        across the queries of an episode: later guidances revisit most of the same vertices."""
        key = (id(problem.sensed), problem.start.tobytes(), problem.goal.tobytes())
        if getattr(self, "_memo_key", None) != key:
            self._memo_key = key
            self._memo_store: dict = {}
        return self._memo_store

    @staticmethod
    def valid_twins(robot, configurations, validity: SensedValidity, memo: dict | None = None) -> np.ndarray:
        """Every twin of the configurations that is valid on the sensed map, duplicates removed, (m,d)."""
        memo = {} if memo is None else memo
        twins = []
        for t in (t for q in configurations for t in twins_of(robot, q)):
            key = ("valid", t.tobytes())
            if key not in memo:
                memo[key] = validity.is_valid(t)
            if memo[key]:
                twins.append(np.clip(t, robot.lower, robot.upper))
        if not twins:
            return np.zeros((0, robot.dof))
        return np.unique(np.round(np.array(twins), 9), axis=0)

    def step_costs(self, robot, A: np.ndarray, B: np.ndarray, end_pose: np.ndarray, gap: int, k: int = 0) -> np.ndarray:
        """(m_a, m_b) cost of leg k from each configuration of A to each of B: the smoothness of
        (1a), ‖b − a‖² / gap, plus ``switch_cost`` × (1 + ``switch_early`` k) when the straight
        joint segment leaves the tube (a branch switch OMPL must plan around, or that must fall
        back; checked at ``tube_samples`` interior points, without collision checks)."""
        o = self.options
        cost = ((B[None] - A[:, None]) ** 2).sum(axis=2) / gap
        if not len(A) or not len(B):
            return cost
        s = np.linspace(0.0, 1.0, o.tube_samples + 2)[1:-1]
        for i, a in enumerate(A):
            tube = TubeConstraint(
                robot,
                self.ee(a)[0],
                end_pose,
                o.tube_radius,
                o.orientation_tolerance if o.orientation else None,
                self.ee,
            )
            Q = (a[None, None] + s[None, :, None] * (B - a)[:, None]).reshape(-1, robot.dof)
            outside = ~tube.within(Q).reshape(len(B), len(s)).all(axis=1)
            cost[i] += o.switch_cost * (1.0 + o.switch_early * k) * outside
        return cost

    # -- one leg and its fallbacks ---------------------------------------------------------

    def leg(
        self,
        problem: PlanningProblem,
        qa,
        goals: np.ndarray,
        end_pose: np.ndarray,
        n: int,
        validity: SensedValidity,
        rng,
        budget: TimeBudget | None = None,
    ) -> Leg:
        """The leg from qa to one of ``goals`` (best first) in its tube, else as ``fallback`` says;
        each OMPL solve gets at most what is left of ``budget``, none once it has run out."""
        o = self.options
        budget = budget if budget is not None else TimeBudget()
        goals = goals[: o.goal_candidates]
        radii = [o.tube_radius]
        if o.fallback in ("relax", "relax-then-unconstrained"):
            radii += [o.tube_radius * o.relax_factor ** (i + 1) for i in range(o.relax_steps)]
        spent, work = 0.0, 0
        tries: list[tuple[float | None, str, float]] = []  # (tube radius or None, status, seconds)
        leg = Leg(None, "failed", None, "timeout")
        for i, radius in enumerate(radii):
            if budget.expired():
                return leg
            leg = plan_tube_leg(
                problem.robot,
                qa,
                goals,
                end_pose,
                n,
                validity,
                radius=radius,
                orientation_tolerance=(o.orientation_tolerance * radius / o.tube_radius if o.orientation else None),
                space=o.space,
                planner=o.planner,
                work=o.work_per_leg,
                timeout=o.time_per_leg,
                wall=budget.remaining(),
                delta=o.delta,
                first_solution=o.first_solution,
                direct_first=o.direct_first,
                attempts=o.attempts,
                margin=o.leg_margin,
                samples=o.samples,
                resolution=o.check_resolution,
                seed=int(rng.integers(2**31 - 1)),
                kinematics=self.ee,
            )
            spent, work = spent + leg.seconds, work + leg.work
            tries.append((radius, leg.mode if leg.path is not None else leg.status, round(leg.seconds, 4)))
            if leg.path is not None:
                if i > 0:
                    leg.mode = "relaxed"
                leg.seconds, leg.work, leg.tries = spent, work, tries
                return leg
        if o.fallback in ("unconstrained", "relax-then-unconstrained") and not budget.expired():
            t, calls = time.perf_counter(), validity.calls
            jp = self.unconstrained(problem, qa, goals[0], n, validity, int(rng.integers(2**31 - 1)), budget)
            spent, work = spent + time.perf_counter() - t, work + validity.calls - calls
            tries.append((None, jp.status, round(time.perf_counter() - t, 4)))
            if jp.path is not None:
                return Leg(jp.path, "unconstrained", None, jp.status, spent, jp.solve_seconds, work=work, tries=tries)
            leg = Leg(None, "failed", None, jp.status)
        leg.seconds, leg.work, leg.tries = spent, work, tries
        return leg

    def unconstrained(
        self,
        problem: PlanningProblem,
        qa,
        qb,
        n: int,
        validity: SensedValidity,
        seed: int,
        budget: TimeBudget | None = None,
    ):
        """OMPL without the tube qa → qb (a fallback leg, or the unguided plan), in ``unconstrained_work``
        validity checks (:data:`THREADED` planners: ``unconstrained_timeout`` wall seconds), within
        what is left of ``budget``; OMPL re-seeded with ``seed``."""
        o = self.options
        left = budget.remaining() if budget is not None else math.inf
        qa, qb = (np.clip(q, problem.robot.lower, problem.robot.upper) for q in (qa, qb))  # OMPL refuses ends 1 ulp out
        reseed_ompl(seed)
        timeout = o.unconstrained_timeout if o.planner in THREADED else BACKSTOP
        return plan_on_sensed_map(
            problem,
            qa,
            qb,
            n,
            validity,
            o.planner,
            max(min(timeout, left), 1e-3),
            seed,
            max_checks=o.unconstrained_work,
        )

    def walk(
        self,
        problem: PlanningProblem,
        guidance: Guidance,
        validity: SensedValidity,
        rng: np.random.Generator,
        budget: TimeBudget | None = None,
    ) -> tuple[list[Leg], list[dict], list[int]]:
        """The legs start → goal through the guidance poses in order.

        Which configuration each leg should end in is a shortest path over the candidates
        (:meth:`step_costs`, dynamic programming back from the goal): the fewest legs whose
        straight segment leaves the tube (the unavoidable branch switches, e.g. from the start's
        IK branch onto the demonstration's), then the smoothest. Each leg goes from where the
        previous one ended toward the next pose's candidates in that order (the straight segment
        to each, then OMPL toward the best ``goal_candidates`` at once; only ends within
        :data:`END_SLACK` of the best one); a pose no leg reaches is
        skipped and the leg aims at the one after. Returns the planned legs, a record per leg
        tried, and the skipped timesteps.
        """
        robot = problem.robot
        options, ends, approached = self.candidates(problem, guidance, validity, rng)
        self.approached = approached
        kept = [k for k in range(len(options)) if len(options[k])]  # start and goal always
        skipped = [int(guidance.timesteps[k]) for k in range(len(options)) if not len(options[k])]
        tau = np.asarray(guidance.timesteps, dtype=int)[kept]
        options = [options[k] for k in kept]
        K = len(kept)
        end_poses = [ends[k] for k in kept]
        to_go = [np.zeros(1)] * K  # cost from each candidate of pose k to the goal
        for k in range(K - 2, -1, -1):
            step = self.step_costs(robot, options[k], options[k + 1], end_poses[k + 1], int(tau[k + 1] - tau[k]), k)
            to_go[k] = (step + to_go[k + 1][None]).min(axis=1)
        legs, records = [], []
        q, i = np.asarray(problem.start, float), 0
        for j in range(1, K):
            order = self.step_costs(robot, q[None], options[j], end_poses[j], int(tau[j] - tau[i]), i)[0] + to_go[j]
            best = np.argsort(order, kind="stable")
            # only ends about as good as the best: with another, an unavoidable switch would come later,
            # on a shorter leg (the last ones into the goal are one or two segments)
            goals = options[j][best[order[best] <= order[best[0]] + END_SLACK]]
            leg = self.leg(problem, q, goals, end_poses[j], int(tau[j] - tau[i]) + 1, validity, rng, budget)
            records.append(
                {
                    **leg.record(int(tau[i]), int(tau[j])),
                    "switch": bool(order[best[0]] - to_go[j][best[0]] >= self.options.switch_cost),
                }
            )
            if leg.path is None and j < K - 1 and not (budget is not None and budget.expired()):
                skipped.append(int(tau[j]))
                continue
            legs.append(leg)
            if leg.path is None:
                break
            q, i = leg.path[-1], j
        return legs, records, skipped

    def tube_excess(self, legs: list[Leg], validity: SensedValidity) -> float:
        """How far (m) the end effector leaves the nominal tube (``tube_radius``) anywhere along the
        legs planned in a tube, between waypoints too (the trajectory is straight in joint space
        between them; checked every ``check_resolution`` rad); unconstrained legs are not counted."""
        worst = 0.0
        for leg in legs:
            if leg.tube is None or leg.mode == "unconstrained" or leg.path is None:
                continue
            Q = np.vstack([subdivide(a, b, self.options.check_resolution) for a, b in zip(leg.path[:-1], leg.path[1:])])
            worst = max(worst, float(leg.tube.segment_distance(self.ee.positions(Q)).max()) - self.options.tube_radius)
        return max(worst, 0.0)

    # -- the plan --------------------------------------------------------------------------

    def plan(
        self,
        problem: PlanningProblem,
        guidance: Guidance | None,
        rng: np.random.Generator,
        budget: TimeBudget | None = None,
    ) -> PlanResult:
        """T+1 waypoints through the guidance, each leg in its tube (or as its fallback says),
        validated densely on the sensed map. ``solver_failure``: no path to the goal was found (the
        straight line start → goal is returned, for the record); ``collision``: the path
        is not free on the sensed map; ``timeout``: the ``budget`` ran out before the last leg was
        planned (each OMPL solve gets at most what is left of it). ``details["legs"]``: each leg
        tried, its waypoint range, mode, tube radius, status, seconds, the plans it tried and
        whether it is a branch switch; ``details["skipped_poses"]``: guidance timesteps left out."""
        o = self.options
        t0, cpu0 = time.perf_counter(), time.process_time()
        robot, T = problem.robot, problem.waypoints - 1
        validity = SensedValidity(robot, problem.sensed.boxes, o.clearance, o.check_resolution)
        self.ee = EndEffector(robot)
        if guidance is None:
            jp = self.unconstrained(
                problem, problem.start, problem.goal, T + 1, validity, int(rng.integers(2**31 - 1)), budget
            )
            legs = [
                Leg(
                    jp.path,
                    "unconstrained" if jp.path is not None else "failed",
                    None,
                    jp.status,
                    jp.seconds,
                    jp.solve_seconds,
                )
            ]
            records, approached = [legs[0].record(0, T)], {}
            skipped: list[int] = []
        else:
            legs, records, skipped = self.walk(problem, guidance, validity, rng, budget)
            approached = self.approached
        paths = [leg.path for leg in legs if leg.path is not None]
        failed = not legs or len(paths) < len(legs)  # (walk stops at the first leg that fails)
        if failed:
            s = np.linspace(0.0, 1.0, T + 1)[:, None]
            W = (1.0 - s) * problem.start + s * problem.goal
        else:
            W = np.vstack([path if k == 0 else path[1:] for k, path in enumerate(paths)])
        obstacle, self_d = validity.path_clearance(W)
        violations = {
            "collision": max(0.0, o.clearance - float(obstacle.min(initial=np.inf))),
            "self_collision": max(0.0, -float(self_d.min(initial=np.inf))),
            "joint_limits": float(np.max(np.maximum(robot.lower - W, 0) + np.maximum(W - robot.upper, 0))),
        }
        if guidance is not None and len(guidance) > 2:
            tau = np.asarray(guidance.timesteps, dtype=int)[1:-1]
            F = robot.fk_many(W[tau])
            target = np.asarray(guidance.poses, float)[1:-1]
            violations["pose_position"] = float(np.linalg.norm(F[:, :3, 3] - target[:, :3, 3], axis=1).max())
            violations["pose_orientation"] = float(_rotation_angle(target[:, :3, :3], F[:, :3, :3]).max())
        if not failed:
            violations["tube"] = self.tube_excess(legs, validity)
        valid = bool(np.all(obstacle >= o.clearance) and np.all(self_d >= 0.0))
        timed_out = failed and budget is not None and budget.expired()
        status = (
            (PlanResult.TIMEOUT if timed_out else PlanResult.FAILURE)
            if failed
            else (PlanResult.CONVERGED if valid else PlanResult.VIOLATION)
        )
        modes = [r["mode"] for r in records]
        total = time.perf_counter() - t0
        return PlanResult(
            waypoints=W,
            status=status,
            violations=violations,
            iterations=len(records),
            timings={
                "total": total,
                "cpu": time.process_time() - cpu0,
                "ompl": sum(leg.solve_seconds for leg in legs),
                "collision": validity.seconds,
            },
            valid_on_sensed_map=valid,
            details={
                "legs": records,
                "skipped_poses": sorted(skipped),
                "approached_poses": {str(t): round(d, 5) for t, d in approached.items()},
                "modes": {m: modes.count(m) for m in sorted(set(modes))},
            },
        )
