"""Initial trajectories of the SQP: the straight line (plain mode), a perturbed one (restarts),
and the guided one through one configuration per guidance pose, each on the IK branch that makes
the trajectory shortest (:func:`nearest_twins`, Viterbi over ``Robot.equivalent_configurations``),
optionally re-solved by IK (``init_ik``)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from blind_cli.box_distance import box_sd
from blind_cli.contracts import Guidance, PlanningProblem
from blind_cli.validity import CompiledValidity


def straight_line(start: np.ndarray, goal: np.ndarray, n: int) -> np.ndarray:
    """``n`` waypoints evenly spaced from ``start`` to ``goal`` (n,d)."""
    s = np.linspace(0.0, 1.0, n)[:, None]
    return (1.0 - s) * start + s * goal


def guided_initial(
    problem: PlanningProblem,
    guidance: Guidance,
    rng: np.random.Generator,
    init_ik: str = "line",
    position_only: bool = False,
) -> np.ndarray:
    """Through one configuration per guidance pose at its timestep, linearly in between.

    The vertices' stored configurations come from other demonstrations, often on another IK
    branch than this problem's start and goal (a roll joint π away), which would make the
    initial trajectory jump several radians in one step. With ``init_ik`` each pose is
    re-solved by IK seeded where the start→goal line is at τ_k, keeping the branch of the
    neighbours; the stored configuration is kept when that IK fails.
    """
    T = problem.waypoints - 1
    tau = guidance.timesteps_for(T)
    Q = np.array(guidance.configurations, dtype=float)
    Q[0], Q[-1] = problem.start, problem.goal
    Q = nearest_twins(problem.robot, Q, tau)
    if init_ik == "line":
        line = straight_line(Q[0], Q[-1], T + 1)
        for k in range(1, len(tau) - 1):  # one IK per guidance pose, K is small
            q = problem.robot.ik(guidance.poses[k], rng, seed_q=line[tau[k]], position_only=position_only, attempts=1)
            if q is not None:
                Q[k] = q
    elif init_ik in ("chain", "track"):
        Q = chained(problem, guidance, Q, tau, rng, position_only)
    if init_ik == "track":
        return tracked(problem, guidance, Q, tau, rng, position_only)
    t = np.arange(T + 1)
    seg = np.clip(np.searchsorted(tau, t, side="right") - 1, 0, len(tau) - 2)  # the segment of each timestep
    s = ((t - tau[seg]) / (tau[seg + 1] - tau[seg]))[:, None]
    return (1.0 - s) * Q[seg] + s * Q[seg + 1]


def chained(
    problem: PlanningProblem,
    guidance: Guidance,
    Q: np.ndarray,
    tau: np.ndarray,
    rng: np.random.Generator,
    position_only: bool = False,
) -> np.ndarray:
    """Each inner guidance pose solved by IK twice, along a chain from the start (seeded at the
    previous pose's solution) and along one back from the goal; per pose the candidates are
    those two and the stored configuration's twins, and the shortest trajectory through them
    wins (:func:`shortest_through`). The backward chain keeps the last poses on the goal's
    branch, so the arm does not switch branches in the final segment."""
    robot, K = problem.robot, len(Q)

    def solve(k, seed):
        return robot.ik(guidance.poses[k], rng, seed_q=seed, position_only=position_only, attempts=1)

    forward, backward = Q.copy(), Q.copy()
    for k in range(1, K - 1):
        q = solve(k, forward[k - 1])
        forward[k] = q if q is not None else Q[k]
    for k in range(K - 2, 0, -1):
        q = solve(k, backward[k + 1])
        backward[k] = q if q is not None else Q[k]
    candidates = (
        [Q[:1]] + [np.vstack([forward[k], backward[k], twins_of(robot, Q[k])]) for k in range(1, K - 1)] + [Q[-1:]]
    )
    return shortest_through(candidates, tau)


#: :func:`tracked`'s sub-steps along a guidance segment: no longer than this (m) ...
TRACK_STEP = 0.02
#: ... nor turning the end effector more than this (rad)
TRACK_TURN = 0.1


def tracked(
    problem: PlanningProblem,
    guidance: Guidance,
    Q: np.ndarray,
    tau: np.ndarray,
    rng: np.random.Generator,
    position_only: bool = False,
) -> np.ndarray:
    """(T+1, d): every waypoint on the straight segment between the two guidance poses around it.

    A joint-linear initial trajectory meets the guidance poses only at their timesteps; between
    two poses whose configurations lie far apart in joint space (another IK branch, another
    posture of the redundant arm) the end effector swings far off the segment the roadmap edge
    stands for, and the critique of that motion is credited to an edge it did not follow
    (`docs/experiments.md`, 2026-12-22b: a median 26.7 cm off on the edges called bad, 0.5 cm on
    the good ones). Here the end effector walks each segment instead, its position linear and its
    orientation along the geodesic (slerp), in sub-steps of at most :data:`TRACK_STEP` and
    :data:`TRACK_TURN`, each solved by IK seeded at the sub-step before (a continuation: the arm
    keeps its branch).

    The problem's start and goal configurations need not lie on one branch along the guidance
    (the walk from the start reaches the goal pose up to 4 rad from the goal configuration on
    most of fetch_box's problems): the arm must change posture somewhere, and the critique of
    that motion lands on the edge where it happens. The walk therefore runs backward from the
    goal configuration, and the change is made on the start edge, in the open beside the box
    where the start is: the start edge is the problem's own (ConnectToRoadmap's), so no edge of
    the task model, whose labels a session carries to the next problem, is blamed for it (on the
    goal edge, inside the box, the change was rejected 7 times in 12, `docs/experiments.md`). A
    sub-step the IK cannot follow, or a roll joint wrapping at ±π (the joint limits make that a
    full turn back), breaks the walk: the rest of that edge is crossed joint-linearly to ``Q``'s
    configuration of its far end (the chain's), as without tracking."""
    T = int(tau[-1])
    _, X = _walk(problem.robot, guidance.poses[::-1], T - tau[::-1], Q[::-1], rng, position_only)
    return np.vstack([Q[:1], X[::-1][1:]])


def _walk(robot, poses, tau, Q, rng, position_only) -> tuple[int, np.ndarray]:
    """The end effector walked from Q[0] along poses[0] → poses[1] → …: its breaks and one
    configuration per waypoint (T+1, d) (:func:`tracked`)."""
    import pinocchio as pin

    X = np.empty((int(tau[-1]) + 1, len(Q[0])))
    q = X[0] = Q[0]
    roll, breaks = np.asarray(getattr(robot, "_continuous", np.zeros(len(q), bool))), 0
    for k in range(len(tau) - 1):
        A, B = poses[k], poses[k + 1]
        dp, w = B[:3, 3] - A[:3, 3], pin.log3(A[:3, :3].T @ B[:3, :3])
        span = int(tau[k + 1] - tau[k])
        sub = max(1, int(np.ceil(max(np.linalg.norm(dp) / TRACK_STEP, np.linalg.norm(w) / TRACK_TURN) / span)))
        at, ok = q, True
        for j in range(1, span * sub + 1):
            s = j / (span * sub)
            pose = np.eye(4)
            pose[:3, :3], pose[:3, 3] = A[:3, :3] @ pin.exp3(s * w), A[:3, 3] + s * dp
            nxt = robot.ik(pose, rng, seed_q=at, position_only=position_only, attempts=1)
            if nxt is None or np.any(np.abs(nxt - at)[roll] > np.pi / 2):  # lost, or wrapped at ±π
                ok = False
                break
            at = nxt
            if j % sub == 0:
                X[tau[k] + j // sub] = at
        if not ok:  # joint-linear to the chain's configuration of the far end
            breaks += 1
            frac = (np.arange(1, span + 1) / span)[:, None]
            X[tau[k] + 1 : tau[k + 1] + 1] = (1.0 - frac) * q + frac * Q[k + 1]
            at = Q[k + 1]
        q = at
    return breaks, X


def perturbed(
    problem: PlanningProblem,
    X: np.ndarray,
    rng: np.random.Generator,
    blend: float,
    self_safe_distance: float,
    tries: int = 20,
) -> np.ndarray:
    """X with its mid-time waypoint pulled ``blend`` of the way toward a random configuration, a hat in between.

    The moved waypoint is drawn again (up to ``tries`` times) while it collides on the sensed
    map or with itself: a start inside an obstacle is the local minimum SCP cannot leave.
    """
    robot, T = problem.robot, len(X) - 1
    hat = 1.0 - np.abs(np.arange(T + 1) - T / 2.0) / (T / 2.0)
    # the compiled configuration check (blind_cli.validity), the same test as robot_clearance ≥ d_s
    # and self_clearance ≥ self_safe_distance at ~3 µs instead of ~0.35 ms a draw
    free = CompiledValidity(robot, problem.sensed.boxes, float(problem.safe_distance), self_safe_distance)
    for _ in range(tries):
        shift = blend * (robot.random_configuration(rng) - X[T // 2])
        mid = np.clip(X[T // 2] + shift, robot.lower, robot.upper)
        if free.is_valid(mid):
            break
    return X + hat[:, None] * shift


def collision_costs(problem: PlanningProblem, candidates: list[np.ndarray], pieces: int = 4) -> np.ndarray:
    """How deep each candidate initial trajectory (T+1,d) runs through the sensed map: the mean,
    over its segments cut into ``pieces`` equal sub-steps, of the deepest sphere's shortfall
    max(0, d_s − sd) (m). TrajOpt converges from a start that crosses few obstacles, and stalls
    where a segment passes a sphere through a wall (the hinge's gradients on both sides cancel):
    on MotionBenchMaker's box problems the least-colliding of 12 candidates converged on 13 of 22
    problems, a random one on 4 in 10 (docs/experiments.md). Self-collision is left out (the
    random candidates' moved waypoint is drawn free of it). Compiled (:func:`_shortfalls`)."""
    boxes = problem.sensed.boxes
    if len(boxes) == 0 or not candidates:
        return np.zeros(len(candidates))
    X = np.stack(candidates)  # (n,T+1,d)
    s = (np.arange(pieces) / pieces)[None, None, :, None]
    Q = np.concatenate(
        [(X[:, :-1, None] * (1.0 - s) + X[:, 1:, None] * s).reshape(len(X), -1, X.shape[2]), X[:, -1:]], 1
    )
    C = problem.robot.sphere_centers(Q.reshape(-1, X.shape[2]))
    out = np.empty(len(C))
    arrays = [np.ascontiguousarray(a, dtype=float) for a in (boxes.centers, boxes.rotations, boxes.half)]
    radii = np.ascontiguousarray(problem.robot.sphere_radii, dtype=float)
    _shortfalls(C, radii, *arrays, float(problem.safe_distance), out)
    return out.reshape(len(X), -1).mean(axis=1)


@njit(cache=True)
def _shortfalls(C, radii, box_centers, rotations, half, ds, out):  # pragma: no cover
    """out[n] = max(0, d_s − min over spheres i and boxes b of sd(sphere i at C[n], box b)); a
    pair whose bound |c − o_b| − circumradius_b − r_i cannot lower the running minimum is skipped."""
    circum = np.sqrt((half * half).sum(axis=1))
    for n in range(len(C)):
        least = ds
        for b in range(len(box_centers)):
            R = rotations[b]
            for i in range(len(radii)):
                dx, dy, dz = (
                    C[n, i, 0] - box_centers[b, 0],
                    C[n, i, 1] - box_centers[b, 1],
                    C[n, i, 2] - box_centers[b, 2],
                )
                if math.sqrt(dx * dx + dy * dy + dz * dz) - circum[b] - radii[i] >= least:
                    continue
                px = R[0, 0] * dx + R[1, 0] * dy + R[2, 0] * dz
                py = R[0, 1] * dx + R[1, 1] * dy + R[2, 1] * dz
                pz = R[0, 2] * dx + R[1, 2] * dy + R[2, 2] * dz
                least = min(least, box_sd(px, py, pz, half[b, 0], half[b, 1], half[b, 2]) - radii[i])
        out[n] = ds - least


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
