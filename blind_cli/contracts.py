"""The small contracts between the parts of BLIND (docs/design.md): what flows between them.

The key seam is :class:`PlanningProblem` versus :class:`Problem`. A planner is handed a
``PlanningProblem``: the robot, start, goal and the SENSED map, nothing else. The TRUE scene
lives only on :class:`Problem`, which only critics and the benchmark's bookkeeping receive.
``PlanningProblem`` has no field through which the true scene could be reached, and the sensed
map is built from ray hits alone (it keeps no reference to the scene it was measured in).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from blind_cli.errors import BlindError

if TYPE_CHECKING:  # pragma: no cover
    from blind_cli.roadmap import ConnectedRoadmap
    from blind_cli.robot import Robot
    from blind_cli.world.scene import Scene
    from blind_cli.world.sensor import SensedMap


@dataclass(frozen=True)
class PlanningProblem:
    """What a planner may know: robot, start, goal, the sensed map. No true scene, by construction."""

    robot: Robot
    start: np.ndarray  # (d,) planning-joint configuration
    goal: np.ndarray  # (d,)
    sensed: SensedMap
    waypoints: int  # T + 1
    safe_distance: float  # d_s of eq. (1d)
    seed: int = 0


@dataclass(frozen=True)
class Problem:
    """A problem as the critic and the bookkeeping see it: the planner's view plus the true scene."""

    planning: PlanningProblem
    scene: Scene  # the TRUE scene; never handed to a planner

    @property
    def robot(self) -> Robot:
        return self.planning.robot

    @property
    def start(self) -> np.ndarray:
        return self.planning.start

    @property
    def goal(self) -> np.ndarray:
        return self.planning.goal


@dataclass(frozen=True)
class Guidance:
    """A path P in the connected task model (paper Sec. III-A): poses F_k with their timesteps τ_k.

    ``timesteps`` are strictly increasing waypoint indices, ``timesteps[0] == 0`` (the start) and
    ``timesteps[-1] == T`` (the goal). Guidance edge k spans trajectory segments
    ``timesteps[k] .. timesteps[k+1]-1``.
    """

    vertices: np.ndarray  # (K,) vertex ids in the connected roadmap
    edges: np.ndarray  # (K-1,) edge ids in the connected roadmap
    timesteps: np.ndarray  # (K,) int
    poses: np.ndarray  # (K, 4, 4) end-effector poses F_k in the base frame
    configurations: np.ndarray  # (K, d) the joint configurations the vertices came from

    def __len__(self) -> int:
        return len(self.vertices)

    @property
    def positions(self) -> np.ndarray:
        return self.poses[:, :3, 3]

    def timesteps_for(self, T: int) -> np.ndarray:
        """The timesteps (K,) as ints, checked for a trajectory of T+1 waypoints: they must rise
        strictly from 0 to T (a :class:`BlindError` says what they are otherwise)."""
        tau = np.asarray(self.timesteps, dtype=int)
        if len(tau) < 2 or tau[0] != 0 or tau[-1] != T or np.any(np.diff(tau) <= 0):
            raise BlindError(f"guidance timesteps must rise strictly from 0 to T={T}, got {tau.tolist()}")
        return tau

    def edge_of_segment(self, n_segments: int) -> np.ndarray:
        """For each trajectory segment t → t+1, the index k of the guidance edge it belongs to."""
        seg = np.arange(n_segments)
        return np.searchsorted(self.timesteps, seg, side="right") - 1


@dataclass(frozen=True)
class TimeBudget:
    """How long a planner may take (OMPL's termination condition, here a wall-clock deadline).

    A planner checks :meth:`expired` between units of work (an SQP iteration, a restart, an OMPL
    solve) and returns what it has, honestly labelled (``PlanResult.TIMEOUT`` unless that is
    already a solution). ``seconds=None`` is no limit.
    """

    seconds: float | None = None
    start: float = field(default_factory=time.perf_counter)

    def remaining(self) -> float:
        """Seconds left (``inf`` without a limit, never below 0)."""
        if self.seconds is None:
            return math.inf
        return max(0.0, self.seconds - (time.perf_counter() - self.start))

    def expired(self) -> bool:
        return self.remaining() <= 0.0


