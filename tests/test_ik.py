"""The compiled IK (blind_cli.ik) piece by piece against pinocchio: frame placements, frame
Jacobians (LOCAL and LOCAL_WORLD_ALIGNED), log6 and Jlog6 near 0, in general and near π; then the
solver's own guarantees. benchmarks/bench_ik.py compares whole runs with the pinocchio loop."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from blind_cli.ik import frame_jacobian, jlog6, log3, log6
from blind_cli.robot import load_fetch

FRAMES = (None, "head_camera_depth_frame", "shoulder_lift_link", "wrist_roll_link")


@pytest.fixture(scope="module")
def fetch():
    return load_fetch()


def test_frame_poses_match_pinocchio(fetch):
    rng = np.random.default_rng(0)
    Q = np.array([fetch.random_configuration(rng) for _ in range(20)])
    for frame in FRAMES:
        fid = fetch._frame_id(frame)
        ours = fetch.fk_many(Q, frame)
        for q, T in zip(Q, ours):
            pin.forwardKinematics(fetch.model, fetch.data, fetch._pin_q(q[None])[0])
            assert np.abs(T - pin.updateFramePlacement(fetch.model, fetch.data, fid).homogeneous).max() < 1e-9
        assert np.array_equal(fetch.fk(Q[3], frame), ours[3])


@pytest.mark.parametrize("local", [True, False])
def test_frame_jacobian_matches_pinocchio(fetch, local):
    rng = np.random.default_rng(1)
    reference = pin.ReferenceFrame.LOCAL if local else pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for frame in FRAMES:
        fid, joint = fetch._frame_id(frame), fetch.frame(frame)[0]
        for _ in range(10):
            q = fetch.random_configuration(rng)
            oR, op = fetch.chain.placements(q)
            T = fetch.fk(q, frame)
            J = np.empty((6, fetch.dof))
            c = fetch.chain
            frame_jacobian(
                oR, op, c.parents, c.axis, c.prismatic, c.q_index, joint, T[:3, :3].copy(), T[:3, 3].copy(), local, J
            )
            qp = fetch._pin_q(q[None])[0]
            ref = pin.computeFrameJacobian(fetch.model, fetch.data, qp, fid, reference)[:, fetch._v_index]
            assert np.abs(J - ref).max() < 1e-9


def _rotations(rng, n):
    """Random rotations at every angle, with many near 0 and near π (the Taylor and diagonal branches)."""
    for k in range(n):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        angle = (rng.uniform(0, np.pi), 10 ** rng.uniform(-9, -2), np.pi - 10 ** rng.uniform(-9, -2), 0.0)[k % 4]
        yield pin.exp3(axis * angle)


def test_log6_and_jlog6_match_pinocchio_on_every_branch():
    rng = np.random.default_rng(2)
    for R in _rotations(rng, 400):
        M = pin.SE3(R, rng.normal(size=3))
        R, p = np.ascontiguousarray(M.rotation), np.ascontiguousarray(M.translation)
        w, v, L = np.empty(3), np.empty(6), np.empty((6, 6))
        log3(R, w)
        log6(R, p, v)
        jlog6(R, p, L)
        assert np.abs(w - pin.log3(R)).max() < 1e-9
        assert np.abs(v - pin.log6(M).vector).max() < 1e-9
        assert np.abs(L - pin.Jlog6(M)).max() < 1e-9


def test_ik_solutions_reach_within_the_tolerances_and_limits(fetch):
    rng = np.random.default_rng(5)
    for position_only in (False, True):
        found = 0
        for _ in range(30):
            target = fetch.fk(fetch.random_configuration(rng))
            q = fetch.ik(target, rng, position_only=position_only, attempts=3)
            if q is None:
                continue
            found += 1
            assert ((q >= fetch.lower) & (q <= fetch.upper)).all()
            T = fetch.fk(q)
            assert np.linalg.norm(T[:3, 3] - target[:3, 3]) <= 1e-3
            if not position_only:
                assert np.linalg.norm(pin.log3(T[:3, :3].T @ target[:3, :3])) <= 1e-2
        assert found >= 25  # reachable targets, three restarts
