"""Inverse kinematics before and after it was compiled (medians and ratios; not a test).

    python benchmarks/bench_ik.py [--targets 300]

On Fetch: IK of random reachable end-effector poses (full pose and position only), one DLS run of
at most 100 iterations from a random start, as ``Robot.ik`` makes them when a problem's start and
goal are sampled. "before" is the loop through pinocchio's bindings the robot used until the
compiled one (forwardKinematics, updateFramePlacement, log6, Jlog6, computeFrameJacobian per
iteration), kept here as the baseline; "after" is ``Robot.ik`` (:func:`blind_cli.ik.dls`). The
script also counts how often both give the same answer (the same solution to 1e-6, or both none).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
import pinocchio as pin

from blind_cli.robot import IK_DAMPING, IK_MAX_STEP, LWA, load_fetch
from timing import median_seconds  # benchmarks/timing.py (scripts run from this folder)


def pinocchio_dls(robot, q, goal: pin.SE3, position_only: bool, iterations: int = 100):
    """The loop before it was compiled: q ← project(q + Jᵀ(J Jᵀ + λI)⁻¹ e) through the bindings."""
    model, data, fid = robot.model, robot.data, robot._frame_id(None)
    q = robot._project(np.array(q, dtype=float))
    for _ in range(iterations):
        qp = robot._pin_q(q[None])[0]
        pin.forwardKinematics(model, data, qp)
        oMf = pin.updateFramePlacement(model, data, fid)
        dp = goal.translation - oMf.translation
        if position_only:
            if np.linalg.norm(dp) <= 1e-3:
                return q
            err = dp
            J = pin.computeFrameJacobian(model, data, qp, fid, LWA)[:3, robot._v_index]
        else:
            iMd = oMf.actInv(goal)
            err = pin.log6(iMd).vector
            if np.linalg.norm(dp) <= 1e-3 and np.linalg.norm(err[3:]) <= 1e-2:
                return q
            J_local = pin.computeFrameJacobian(model, data, qp, fid, pin.ReferenceFrame.LOCAL)[:, robot._v_index]
            J = pin.Jlog6(iMd.inverse()) @ J_local
        dq = J.T @ np.linalg.solve(J @ J.T + IK_DAMPING * np.eye(len(err)), err)
        dq *= min(1.0, IK_MAX_STEP / (np.abs(dq).max() + 1e-12))
        q = robot._project(q + dq)
    return None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--targets", type=int, default=300)
    args = ap.parse_args()
    robot = load_fetch()
    rng = np.random.default_rng(0)
    cases = []
    for _ in range(args.targets):
        T = robot.fk(robot.random_configuration(rng))
        for position_only in (False, True):
            cases.append((T, robot.random_configuration(rng), position_only))
    robot.ik(cases[0][0], rng, seed_q=cases[0][1], attempts=1)  # compiled code loaded before timing
    same = found = 0
    for T, q0, po in cases:
        a = pinocchio_dls(robot, q0, pin.SE3(T), po)
        b = robot.ik(T, rng, seed_q=q0, position_only=po, attempts=1)
        found += b is not None
        same += (a is None and b is None) or (a is not None and b is not None and np.abs(a - b).max() < 1e-6)
    print(
        f"{len(cases)} IK runs (half position only): {found} found a solution; the compiled loop and pinocchio's"
        f" agree on {same} ({same / len(cases):.1%}) · load {os.getloadavg()[0]:.1f}"
    )
    for clock, name in ((time.perf_counter, "wall"), (time.process_time, "CPU")):
        before = median_seconds(
            lambda: [pinocchio_dls(robot, q0, pin.SE3(T), po) for T, q0, po in cases[:40]], 5, clock=clock
        )
        after = median_seconds(
            lambda: [robot.ik(T, rng, seed_q=q0, position_only=po, attempts=1) for T, q0, po in cases[:40]],
            5,
            clock=clock,
        )
        print(
            f"  {name}: per IK run (<= 100 iterations) pinocchio loop {before / 40 * 1e3:.2f} ms,"
            f" compiled {after / 40 * 1e3:.3f} ms · {before / after:.0f}x"
        )


if __name__ == "__main__":
    main()
