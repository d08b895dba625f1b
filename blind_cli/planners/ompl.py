"""OMPL in joint space: the demonstrations of the task model, and a guided OMPL planner.

The paper builds its roadmap G from trajectories planned on the sensed map of training scenes
(Sec. IV; "a sampling-based motion planner [16]" is named in Sec. III as one way). Here that
planner is any geometric planner of OMPL's Python binding (2.0.1), wrapped by
:func:`plan_joint_path`, which needs nothing but validity callables.

OMPL's interpolated states are not guaranteed valid, so the path OMPL returns is simplified,
resampled here to the requested number of waypoints, and RE-CHECKED: every waypoint and every
segment between consecutive waypoints, at a fixed joint resolution, against the same validity
test. Only a path that passes is returned.

Reproducibility. OMPL 2.0.1 draws every internal generator's seed from one process-wide seed
generator that can be seeded only before its first draw (``ou.RNG.setSeed``); the binding does
not expose a planner's or a state sampler's own generator. What is guaranteed:

* the first plan of a process is seeded with its ``seed``: the same inputs give the same path;
* every later plan of that process is deterministic given the sequence of plans before it;
* a plan asked to ``reseed`` re-seeds that generator first (:func:`reseed_ompl`; OMPL re-seeds it
  even after draws, it only logs that generators made before keep theirs, and every OMPL object
  of a solve is made afresh), so it depends on its own seed alone: the demonstrations of
  :func:`blind_cli.demos.build_roadmap` are planned so, whatever the worker, the number of
  workers or the demos a worker planned before;
* a plan that reaches its timeout is not reproducible (the wall clock decides where it stops),
  and neither are the optimising planners that use their whole time budget (RRTstar, BITstar...);
* a plan bounded by work instead (``max_checks``: validity checks, configurations and motions,
  counted as OMPL makes them; the solve stops when they are spent) is the same on any machine at
  any load: the demonstrations are planned so (``roadmap.demo_checks``). Not for
  :data:`THREADED_PLANNERS`: their roadmap thread calls the checks while OMPL evaluates the
  termination condition, and a condition that calls back into Python deadlocks them (a quarter of
  PRM runs hung); they keep OMPL's own wall-clock condition.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from ompl import base as ob, geometric as og, util as ou
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from blind_cli import collision
from blind_cli.contracts import Guidance, PlanningProblem, PlanResult, TimeBudget
from blind_cli.errors import BlindError
from blind_cli.substeps import substeps
from blind_cli.validity import CompiledValidity

if TYPE_CHECKING:
    from blind_cli.robot import Robot

ou.setLogLevel(ou.LogLevel.LOG_WARN)  # the default prints debug lines on every solve

#: Every geometric planner the installed binding exposes, by class name.
GEOMETRIC_PLANNERS: tuple[str, ...] = tuple(
    sorted(n for n in dir(og) if isinstance(getattr(og, n), type) and issubclass(getattr(og, n), ob.Planner))
)

#: The swept capsules of the checks are chords of the spheres' arcs: the checks keep this much
#: extra distance (m) from the sensed boxes, and sub-steps are short enough (:data:`BEND`) that no
#: arc leaves its chord by more. 1 mm (was 5 mm): MotionBenchMaker's goals sit 1–5 mm from their
#: obstacles, and half of its `box` problems had a start or goal inside a 5 mm margin; the finer
#: sub-steps cost ~2.2x more per motion, cheap with the compiled check.
ARC_TOLERANCE = 1e-3
#: Largest distance (m) of any robot sphere from any joint axis that moves it (Fetch: ~1.1 m).
REACH = 1.5
#: ℓ1 joint step (rad) of a sub-step at which an arc stays within ARC_TOLERANCE of its chord:
#: |c''| ≤ ρ |δ|₁² for a point at distance ≤ ρ from revolute axes, sagitta ≤ |c''| / 8.
BEND = float(np.sqrt(8 * ARC_TOLERANCE / REACH))

#: The ompl planner's default RRT range (rad): the longest motion RRTConnect adds in one step. OMPL's
#: own default, 0.2 × the joint box's diagonal, is 2.6 rad for Fetch (its three continuous joints
#: span 2π each); on MotionBenchMaker's 100 box problems 0.75–1.25 solved 81–82 of the 84 that are
#: plannable under our spheres against 76, at about 60 % of the CPU (docs/experiments.md,
#: 2026-12-22f). VAMP's paper uses 1.0 for Fetch too.
RANGE = 1.0

#: Planners that check validity from a thread of their own (PRM's roadmap thread): never bounded by
#: a Python termination condition (module docstring).
THREADED_PLANNERS = frozenset({"PRM", "PRMstar"})

_process_seed: int | None = None


def seed_ompl(seed: int) -> bool:
    """Seed OMPL's process-wide generator; only the first call of a process can (True if it did)."""
    global _process_seed
    if _process_seed is not None:
        return False
    ou.RNG.setSeed(int(seed) % (2**31 - 2) + 1)  # OMPL rejects 0
    _process_seed = int(seed)
    return True