@dataclass
class PlanResult:
    """What a planner returns: T+1 waypoints and an honest account of how good they are."""

    waypoints: np.ndarray  # (T+1, d)
    status: str  # one of the names below: what the plan is, or why the planner stopped short of one
    violations: dict[str, float] = field(default_factory=dict)  # largest left per constraint kind
    iterations: int = 0
    timings: dict[str, float] = field(default_factory=dict)  # seconds: total, qp, collision, fk, ...
    valid_on_sensed_map: bool = False  # dense validation against the sensed map
    details: dict[str, Any] = field(default_factory=dict)  # plain data a planner adds (e.g. how each leg went)

    #: a solution: every constraint within the planner's tolerance and free on the sensed map (dense check)
    CONVERGED = "converged"
    TIMEOUT = "timeout"  # the time budget ran out before a solution
    #: free on the sensed map with every clearance kept, but a guidance pose (eq. (1e)) missed by more
    #: than the tolerance (``violations`` says by how much)
    POSE_TOLERANCE = "pose_tolerance"
    #: free on the sensed map (dense check), but closer to it or to itself than the planner was asked to keep
    CLEARANCE = "clearance"
    FAILURE = "solver_failure"  # the planner's solver found no step (no solution)
    ITERATION_LIMIT = "iteration_limit"  # stopped at its iteration limit, in collision on the sensed map
    #: in collision on the sensed map where the planner stopped (an infeasible local optimum; OMPL: a path the
    #: dense check refused)
    COLLISION = "collision"
    VIOLATION = COLLISION  # the older name of COLLISION (what OMPL's planners return when the dense check fails)
    #: every status, best first
    STATUSES = (CONVERGED, POSE_TOLERANCE, CLEARANCE, TIMEOUT, FAILURE, ITERATION_LIMIT, COLLISION)


@dataclass(frozen=True)
class Critique:
    """The person's answer (paper Alg. 1 lines 5 and 8): accept, or good/bad per segment.

    ``segment_labels[t]`` is the label of the segment swept between waypoints t and t+1
    (True = good, D+; False = bad, D-). ``labelled[t]`` False says the person said NOTHING of
    segment t (e.g. she marked the first bad segment and stopped): its ``segment_labels`` entry is
    then True ("not called bad") and means nothing else; a learner must not read it as D+
    (:func:`edge_labelled`). ``labelled`` None: every segment is labelled.
    """

    accepted: bool
    segment_labels: np.ndarray  # (T,) bool
    clearance: np.ndarray | None = None  # (T,) smallest true clearance per segment, if the critic knows it
    response: Response | None = None  # how a person gave it (a person critic only)
    labelled: np.ndarray | None = None  # (T,) bool: which segments the person labelled; None: all

    def labels(self) -> Labels:
        """What a learner may see of this critique: the answer and the labels, not the clearance."""
        return Labels(
            bool(self.accepted),
            np.asarray(self.segment_labels, dtype=bool).copy(),
            None if self.labelled is None else np.asarray(self.labelled, dtype=bool).copy(),
        )


@dataclass(frozen=True)
class Response:
    """How a person answered one proposal: every answer with its time, for a user study.

    Times are seconds from the moment the proposal was first on the person's screen (the prompt
    printed, or the page showing it). ``decide_s``: until accept/reject; ``total_s``: until the
    critique was complete (the labels of a rejection included)."""

    interface: str  # "terminal" | "web" | a third-party critic's name
    shown_at: str  # ISO 8601 UTC
    decide_s: float
    total_s: float
    answers: tuple[tuple[float, str, str], ...] = ()  # (seconds, what was asked or clicked, the answer)
    participant: str = ""
    truth_good: tuple[bool, ...] | None = None  # the oracle's verdict per labelled unit, to compare with


@dataclass(frozen=True)
class Labels:
    """A critique as the learner receives it (Alg. 1 line 8, D+ and D−): accepted, and per trajectory
    segment good (True) or bad (False). No clearance and no geometry: what the critic measured in
    the true scene stays with the critic and the bookkeeping."""

    accepted: bool
    segment_labels: np.ndarray  # (T,) bool
    labelled: np.ndarray | None = None  # (T,) bool: which segments were labelled at all; None: all


@runtime_checkable
class Planner(Protocol):
    """GuidedMP of Alg. 1 line 4 (guidance None: the plain planner)."""

    def plan(
        self,
        problem: PlanningProblem,
        guidance: Guidance | None,
        rng: np.random.Generator,
        budget: TimeBudget | None = None,
    ) -> PlanResult: ...


