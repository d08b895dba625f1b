"""The compiled validity check (blind_cli.kinematics, blind_cli.validity) against pinocchio and
against the numpy formulas of blind_cli.collision, on real sensed maps and random motions."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from blind_cli import collision
from blind_cli.box_distance import box_sd_values, segment_box_sd
from blind_cli.planners.ompl import ARC_TOLERANCE, BEND, SensedValidity
from blind_cli.validity import CompiledValidity, bisection_order


def pinocchio_centers(robot, Q) -> np.ndarray:
    """Sphere centres by pinocchio alone: forward kinematics, then the geometry placements."""
    gdata = pin.GeometryData(robot.geometry)
    data = robot.model.createData()
    out = []
    for qp in robot._pin_q(np.atleast_2d(Q)):
        pin.updateGeometryPlacements(robot.model, data, robot.geometry, gdata, qp)
        out.append([np.array(m.translation, copy=True) for m in gdata.oMg])  # copies: oMg is updated in place
    return np.array(out)


def reference_valid(robot, Q, boxes, margin, self_margin=0.0) -> np.ndarray:
    """The configuration check from collision.py's numpy formulas and pinocchio's centres."""
    C = pinocchio_centers(robot, Q)
    ok = np.ones(len(C), dtype=bool)
    if len(boxes):
        sd, _ = collision.sphere_box_sd(C.reshape(-1, 3), np.tile(robot.sphere_radii, len(C)), boxes)
        ok &= sd.reshape(len(C), -1).min(axis=1) >= margin
    i, j = robot.self_pairs.T
    ok &= (np.linalg.norm(C[:, i] - C[:, j], axis=-1) - robot.sphere_radii[i] - robot.sphere_radii[j]).min(
        axis=1
    ) >= self_margin
    return ok


def reference_motion_valid(robot, q0, q1, boxes, margin, joint_step=0.02, bend=BEND) -> bool:
    """SensedValidity's swept motion check before it was compiled: equal sub-steps (|δ|∞ ≤ joint_step,
    |δ|₁ ≤ bend), each valid, and every sphere's chord between them swept (collision.swept_sphere_box_sd)."""
    delta = q1 - q0
    n = max(int(np.ceil(max(np.abs(delta).max() / joint_step, np.abs(delta).sum() / bend))), 1)
    Q = q0 + np.linspace(0.0, 1.0, n + 1)[:, None] * delta
    if not reference_valid(robot, Q, boxes, margin).all():
        return False
    if not len(boxes):
        return True
    C = pinocchio_centers(robot, Q)
    sd, _, _ = collision.swept_sphere_box_sd(
        C[:-1].reshape(-1, 3), C[1:].reshape(-1, 3), np.tile(robot.sphere_radii, n), boxes
    )
    return bool(sd.min() >= margin)


@pytest.fixture(scope="module")
def sensed(scenario, robot):
    from blind_cli.world.problems import sample_problem, train_seeds

    return sample_problem(scenario, robot, train_seeds(scenario, 1)[0]).planning


def rotated_boxes(rng, n=6) -> collision.Boxes:
    """Oriented boxes around the arm's workspace (the sensed maps' boxes are axis-aligned)."""

    def rotation(v):
        return pin.exp3(v)

    centers = rng.uniform([0.2, -0.6, 0.2], [1.0, 0.6, 1.3], size=(n, 3))
    return collision.Boxes(
        centers, np.array([rotation(rng.normal(size=3)) for _ in range(n)]), rng.uniform(0.02, 0.25, size=(n, 3))
    )


def test_compiled_fk_equals_pinocchio(robot):
    rng = np.random.default_rng(3)
    Q = np.array([robot.random_configuration(rng) for _ in range(300)])
    assert np.abs(robot.sphere_centers(Q) - pinocchio_centers(robot, Q)).max() < 1e-9


def test_compiled_fk_equals_pinocchio_on_the_panda():
    from blind_cli.errors import BlindError
    from blind_cli.robot import load_panda

    try:
        panda = load_panda()
    except BlindError as exc:  # without the panda extra
        pytest.skip(str(exc))
    rng = np.random.default_rng(4)
    Q = np.array([panda.random_configuration(rng) for _ in range(100)])
    assert np.abs(panda.sphere_centers(Q) - pinocchio_centers(panda, Q)).max() < 1e-9