def reseed_ompl(seed: int) -> None:
    """Re-seed OMPL's process-wide seed generator: every generator OMPL makes after this (each new
    planner's, sampler's and simplifier's) draws its seed from it in order, so a solve set up
    afresh after the call depends on ``seed`` alone, not on what the process planned before. OMPL
    logs an error when seeds were drawn before (its own generators made earlier are not re-seeded;
    ours are never reused), silenced here."""
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    if not seed_ompl(seed):  # the process's first seed goes through seed_ompl, so it will not seed again
        ou.RNG.setSeed(int(seed) % (2**31 - 2) + 1)  # OMPL rejects 0
    ou.setLogLevel(ou.LogLevel.LOG_WARN)


def planner_class(name: str):
    """The OMPL geometric planner class of that name; an unknown name lists the bound ones."""
    if name not in GEOMETRIC_PLANNERS:
        raise BlindError(f"unknown OMPL planner {name!r}; this OMPL binding has: {', '.join(GEOMETRIC_PLANNERS)}")
    return getattr(og, name)


@functools.cache
def parameter_names(cls) -> tuple[str, ...]:
    """The parameters a planner class can be given, by OMPL's own names (``range``, ``goal_bias``,
    ...): its setters (``setRange``, ``setGoalBias``), snake-cased; the binding's ``params()``
    cannot be called. Read once per class (every leg of a plan asks)."""
    names = []
    for attr in dir(cls):
        if attr.startswith("set") and attr not in _NOT_PARAMETERS and callable(getattr(cls, attr)):
            names.append("".join(f"_{c.lower()}" if c.isupper() else c for c in attr[3:]).lstrip("_"))
    return tuple(sorted(names))


_NOT_PARAMETERS = frozenset({"setName", "setProblemDefinition", "setup"})


def set_parameters(planner, name: str, params: dict) -> None:
    """Give an OMPL planner its parameters (OMPL's names, :func:`parameter_names`); one a planner
    does not have, or a value of the wrong type, is one error line."""
    known = parameter_names(planner_class(name))
    for key, value in params.items():
        if key not in known:
            raise BlindError(f"OMPL planner {name} has no parameter {key!r}; it has: {', '.join(known) or 'none'}")
        setter = getattr(planner, "set" + "".join(w.capitalize() for w in key.split("_")))
        try:
            setter(value)
        except TypeError:
            raise BlindError(f"OMPL planner {name}: parameter {key}: {value!r} is not a valid value") from None


# --- resampling and checking -------------------------------------------------------------------


def waypoints_along(vertices: np.ndarray, n: int) -> np.ndarray:
    """n waypoints evenly spaced in joint-space arc length along a polyline, keeping its vertices.

    Every vertex of the (simplified) path stays a waypoint when there are at most n of them, so
    the resampled path is the same polyline and its segments lie on segments already checked;
    the remaining waypoints go, one at a time, to the segment whose pieces are longest (this
    minimises the largest spacing). With more than n vertices the polyline is sampled at n even
    arc-length positions, and its corners are cut: the re-check decides.
    """
    V = np.asarray(vertices, dtype=float)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(V, axis=0), axis=1) > 1e-12])
    V = V[keep]
    if len(V) == 1:
        return np.repeat(V, n, axis=0)
    length = np.linalg.norm(np.diff(V, axis=0), axis=1)
    if len(V) > n:
        s = np.concatenate([[0.0], np.cumsum(length)])
        u = np.linspace(0.0, s[-1], n)
        return np.stack([np.interp(u, s, V[:, j]) for j in range(V.shape[1])], axis=1)
    pieces = np.ones(len(length), dtype=int)
    for _ in range(n - 1 - len(length)):  # at most n steps, once per plan
        pieces[np.argmax(length / pieces)] += 1
    return np.vstack([substeps(V, pieces)[0], V[-1:]])


