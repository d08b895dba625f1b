"""Initial trajectories of the SQP: the straight line (plain mode), a perturbed one (restarts),
and the guided one through one configuration per guidance pose, each on the IK branch that makes
the trajectory shortest (:func:`nearest_twins`, Viterbi over ``Robot.equivalent_configurations``),
optionally re-solved by IK (``init_ik``)."""

from __future__ import annotations

import numpy as np

from blind_cli.collision import robot_clearance, self_clearance
from blind_cli.contracts import Guidance, PlanningProblem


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
    elif init_ik == "chain":
        Q = chained(problem, guidance, Q, tau, rng, position_only)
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
    for _ in range(tries):
        shift = blend * (robot.random_configuration(rng) - X[T // 2])
        mid = np.clip(X[T // 2] + shift, robot.lower, robot.upper)[None]
        if (
            robot_clearance(robot, mid, problem.sensed.boxes)[0] >= problem.safe_distance
            and self_clearance(robot, mid)[0] >= self_safe_distance
        ):
            break
    return X + hat[:, None] * shift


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