@pytest.mark.parametrize("kind", ["sensed", "rotated"])
def test_configuration_verdicts_equal_the_numpy_check(robot, sensed, kind):
    rng = np.random.default_rng(5)
    boxes = sensed.sensed.boxes if kind == "sensed" else rotated_boxes(rng)
    near = np.clip(sensed.start + rng.normal(scale=0.5, size=(1500, robot.dof)), robot.lower, robot.upper)
    Q = np.vstack([near, [robot.random_configuration(rng) for _ in range(1500)]])
    margin = ARC_TOLERANCE
    expected = reference_valid(robot, Q, boxes, margin)
    assert 0.2 < expected.mean() < 0.9  # both verdicts are well represented
    compiled = CompiledValidity(robot, boxes, margin)
    assert np.array_equal(compiled.configurations_valid(Q), expected)
    assert [compiled.is_valid(q) for q in Q[:300]] == list(expected[:300])
    assert compiled.checks == len(Q) + 300


def test_sphere_clusters_split_each_joints_spheres_into_small_sets(robot):
    from blind_cli.validity import sphere_clusters

    joint, local = robot.chain.sphere_joint, robot.chain.sphere_local
    for size in (1, 2, 6, 1000):
        body = sphere_clusters(joint, local, size)
        counts = np.bincount(body)
        assert counts.min() >= 1 and counts.max() <= size  # every body index used, none too big
        assert all(len(np.unique(joint[body == k])) == 1 for k in range(len(counts)))  # one joint each
        if size >= np.bincount(joint).max():
            assert len(counts) == len(np.unique(joint))  # a big enough size keeps whole links


@pytest.mark.parametrize("size", [1, 1000])
def test_verdicts_do_not_depend_on_the_cluster_size(robot, size):
    """The body broad phase only skips what cannot be within the margin: single spheres, whole
    links and the default clusters give the same configuration and motion verdicts."""
    from blind_cli.validity import RobotPack, robot_pack

    rng = np.random.default_rng(11)
    boxes = rotated_boxes(rng)
    Q = np.array([robot.random_configuration(rng) for _ in range(800)])
    default = CompiledValidity(robot, boxes, ARC_TOLERANCE)
    starts = Q[default.configurations_valid(Q)][:100]
    ends = np.clip(starts + rng.normal(scale=0.3, size=starts.shape), robot.lower, robot.upper)
    expected = default.configurations_valid(Q), [default.motion_valid(a, b) for a, b in zip(starts, ends)]
    pack = robot_pack(robot)
    try:
        robot._pack = RobotPack(robot, size)
        other = CompiledValidity(robot, boxes, ARC_TOLERANCE)
        got = other.configurations_valid(Q), [other.motion_valid(a, b) for a, b in zip(starts, ends)]
    finally:
        robot._pack = pack
    assert np.array_equal(got[0], expected[0]) and got[1] == expected[1]
    assert 0.1 < expected[0].mean() < 0.9 and 0.05 < np.mean(expected[1]) < 0.95


@pytest.mark.parametrize("kind", ["sensed", "rotated"])
@pytest.mark.parametrize(
    "seed, n, scale, valid", [(6, 150, 0.3, (0.2, 0.95)), (9, 60, 1.0, (0.1, 0.9))], ids=["short", "long"]
)
def test_motion_verdicts_equal_the_numpy_swept_check(robot, sensed, kind, seed, n, scale, valid):
    """Random motions from valid starts, short and long (tens to hundreds of sub-steps, colliding
    anywhere along them): the compiled check, sub-steps in bisection order, gives the verdict of
    the dense numpy walk from the start."""
    rng = np.random.default_rng(seed)
    boxes = sensed.sensed.boxes if kind == "sensed" else rotated_boxes(rng)
    validity = SensedValidity(robot, boxes, 0.0, 0.02)
    starts = np.clip(sensed.start + rng.normal(scale=0.4, size=(2000, robot.dof)), robot.lower, robot.upper)
    starts = starts[validity.configurations_valid(starts)][:n]
    ends = np.clip(starts + rng.normal(scale=scale, size=starts.shape), robot.lower, robot.upper)
    got = [validity.segment_valid(a, b) for a, b in zip(starts, ends)]
    expected = [reference_motion_valid(robot, a, b, boxes, validity.margin) for a, b in zip(starts, ends)]
    assert got == expected
    assert valid[0] < np.mean(expected) < valid[1]