def subdivide(q0: np.ndarray, q1: np.ndarray, resolution: float) -> np.ndarray:
    """Configurations on the segment q0 → q1, both ends included, no joint moving more than ``resolution``."""
    n = max(int(np.ceil(np.max(np.abs(q1 - q0)) / resolution)), 1)
    return q0 + np.linspace(0.0, 1.0, n + 1)[:, None] * (q1 - q0)


def recheck(path: np.ndarray, is_valid: Callable, resolution: float, segment_valid: Callable | None) -> bool:
    """Every waypoint and every segment between consecutive waypoints valid at ``resolution``."""
    if not all(is_valid(q) for q in path):
        return False
    for q0, q1 in zip(path[:-1], path[1:]):
        if segment_valid is not None:
            if not segment_valid(q0, q1):
                return False
        elif not all(is_valid(q) for q in subdivide(q0, q1, resolution)[1:-1]):
            return False
    return True


# --- the OMPL wrapper --------------------------------------------------------------------------


def simplify(simplifier, path) -> None:
    """Shortcut the path between random pairs of its states, then merge states that nearly coincide.

    Step-bounded, not time-bounded (unlike ``SimpleSetup.simplifySolution``), so the result does
    not depend on the clock; OMPL's full ``simplifyMax`` (B-spline smoothing, partial shortcuts)
    costs ~10x more segment checks for paths that are already 2-4 vertices long here.
    """
    simplifier.reduceVertices(path)
    simplifier.collapseCloseVertices(path)


class _SegmentValidator(ob.MotionValidator):
    """OMPL's motion check delegated to one (compiled) segment test per motion; counts them."""

    def __init__(self, si, dim: int, segment_valid: Callable, counter: list[int]):
        super().__init__(si)
        self.dim = dim
        self.segment_valid = segment_valid
        self.counter = counter

    def checkMotion(self, s1, s2) -> bool:
        self.counter[0] += 1
        return bool(self.segment_valid(np.array(s1[0 : self.dim]), np.array(s2[0 : self.dim])))


@dataclass
class JointPlan:
    """A plan and how it went: ``path`` is None unless ``status == "exact"``."""

    path: np.ndarray | None  # (n_waypoints, d)
    status: str  # exact | invalid_start | invalid_goal | timeout | recheck_failed
    attempts: int = 0
    solve_seconds: float = 0.0  # inside OMPL's solve (incl. the validity callbacks it makes)
    simplify_seconds: float = 0.0
    seconds: float = 0.0  # the whole call
    vertices: int = 0  # of the simplified OMPL path
    checks: int = 0  # validity checks (configurations and motions) inside OMPL's solves


