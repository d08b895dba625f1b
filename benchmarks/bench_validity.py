"""The planner's validity check before and after it was compiled (medians and ratios; not a test).

    python benchmarks/bench_validity.py [--repeats 200]

On one fetch_box training problem's sensed map: one configuration check, a batch of 1000, and
one motion check over the motions OMPL's RRTConnect actually asks for while it plans that problem
(recorded from a real solve), then whole OMPL solves. "before" is the numpy check the planner used
until the compiled one (pinocchio FK per call, numpy sphere × box distances with a ball broad
phase, the same formulas of blind_cli.collision), kept here as the baseline; "after" is
blind_cli.validity through SensedValidity, as the planners call it. Both give the same verdicts
(tests/test_validity.py), which this script checks again on everything it times.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from blind_cli import collision
from blind_cli.planners.ompl import SensedValidity, plan_on_sensed_map
from blind_cli.scenario import load_scenario, resolve_scenario
from blind_cli.world.problems import load_robot, sample_problem, train_seeds
from timing import median_seconds  # benchmarks/timing.py (scripts run from this folder)


class NumpyValidity(SensedValidity):
    """The check before it was compiled: pinocchio centres per call, numpy distances."""

    def __post_init__(self):
        self.box_radius = np.linalg.norm(self.boxes.half, axis=1)

    def _centers(self, Q):
        return self.robot._centers(*self.robot._placements(Q, jacobians=False))  # pinocchio's forward pass

    def _valid(self, Q, C) -> bool:
        if len(self.boxes):
            c, r = C.reshape(-1, 3), np.tile(self.robot.sphere_radii, len(Q))
            near = self._near(c, r)
            if len(near) and collision.sphere_box_sd(c[near], r[near], self.boxes)[0].min() < self.margin:
                return False
        i, j = self.robot.self_pairs.T
        return bool((np.linalg.norm(C[:, i] - C[:, j], axis=-1) - self.robot._pair_radii).min() >= self.self_margin)

    def _near(self, centers, radii):
        b = self.boxes.centers
        d2 = np.sum(centers**2, axis=1)[:, None] - 2.0 * centers @ b.T + np.sum(b**2, axis=1)[None]
        reach = radii[:, None] + self.box_radius[None] + self.margin
        return np.flatnonzero(np.any(d2 < reach * reach, axis=1))

    def is_valid(self, q) -> bool:
        Q = np.asarray(q, dtype=float)[None]
        return self._valid(Q, self._centers(Q))

    def configurations_valid(self, Q) -> np.ndarray:
        return np.array([self.is_valid(q) for q in Q])

    def segment_valid(self, q0, q1) -> bool:
        delta = np.asarray(q1, float) - np.asarray(q0, float)
        n = max(int(np.ceil(max(np.abs(delta).max() / self.joint_step, np.abs(delta).sum() / self.bend))), 1)
        Q = q0 + np.linspace(0.0, 1.0, n + 1)[:, None] * delta
        C = self._centers(Q)
        ok = self._valid(Q, C)
        if ok and len(self.boxes):
            c0, c1 = C[:-1].reshape(-1, 3), C[1:].reshape(-1, 3)
            r = np.tile(self.robot.sphere_radii, len(Q) - 1)
            near = self._near((c0 + c1) / 2, r + np.linalg.norm(c1 - c0, axis=1) / 2)
            if len(near):
                ok = bool(
                    collision.swept_sphere_box_sd(c0[near], c1[near], r[near], self.boxes)[0].min() >= self.margin
                )
        return ok


class Recording(SensedValidity):
    """SensedValidity that keeps every motion OMPL asks it to check."""

    def __post_init__(self):
        super().__post_init__()
        self.motions = []

    def segment_valid(self, q0, q1) -> bool:
        self.motions.append((np.array(q0, float), np.array(q1, float)))
        return super().segment_valid(q0, q1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=200)
    parser.add_argument("--solves", type=int, default=5)
    args = parser.parse_args()
    scenario = load_scenario(resolve_scenario("fetch_box"))
    robot = load_robot(scenario)
    problem = sample_problem(scenario, robot, train_seeds(scenario, 1)[0]).planning
    boxes = problem.sensed.boxes
    before = NumpyValidity(robot, boxes, 0.0, scenario.roadmap.check_resolution)
    t = time.perf_counter()
    after = SensedValidity(robot, boxes, 0.0, scenario.roadmap.check_resolution)
    after.is_valid(problem.start), after.segment_valid(problem.start, problem.goal)
    first = time.perf_counter() - t
    print(
        f"fetch_box, one training problem's sensed map: {len(boxes)} boxes, {len(robot.sphere_radii)} spheres, "
        f"{len(robot.self_pairs)} self pairs; first compiled call (incl. loading numba's cache) {first:.2f} s; "
        f"load {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores"
    )

    rng = np.random.default_rng(0)
    Q = np.clip(problem.start + rng.normal(scale=0.5, size=(1000, robot.dof)), robot.lower, robot.upper)
    recording = Recording(robot, boxes, 0.0, scenario.roadmap.check_resolution)
    plan_on_sensed_map(
        problem,
        problem.start,
        problem.goal,
        scenario.planner.waypoints,
        recording,
        scenario.roadmap.demo_planner,
        10.0,
        seed=1,
    )
    motions = recording.motions[:200]
    assert np.array_equal(before.configurations_valid(Q), after.configurations_valid(Q)), "verdicts differ"
    assert [before.segment_valid(a, b) for a, b in motions] == [after.segment_valid(a, b) for a, b in motions]

    cases = list(Q[:50])
    rows = []
    for name, fn, _, n in [
        ("one configuration", lambda v: [v.is_valid(q) for q in cases], None, len(cases)),
        ("a batch of 1000 configurations", lambda v: v.configurations_valid(Q), None, 1),
        (
            f"one motion (RRTConnect's, {len(motions)} recorded)",
            lambda v: [v.segment_valid(a, b) for a, b in motions],
            None,
            len(motions),
        ),
    ]:
        reps_before = max(3, args.repeats // 20)
        tb = median_seconds(lambda fn=fn: fn(before), reps_before, warmup=True) / n
        ta = median_seconds(lambda fn=fn: fn(after), args.repeats, warmup=True) / n
        cb = median_seconds(lambda fn=fn: fn(before), reps_before, clock=time.process_time) / n
        ca = median_seconds(lambda fn=fn: fn(after), args.repeats, clock=time.process_time) / n
        rows.append((name, tb, ta, cb, ca))

    def solve(v, seed):
        return plan_on_sensed_map(
            problem,
            problem.start,
            problem.goal,
            scenario.planner.waypoints,
            v,
            scenario.roadmap.demo_planner,
            30.0,
            seed=seed,
        )

    # OMPL seeds once per process: the solves differ in their sequence, not their seed
    solves_after = [
        solve(SensedValidity(robot, boxes, 0.0, scenario.roadmap.check_resolution), s) for s in range(args.solves)
    ]
    solves_before = [solve(before, s) for s in range(max(1, args.solves // 2))]
    sb = float(np.median([p.seconds for p in solves_before]))
    sa = float(np.median([p.seconds for p in solves_after]))
    rows.append(("one OMPL plan (RRTConnect, solve + simplify + re-check)", sb, sa, float("nan"), float("nan")))

    print("wall: median wall time; CPU: median CPU time of this process (less inflated by other load)")
    print(
        f"{'check':56s} {'before':>10s} {'after':>10s} {'ratio':>6s} {'before CPU':>11s} {'after CPU':>10s} {'ratio':>6s}"
    )
    for name, tb, ta, cb, ca in rows:
        print(
            f"{name:56s} {_fmt(tb):>10s} {_fmt(ta):>10s} {tb / ta:6.1f} {_fmt(cb):>11s} {_fmt(ca):>10s} {cb / ca:6.1f}"
        )
    print(
        f"plans found: before {sum(p.path is not None for p in solves_before)}/{len(solves_before)}, "
        f"after {sum(p.path is not None for p in solves_after)}/{len(solves_after)}; load {os.getloadavg()[0]:.1f}"
    )


def _fmt(seconds: float) -> str:
    if seconds != seconds:
        return "-"
    return f"{seconds * 1e6:.1f} µs" if seconds < 1e-3 else f"{seconds * 1e3:.2f} ms"


if __name__ == "__main__":
    main()