@pytest.mark.parametrize("pieces", [1, 4, 7])
def test_a_thin_wall_between_two_sub_steps_is_caught(robot, pieces):
    """Every sub-step clear, the chord through a 1 mm wall between two of them is not: the swept
    check (the middle chord of a motion cut into ``pieces``, the chords checked in bisection order)."""
    q0 = np.array([0.2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    q1 = q0.copy()
    q1[1] = 0.3 * pieces  # shoulder pan: the gripper sweeps ~25 cm sideways per sub-step
    Q = q0 + np.linspace(0.0, 1.0, pieces + 1)[:, None] * (q1 - q0)
    k = pieces // 2  # the chord k -> k + 1
    c0, c1 = robot.sphere_centers(Q[[k, k + 1]])
    tip = np.argmax(np.linalg.norm(c1 - c0, axis=1))
    x = (c1[tip] - c0[tip]) / np.linalg.norm(c1[tip] - c0[tip])
    y = np.cross(x, [0.0, 0.0, 1.0])
    y /= np.linalg.norm(y)
    wall = collision.Boxes(
        ((c0[tip] + c1[tip]) / 2)[None], np.stack([x, y, np.cross(x, y)], axis=1)[None], np.array([[5e-4, 0.03, 0.03]])
    )
    step = 0.3 + 1e-9  # one sub-step per 0.3 rad of the pan joint
    assert reference_valid(robot, Q, wall, 0.0).all()
    assert not reference_motion_valid(robot, q0, q1, wall, 0.0, joint_step=step, bend=10.0)
    compiled = CompiledValidity(robot, wall, 0.0, joint_step=step, bend=10.0)
    assert all(compiled.is_valid(q) for q in Q)
    assert not compiled.motion_valid(q0, q1)
    assert compiled.motion_valid(q0, Q[k]) and compiled.motion_valid(Q[k + 1], q1)  # the wall's chord alone


def test_bisection_order_visits_every_sub_step_once_the_end_first():
    assert list(bisection_order(8)) == [8, 4, 2, 6, 1, 3, 5, 7, 0]
    assert list(bisection_order(1)) == [1, 0] and list(bisection_order(0)) == [0]
    for n in range(2, 300):
        order = bisection_order(n)
        assert sorted(order) == list(range(n + 1)) and order[0] == n and order[-1] == 0
        assert order[1] == n // 2


def test_segment_distance_is_the_minimum_along_the_segment():
    rng = np.random.default_rng(7)
    s = np.linspace(0.0, 1.0, 4001)
    for _ in range(300):
        a, b, h = rng.normal(scale=0.3, size=3), rng.normal(scale=0.4, size=3), rng.uniform(0.01, 0.2, size=3)
        if rng.random() < 0.2:
            b[rng.integers(3)] = 0.0  # parallel to a face
        values = box_sd_values(a + s[:, None] * b, h)
        exact, at = segment_box_sd(a, b, h)
        assert exact <= values.min() + 1e-12 and exact >= values.min() - np.linalg.norm(b) / 4000
        assert abs(box_sd_values(a + at * b, h) - exact) < 1e-12  # the argmin is where the minimum is


def test_the_oracles_swept_self_clearance_equals_the_numpy_formula(robot):
    """The compiled swept self distance (with its body broad phase) against the closed form over
    every pair, on random paths cut into sub-steps as the oracle cuts them."""
    from blind_cli.critics.oracle import subdivide, swept_self_clearance

    rng = np.random.default_rng(8)
    for _ in range(5):
        Q = np.array([robot.random_configuration(rng) for _ in range(4)])
        sub = subdivide(robot, Q, 0.05, 0.05)
        i, j = robot.self_pairs.T
        C0, C1 = sub.centers[sub.first], sub.centers[sub.first + 1]
        e0, e1 = C0[:, i] - C0[:, j], C1[:, i] - C1[:, j]
        delta = e1 - e0
        tau = np.clip(
            -np.einsum("mpk,mpk->mp", e0, delta) / np.maximum(np.einsum("mpk,mpk->mp", delta, delta), 1e-18), 0, 1
        )
        gap = np.linalg.norm(e0 + tau[..., None] * delta, axis=2) - robot.sphere_radii[i] - robot.sphere_radii[j]
        expected = np.full(len(sub.counts), np.inf)
        np.minimum.at(expected, sub.segment[sub.first], gap.min(axis=1))
        assert np.allclose(swept_self_clearance(sub, robot), expected, rtol=0, atol=1e-12)