def solve_joint_path(
    lower,
    upper,
    start,
    goal,
    is_valid: Callable,
    planner: str = "RRTConnect",
    timeout: float = 2.0,
    n_waypoints: int = 21,
    seed: int = 0,
    check_resolution: float = 0.02,
    segment_valid: Callable | None = None,
    attempts: int = 3,
    max_checks: int | None = None,
    reseed: bool = False,
    params: dict | None = None,
) -> JointPlan:
    """Plan start → goal in the box [lower, upper] with an OMPL geometric planner.

    ``is_valid(q) -> bool`` tests one configuration; ``segment_valid(q0, q1) -> bool``, if given,
    tests the straight segment between two (q0 assumed valid) and replaces OMPL's discrete
    motion check. Each attempt: solve within ``timeout`` s — and, with ``max_checks``, within that
    many validity checks (configurations and motions; not for :data:`THREADED_PLANNERS`, which
    keep the wall clock alone) — simplify, resample to ``n_waypoints``, re-check; a re-check
    failure starts a new attempt, a solve that stops without a path ends the call (``timeout``).
    ``reseed``: OMPL's generator is seeded with ``seed`` even if the process planned before
    (:func:`reseed_ompl`), so the plan depends on its seed alone; else only a process's first plan is.
    ``params``: the planner's parameters by OMPL's names (:func:`set_parameters`; e.g. ``range``),
    else OMPL's defaults (RRTConnect's range: 0.2 × the space's maximum extent).
    """
    t_call = time.perf_counter()
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    d = len(lower)
    cls = planner_class(planner)
    result = JointPlan(None, "timeout")
    if not is_valid(start):
        result.status = "invalid_start"
    elif not is_valid(goal):
        result.status = "invalid_goal"
    if result.status != "timeout":
        result.seconds = time.perf_counter() - t_call
        return result
    reseed_ompl(seed) if reseed else seed_ompl(seed)

    space = ob.RealVectorStateSpace(d)
    bounds = ob.RealVectorBounds(d)
    for j in range(d):
        bounds.setLow(j, float(lower[j]))
        bounds.setHigh(j, float(upper[j]))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    counter = [0]  # validity checks OMPL made in the current solve

    def state_valid(s) -> bool:
        counter[0] += 1
        return bool(is_valid(np.array(s[0:d])))

    ss.setStateValidityChecker(state_valid)
    si = ss.getSpaceInformation()
    if segment_valid is not None:
        si.setMotionValidator(_SegmentValidator(si, d, segment_valid, counter))
    else:  # OMPL's step is a fraction of the space's diagonal, an L2 length ≥ any one joint's move
        si.setStateValidityCheckingResolution(check_resolution / space.getMaximumExtent())
    s0, s1 = space.allocState(), space.allocState()
    s0[0:d] = start.tolist()
    s1[0:d] = goal.tolist()
    ss.setStartAndGoalStates(s0, s1)
    planner_object = cls(si)
    set_parameters(planner_object, planner, params or {})
    ss.setPlanner(planner_object)
    ss.setup()

    for attempt in range(1, attempts + 1):
        result.attempts = attempt
        ss.clear()  # a fresh search each attempt: a re-check failure asks for a different path
        t = time.perf_counter()
        counter[0] = 0
        ss.solve(_termination(planner, timeout, max_checks, counter))
        result.solve_seconds += time.perf_counter() - t
        result.checks += counter[0]
        if not ss.haveExactSolutionPath():
            result.status = "timeout"
            break
        path = ss.getSolutionPath()
        t = time.perf_counter()
        simplify(og.PathSimplifier(si), path)
        result.simplify_seconds += time.perf_counter() - t
        vertices = np.array([st[0:d] for st in path.getStates()])
        vertices[0], vertices[-1] = start, goal
        result.vertices = len(vertices)
        waypoints = waypoints_along(vertices, n_waypoints)
        if recheck(waypoints, is_valid, check_resolution, segment_valid):
            result.path, result.status = waypoints, "exact"
            break
        result.status = "recheck_failed"
    result.seconds = time.perf_counter() - t_call
    return result


def work_bounded(planner: str, max_checks: int | None) -> bool:
    """Is a solve of ``planner`` stopped by ``max_checks``? Not for :data:`THREADED_PLANNERS` (module docstring)."""
    return max_checks is not None and planner not in THREADED_PLANNERS


def _termination(planner: str, timeout: float, max_checks: int | None, counter: list[int]):
    """OMPL's wall-clock condition, or'ed with the work bound ``counter[0] >= max_checks`` when
    :func:`work_bounded`."""
    wall = ob.timedPlannerTerminationCondition(float(timeout))
    if max_checks is None or not work_bounded(planner, max_checks):
        return wall
    work = ob.PlannerTerminationCondition(lambda: counter[0] >= max_checks)
    return ob.plannerOrTerminationCondition(work, wall)


def plan_joint_path(
    lower,
    upper,
    start,
    goal,
    is_valid: Callable,
    planner: str = "RRTConnect",
    timeout: float = 2.0,
    n_waypoints: int = 21,
    seed: int = 0,
    check_resolution: float = 0.02,
    segment_valid: Callable | None = None,
) -> np.ndarray | None:
    """(n_waypoints, d) joint path start → goal, valid at ``check_resolution``, or None.

    See :func:`solve_joint_path` for the procedure and the module docstring for what ``seed``
    guarantees.
    """
    return solve_joint_path(
        lower, upper, start, goal, is_valid, planner, timeout, n_waypoints, seed, check_resolution, segment_valid
    ).path