@runtime_checkable
class Critic(Protocol):
    """HumanAccepts and Critique of Alg. 1 lines 5 and 8."""

    def review(self, problem: Problem, trajectory: np.ndarray, guidance: Guidance | None) -> Critique: ...


@runtime_checkable
class Learner(Protocol):
    """BIRL / UpdateRoadmap of Alg. 1 lines 9–10: edge costs of the connected roadmap."""

    def reset(self, roadmap: ConnectedRoadmap, rng: np.random.Generator) -> np.ndarray: ...

    def update(self, roadmap: ConnectedRoadmap, guidance: Guidance, labels: Labels) -> np.ndarray: ...


def edge_labels(guidance: Guidance, critique: Critique | Labels) -> np.ndarray:
    """Segment labels → guidance-edge labels: an edge is bad if any of its segments is (an
    unlabelled edge is not bad: see :func:`edge_labelled`)."""
    return LabelUnits.of(len(critique.segment_labels), guidance).labels(critique.segment_labels)


def edge_labelled(guidance: Guidance, critique: Critique | Labels) -> np.ndarray:
    """(K-1,) bool: which guidance edges the critique says something about. An edge is labelled
    when one of its segments is labelled bad (it is bad), or when every segment of it is labelled
    (good); an edge partly unlabelled and not called bad is unlabelled, not good."""
    units = LabelUnits.of(len(critique.segment_labels), guidance)
    return units.labelled(critique.segment_labels, critique.labelled)


@dataclass(frozen=True)
class LabelUnits:
    """What a person labels, and the one numbering every view shows (paper Fig. 3c).

    With guidance a unit is one guidance EDGE: the trajectory segments between two guidance poses
    (the person judges the motion from one pose of the guidance to the next, and the learner
    learns per edge). Without guidance (P-TrajOpt) a unit is one trajectory segment. Unit ``k``
    (0-based here) is shown as number ``k + 1`` in the table, the prompts, the pictures, the
    summary line and ``episode.json``; a unit's label is given to each trajectory segment it holds.
    """

    of_segment: np.ndarray  # (T,) 0-based unit of each trajectory segment, non-decreasing
    kind: str  # "guidance edge" | "trajectory segment"

    @classmethod
    def of(cls, n_segments: int, guidance: Guidance | None) -> LabelUnits:
        if guidance is None:
            return cls(np.arange(n_segments), "trajectory segment")
        return cls(guidance.edge_of_segment(n_segments), "guidance edge")

    def __len__(self) -> int:
        return int(self.of_segment.max()) + 1 if len(self.of_segment) else 0

    def segments(self, k: int) -> tuple[int, int]:
        """First and last trajectory segment of unit ``k`` (0-based, inclusive): waypoints first .. last+1."""
        held = np.flatnonzero(self.of_segment == k)
        return int(held[0]), int(held[-1])

    def labels(self, segment_labels: np.ndarray) -> np.ndarray:
        """(U,) True = good: a unit is good iff every segment it holds is."""
        good = np.ones(len(self), dtype=bool)
        np.logical_and.at(good, self.of_segment, np.asarray(segment_labels, dtype=bool))
        return good

    def labelled(self, segment_labels: np.ndarray, labelled: np.ndarray | None) -> np.ndarray:
        """(U,) bool: a unit says something when a labelled segment of it is bad, or every segment
        of it is labelled (``labelled`` None: every unit)."""
        if labelled is None:
            return np.ones(len(self), dtype=bool)
        labelled = np.asarray(labelled, dtype=bool)
        full = np.ones(len(self), dtype=bool)
        np.logical_and.at(full, self.of_segment, labelled)
        called_bad = np.zeros(len(self), dtype=bool)
        np.logical_or.at(called_bad, self.of_segment, labelled & ~np.asarray(segment_labels, dtype=bool))
        return full | called_bad

    def segment_labels(self, unit_labels: np.ndarray) -> np.ndarray:
        """(T,) the label of each trajectory segment, from its unit's."""
        return np.asarray(unit_labels, dtype=bool)[self.of_segment]


def number_spans(numbers) -> str:
    """The numbers shown to a person, as ranges: [3, 4, 5, 9] → '3-5, 9' ('none' when empty)."""
    numbers = [int(n) for n in numbers]
    if not numbers:
        return "none"
    out, start = [], numbers[0]
    for a, b in zip(numbers, numbers[1:] + [None]):
        if b is None or b != a + 1:
            out.append(f"{start}" if start == a else f"{start}-{a}")
            start = b
    return ", ".join(out)