# --- validity on the sensed map ----------------------------------------------------------------


@dataclass
class SensedValidity:
    """Validity of configurations and segments on the SENSED map alone.

    A configuration is valid when every robot sphere keeps ``clearance`` + :data:`ARC_TOLERANCE`
    from every box of the sensed map and every allowed sphere pair keeps ``self_margin``.

    A segment q0 → q1 is cut into sub-steps δ with |δ|∞ ≤ ``joint_step`` and |δ|₁ ≤ ``bend``,
    and each sub-step is checked as the capsules its spheres sweep along their chords
    (the swept distance of :func:`blind_cli.collision.swept_sphere_box_sd`). A sphere centre c(q)
    leaves its chord by at most max|c''|/8 ≤ ρ |δ|₁² / 8 (ρ ≤ :data:`REACH`: its distance from the
    joint axes), which :data:`BEND` keeps below :data:`ARC_TOLERANCE`: with that extra distance the
    chord check is a continuous check. Self distances are checked at the sub-steps only (IK puts
    some goals within 2 mm of self contact, so no margin is asked by default).

    Both checks run compiled, one call each (:class:`blind_cli.validity.CompiledValidity`); time
    spent in them accumulates in ``seconds``, their number in ``calls``.
    """

    robot: Robot
    boxes: collision.Boxes
    clearance: float = 0.0
    joint_step: float = 0.02
    bend: float = BEND
    self_margin: float = 0.0
    seconds: float = 0.0
    calls: int = 0

    def __post_init__(self):
        self.compiled = CompiledValidity(
            self.robot, self.boxes, self.margin, self.self_margin, self.joint_step, self.bend
        )

    @property
    def margin(self) -> float:
        return self.clearance + ARC_TOLERANCE

    def is_valid(self, q) -> bool:
        t = time.perf_counter()
        ok = self.compiled.is_valid(q)
        self.seconds += time.perf_counter() - t
        self.calls += 1
        return ok

    def configurations_valid(self, Q) -> np.ndarray:
        """(n,) bool: :meth:`is_valid` of each row of Q (n, d), in one call."""
        t = time.perf_counter()
        ok = self.compiled.configurations_valid(Q)
        self.seconds += time.perf_counter() - t
        self.calls += len(ok)
        return ok

    def segment_valid(self, q0, q1) -> bool:
        """The straight segment q0 → q1 (both ends included) is free, swept, on the sensed map."""
        t = time.perf_counter()
        ok = self.compiled.motion_valid(q0, q1)
        self.seconds += time.perf_counter() - t
        self.calls += 1
        return ok

    def path_clearance(self, W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per segment of a whole path, densely (collision.path_clearance): smallest swept obstacle
        distance and smallest self distance, (T,) each."""
        t = time.perf_counter()
        out = collision.path_clearance(self.robot, W, self.boxes, self.joint_step)
        self.seconds += time.perf_counter() - t
        return out


def plan_on_sensed_map(
    problem: PlanningProblem,
    start,
    goal,
    n_waypoints: int,
    validity: SensedValidity,
    planner: str = "RRTConnect",
    timeout: float = 2.0,
    seed: int = 0,
    max_checks: int | None = None,
    reseed: bool = False,
    params: dict | None = None,
) -> JointPlan:
    """:func:`solve_joint_path` for a planning problem: its robot's limits, the sensed map's validity."""
    robot = problem.robot
    return solve_joint_path(
        robot.lower,
        robot.upper,
        start,
        goal,
        validity.is_valid,
        planner,
        timeout,
        n_waypoints,
        seed,
        validity.joint_step,
        validity.segment_valid,
        max_checks=max_checks,
        reseed=reseed,
        params=params,
    )


# --- the guided planner ------------------------------------------------------------------------


def _rotation_angle(Ra: np.ndarray, Rb: np.ndarray) -> np.ndarray:
    """Angle of Raᵀ Rb for stacks of rotations (K,3,3) → (K,)."""
    c = (np.einsum("kij,kij->k", Ra, Rb) - 1.0) / 2.0
    return np.arccos(np.clip(c, -1.0, 1.0))


class GuidedOMPL:
    """GuidedMP of Alg. 1 line 4 with OMPL: through the guidance poses in order, sensed map only.

    Each interior guidance pose F_k becomes a configuration by IK seeded from the configuration
    its roadmap vertex came from; poses whose IK fails, or lands in collision with the sensed map,
    are skipped. OMPL then plans leg by leg between consecutive configurations, each leg
    resampled to the waypoints between the poses' timesteps τ_k, so the trajectory passes the
    kept poses at their timesteps. A leg OMPL cannot plan drops its end pose and the leg is
    planned on to the next one. Without guidance: one OMPL plan start → goal.
    """

    class Options(BaseModel):
        model_config = ConfigDict(extra="forbid")

        planner: str = Field(default="RRTConnect", description="OMPL geometric planner (class name)")
        timeout: float = Field(default=1.0, gt=0, description="seconds per OMPL solve (one leg)")
        ik_attempts: int = Field(default=20, gt=0, description="IK restarts per guidance pose")
        position_only: bool = Field(default=False, description="IK to the guidance positions only, not orientations")
        clearance: float = Field(default=0.0, ge=0, description="distance kept from sensed obstacles (m)")
        check_resolution: float = Field(default=0.02, gt=0, description="joint step of every validity check (rad)")
        range: float | None = Field(
            default=RANGE,
            gt=0,
            description="longest motion (rad, joint-space L2) the RRT-family planners add in one step, for a "
            "planner that has one; null: OMPL's default, 0.2 × the joint box's diagonal (2.6 rad for Fetch)",
        )
        params: dict[str, float | int | bool] = Field(
            default_factory=dict,
            description="other OMPL planner parameters by OMPL's names (e.g. goal_bias for RRT, or range); "
            "unset: OMPL's defaults",
        )
        reseed: bool = Field(
            default=False,
            description="seed OMPL's process-wide generator from the plan's generator before each solve "
            "(reseed_ompl), so a plan depends on its seed alone, not on what the process planned before; "
            "false: only a process's first plan is seeded",
        )

        @field_validator("planner")
        @classmethod
        def _bound(cls, name: str) -> str:
            if name not in GEOMETRIC_PLANNERS:
                raise ValueError(f"unknown OMPL planner; this OMPL binding has: {', '.join(GEOMETRIC_PLANNERS)}")
            return name

        @model_validator(mode="after")
        def _known_parameters(self) -> GuidedOMPL.Options:
            known = parameter_names(getattr(og, self.planner))
            unknown = [k for k in self.params if k not in known]
            if unknown:
                raise ValueError(
                    f"params: {self.planner} has no parameter {', '.join(map(repr, unknown))}; "
                    f"it has: {', '.join(known) or 'none'}"
                )
            return self

    def __init__(self, options: GuidedOMPL.Options | None = None):
        self.options = options if options is not None else GuidedOMPL.Options()

    def parameters(self) -> dict:
        """The OMPL planner's parameters: ``range`` (if the planner has one), then ``params``."""
        o = self.options
        has_range = o.range is not None and "range" in parameter_names(getattr(og, o.planner))
        return {**({"range": o.range} if has_range else {}), **o.params}

    def anchors(
        self, problem: PlanningProblem, guidance: Guidance | None, validity: SensedValidity, rng: np.random.Generator
    ) -> tuple[list[np.ndarray], list[int]]:
        """Configurations to pass and their timesteps, start and goal included (skipped poses left out)."""
        T = problem.waypoints - 1
        if guidance is None:
            return [problem.start, problem.goal], [0, T]
        tau = guidance.timesteps_for(T)
        qs, ts = [np.asarray(problem.start, float)], [0]
        for k in range(1, len(tau) - 1):
            q = problem.robot.ik(
                guidance.poses[k],
                rng,
                seed_q=guidance.configurations[k],
                position_only=self.options.position_only,
                attempts=self.options.ik_attempts,
            )
            if q is None or not validity.is_valid(q):
                continue
            qs.append(np.asarray(q, float))
            ts.append(int(tau[k]))
        qs.append(np.asarray(problem.goal, float))
        ts.append(T)
        return qs, ts

    def plan(
        self,
        problem: PlanningProblem,
        guidance: Guidance | None,
        rng: np.random.Generator,
        budget: TimeBudget | None = None,
    ) -> PlanResult:
        """T+1 waypoints through the guidance (see the class docstring), every waypoint and segment
        checked on the sensed map (swept, :class:`SensedValidity`). ``solver_failure``: no path to
        the goal was found (the straight line start → goal is returned, for the record, with its
        clearance measured densely); ``timeout``: the ``budget`` ran out before every leg was planned (each OMPL
        solve gets at most what is left of it). Guidance poses that were skipped show in
        ``violations["pose_position"]``."""
        o = self.options
        t0 = time.perf_counter()
        validity = SensedValidity(problem.robot, problem.sensed.boxes, o.clearance, o.check_resolution)
        qs, ts = self.anchors(problem, guidance, validity, rng)
        t_ik = time.perf_counter() - t0
        ompl_s = simplify_s = 0.0
        legs: list[np.ndarray] = []
        params = self.parameters()
        i, failed, timed_out = 0, False, False
        while i < len(qs) - 1:
            j = i + 1
            while True:  # plan qs[i] → qs[j]; a failed leg drops its end pose and aims at the next
                timeout = o.timeout if budget is None else min(o.timeout, budget.remaining())
                if timeout <= 0.0:
                    timed_out = True
                    break
                jp = plan_on_sensed_map(
                    problem,
                    qs[i],
                    qs[j],
                    ts[j] - ts[i] + 1,
                    validity,
                    o.planner,
                    timeout,
                    int(rng.integers(2**31 - 1)),
                    reseed=o.reseed,
                    params=params,
                )
                ompl_s += jp.solve_seconds
                simplify_s += jp.simplify_seconds
                if jp.path is None and budget is not None and budget.expired():
                    timed_out = True
                    break
                if jp.path is not None or j == len(qs) - 1:
                    break
                j += 1
            if timed_out or jp.path is None:
                failed = True
                break
            legs.append(jp.path if not legs else jp.path[1:])
            i = j
        T = problem.waypoints - 1
        if failed:  # the straight line, for the record: its clearance measured densely
            s = np.linspace(0.0, 1.0, T + 1)[:, None]
            W = (1.0 - s) * problem.start + s * problem.goal
            obstacle, self_d = (float(d.min(initial=np.inf)) for d in validity.path_clearance(W))
        else:
            # Every leg passed solve_joint_path's re-check: each waypoint and each segment, swept,
            # keeping validity.margin from the map and self_margin between the pairs. Those are
            # the path's proven bounds; a second, dense numpy pass (validity.path_clearance) cost
            # a third of a MotionBenchMaker plan's time and decides nothing the check did not.
            W = np.vstack(legs)
            obstacle, self_d = validity.margin, validity.self_margin
        violations = {
            "collision": max(0.0, o.clearance - obstacle),
            "self_collision": max(0.0, -self_d),
            "joint_limits": float(
                np.max(np.maximum(problem.robot.lower - W, 0) + np.maximum(W - problem.robot.upper, 0))
            ),
        }
        if guidance is not None and len(guidance) > 2:
            tau = np.asarray(guidance.timesteps, dtype=int)[1:-1]
            F = problem.robot.fk_many(W[tau])
            target = np.asarray(guidance.poses, float)[1:-1]
            violations["pose_position"] = float(np.linalg.norm(F[:, :3, 3] - target[:, :3, 3], axis=1).max())
            if not o.position_only:
                violations["pose_orientation"] = float(_rotation_angle(target[:, :3, :3], F[:, :3, :3]).max())
        valid = bool(obstacle >= o.clearance and self_d >= 0.0)
        status = (
            (PlanResult.TIMEOUT if timed_out else PlanResult.FAILURE)
            if failed
            else (PlanResult.CONVERGED if valid else PlanResult.VIOLATION)
        )
        total = time.perf_counter() - t0
        return PlanResult(
            waypoints=W,
            status=status,
            violations=violations,
            iterations=len(legs),
            timings={"total": total, "ik": t_ik, "ompl": ompl_s, "simplify": simplify_s, "collision": validity.seconds},
            valid_on_sensed_map=valid,
        )
