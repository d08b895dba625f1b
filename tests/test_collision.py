"""collision.py against coal and finite differences, and dense path validation on the real Fetch."""

from __future__ import annotations

import coal
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from blind_cli.collision import (
    Boxes,
    path_clearance,
    path_is_free,
    robot_clearance,
    sphere_box_pairs_sd,
    sphere_box_sd,
    swept_pairs_sd,
    swept_sphere_box_sd,
)


def random_boxes(rng, n=6):
    return Boxes(
        rng.uniform(-0.3, 0.3, (n, 3)), Rotation.random(n, random_state=rng).as_matrix(), rng.uniform(0.01, 0.3, (n, 3))
    )


def coal_sd(center, radius, boxes, j):
    req = coal.DistanceRequest()
    req.enable_signed_distance = True
    res = coal.DistanceResult()
    t1 = coal.Transform3s()
    t1.setTranslation(np.asarray(center, dtype=float))
    t2 = coal.Transform3s(boxes.rotations[j], boxes.centers[j])
    d = coal.distance(coal.Sphere(float(radius)), t1, coal.Box(*(2 * boxes.half[j])), t2, req, res)
    return d, -np.asarray(res.normal)  # coal's normal points from the sphere to the box


def test_sphere_box_sd_matches_coal_including_penetration():
    rng = np.random.default_rng(0)
    boxes = random_boxes(rng)
    centers = rng.uniform(-0.6, 0.6, (150, 3))
    radii = rng.uniform(0.01, 0.1, 150)
    sd, normal = sphere_box_sd(centers, radii, boxes)
    assert sd.shape == (150, len(boxes)) and normal.shape == (150, len(boxes), 3)
    assert (sd < 0).sum() > 20 and (sd > 0).sum() > 20  # both regimes are exercised
    for i in range(len(centers)):
        for j in range(len(boxes)):
            d, n = coal_sd(centers[i], radii[i], boxes, j)
            assert sd[i, j] == pytest.approx(d, abs=1e-6)
            np.testing.assert_allclose(normal[i, j], n, atol=1e-6)


def test_sphere_box_gradient_matches_finite_differences():
    rng = np.random.default_rng(1)
    boxes = random_boxes(rng, 4)
    centers = rng.uniform(-0.6, 0.6, (200, 3))
    r = np.full(200, 0.05)
    sd, normal = sphere_box_sd(centers, r, boxes)
    eps = 1e-6
    fd = np.stack(
        [
            (sphere_box_sd(centers + eps * e, r, boxes)[0] - sphere_box_sd(centers - eps * e, r, boxes)[0]) / (2 * eps)
            for e in np.eye(3)
        ],
        axis=-1,
    )
    # the SDF has kinks only on the box's medial surface (inside), a set of measure zero
    close = np.abs(fd - normal).max(axis=-1) < 1e-5
    assert close.mean() > 0.98
    np.testing.assert_allclose(np.linalg.norm(normal, axis=-1), 1.0, atol=1e-12)


def test_swept_sd_is_the_minimum_along_the_segment():
    rng = np.random.default_rng(2)
    boxes = random_boxes(rng)
    c0 = rng.uniform(-0.6, 0.6, (120, 3))
    c1 = rng.uniform(-0.6, 0.6, (120, 3))
    r = rng.uniform(0.01, 0.1, 120)
    sd, s, normal = swept_sphere_box_sd(c0, c1, r, boxes)
    ss = np.linspace(0, 1, 4001)
    pts = c0[:, None] + ss[None, :, None] * (c1 - c0)[:, None]
    dense = sphere_box_sd(pts.reshape(-1, 3), np.repeat(r, len(ss)), boxes)[0].reshape(120, len(ss), -1)
    assert np.all(sd <= dense.min(axis=1) + 1e-12)  # never above any sampled point
    assert np.all(dense.min(axis=1) - sd < 5e-4)  # and no lower than the true minimum
    at_s = sphere_box_sd(
        (c0[:, None] + s[..., None] * (c1 - c0)[:, None]).reshape(-1, 3), np.repeat(r, len(boxes)), boxes
    )[0].reshape(120, len(boxes), len(boxes))
    np.testing.assert_allclose(np.einsum("nbb->nb", at_s), sd, atol=1e-9)  # s locates the minimum
    assert (sd < 0).sum() > 50 and (sd > 0).sum() > 50


def test_swept_gradient_matches_finite_differences():
    rng = np.random.default_rng(3)
    boxes = random_boxes(rng, 3)
    c0 = rng.uniform(-0.6, 0.6, (100, 3))
    c1 = c0 + rng.normal(0, 0.2, (100, 3))
    r = np.full(100, 0.03)
    sd, s, n = swept_sphere_box_sd(c0, c1, r, boxes)
    eps = 1e-6
    for which, weight in ((0, 1 - s), (1, s)):
        fd = []
        for e in np.eye(3):
            plus = [c0 + eps * e, c1] if which == 0 else [c0, c1 + eps * e]
            minus = [c0 - eps * e, c1] if which == 0 else [c0, c1 - eps * e]
            fd.append((swept_sphere_box_sd(*plus, r, boxes)[0] - swept_sphere_box_sd(*minus, r, boxes)[0]) / (2 * eps))
        fd = np.stack(fd, axis=-1)
        close = np.abs(fd - weight[..., None] * n).max(axis=-1) < 1e-4
        assert close.mean() > 0.95


def test_compiled_pair_distances_equal_every_pair_of_the_broadcast_ones():
    # TrajOpt's terms ask for listed (sphere, box) pairs through the compiled kernels; the
    # all-pairs functions broadcast the same formulas in numpy: equal to rounding, inside and
    # outside the boxes, for resting spheres (zero-length capsules) too
    rng = np.random.default_rng(3)
    boxes = random_boxes(rng, 8)
    c0 = rng.uniform(-0.4, 0.4, (400, 3))
    c1 = c0 + rng.normal(0.0, 0.15, (400, 3))
    c1[:40] = c0[:40]
    radii = rng.uniform(0.01, 0.1, 400)
    j = rng.integers(0, len(boxes), 400)
    rows = np.arange(400)
    sd, normal = sphere_box_sd(c0, radii, boxes)
    sd_p, normal_p = sphere_box_pairs_sd(c0, radii, boxes, j)
    assert (sd_p < 0).sum() > 10 and (sd_p > 0).sum() > 10  # both regimes are exercised
    np.testing.assert_allclose(sd_p, sd[rows, j], rtol=0, atol=1e-12)
    np.testing.assert_allclose(normal_p, normal[rows, j], rtol=0, atol=1e-12)
    sw, s, n = swept_sphere_box_sd(c0, c1, radii, boxes)
    sw_p, s_p, n_p = swept_pairs_sd(c0, c1, radii, boxes, j)
    np.testing.assert_allclose(sw_p, sw[rows, j], rtol=0, atol=1e-12)
    np.testing.assert_allclose(s_p, s[rows, j], rtol=0, atol=1e-12)
    outside = sw_p + radii > 1e-9  # the capsule's axis misses the box: one gradient
    np.testing.assert_allclose(n_p[outside], n[rows, j][outside], rtol=0, atol=1e-12)
    # reaching in, the deepest point is often where two faces tie (rounding picks one): a face normal
    axes = np.abs(np.einsum("pk,pkl->pl", n_p[~outside], boxes.rotations[j[~outside]]))
    assert (~outside).sum() > 10 and np.allclose(np.sort(axes, axis=1), [0.0, 0.0, 1.0], atol=1e-12)
    assert swept_pairs_sd(c0[:0], c1[:0], radii[:0], boxes, j[:0])[0].shape == (0,)


def test_swept_sphere_through_a_thin_wall_collides():
    wall = Boxes.aabb([[0.5, -0.5, 0.0]], [[0.502, 0.5, 1.0]])  # 2 mm thick
    c0 = np.array([[0.40, 0.0, 0.5]])
    c1 = np.array([[0.60, 0.0, 0.5]])
    r = np.array([0.02])
    assert sphere_box_sd(c0, r, wall)[0][0, 0] > 0 and sphere_box_sd(c1, r, wall)[0][0, 0] > 0
    sd, s, n = swept_sphere_box_sd(c0, c1, r, wall)
    assert sd[0, 0] == pytest.approx(-0.001 - 0.02, abs=1e-9)  # the deepest point: mid-wall
    assert 0.45 < s[0, 0] < 0.56
    # and one that passes beside the wall does not
    sd2, _, _ = swept_sphere_box_sd(c0 + [0, 0.6, 0], c1 + [0, 0.6, 0], r, wall)
    assert sd2[0, 0] == pytest.approx(0.1 - 0.02, abs=1e-9)


def test_boxes_aabb_and_empty():
    b = Boxes.aabb([[0, 0, 0]], [[1, 2, 3]])
    np.testing.assert_allclose(b.centers, [[0.5, 1, 1.5]])
    np.testing.assert_allclose(b.half, [[0.5, 1, 1.5]])
    sd, n = sphere_box_sd(np.zeros((4, 3)), np.zeros(4), Boxes.empty())
    assert sd.shape == (4, 0)


@pytest.fixture(scope="module")
def fetch():
    from blind_cli.robot import load_fetch
    from blind_cli.scenario import RobotSpec

    return load_fetch(RobotSpec())


def test_path_is_free_catches_a_thin_wall_between_waypoints(fetch):
    q0 = 0.5 * (fetch.lower + fetch.upper)
    q1 = q0.copy()
    pan = fetch.joint_names.index("shoulder_pan_joint")
    q0[pan], q1[pan] = -0.6, 0.6  # the arm sweeps sideways
    q0, q1 = np.clip(q0, fetch.lower, fetch.upper), np.clip(q1, fetch.lower, fetch.upper)
    ee0, ee1 = fetch.fk(q0)[:3, 3], fetch.fk(q1)[:3, 3]
    mid = fetch.fk(0.5 * (q0 + q1))[:3, 3]
    # a 2 mm wall through the middle of the end effector's arc, perpendicular to its motion
    direction = (ee1 - ee0) / np.linalg.norm(ee1 - ee0)
    assert abs(direction[1]) > 0.9
    wall = Boxes.aabb(
        [[mid[0] - 0.05, mid[1] - 0.001, mid[2] - 0.05]], [[mid[0] + 0.05, mid[1] + 0.001, mid[2] + 0.05]]
    )
    Q = np.stack([q0, q1])
    assert robot_clearance(fetch, Q, wall).min() > 0  # both waypoints are free ...
    ok, seg = path_is_free(fetch, Q, wall, margin=0.0, max_joint_step=0.05, max_point_step=0.05)
    assert not ok and seg[0] < 0  # ... the motion between them is not
    # the same path with the wall moved out of the way is free
    far = Boxes.aabb(wall.centers - wall.half + [0, 0, 2.0], wall.centers + wall.half + [0, 0, 2.0])
    ok, seg = path_is_free(fetch, Q, far, margin=0.0, max_joint_step=0.05, max_point_step=0.05)
    obstacle, self_d = path_clearance(fetch, Q, far, 0.05, 0.05)
    assert ok == bool(self_d.min() >= 0) and seg[0] > 1.0


def test_point_signed_distance_matches_coal_for_every_primitive():
    from blind_cli.collision import point_signed_distance
    from blind_cli.world.scene import Obstacle, pose_matrix

    rng = np.random.default_rng(7)
    obstacles = [
        Obstacle("b", "box", (0.3, 0.2, 0.1), pose_matrix((0.1, 0.0, 0.2), (0.3, -0.2, 0.5)), True),
        Obstacle("c", "cylinder", (0.1, 0.4), pose_matrix((-0.2, 0.1, 0.0), (0.4, 0.1, 0.0)), True),
        Obstacle("s", "sphere", (0.15,), pose_matrix((0.0, -0.3, 0.1), (0.0, 0.0, 0.0)), True),
    ]
    shapes = {
        "box": lambda s: coal.Box(*s),
        "cylinder": lambda s: coal.Cylinder(*s),
        "sphere": lambda s: coal.Sphere(*s),
    }
    points = rng.uniform(-0.5, 0.5, (40, 3))
    r = 0.05  # a sphere of radius r: its signed distance is the centre's minus r, penetration included
    got = point_signed_distance(points, obstacles) - r
    req = coal.DistanceRequest()
    req.enable_signed_distance = True
    for o, ob in enumerate(obstacles):
        tf = coal.Transform3s(ob.pose[:3, :3].copy(), ob.pose[:3, 3].copy())
        for i, p in enumerate(points):
            t = coal.Transform3s()
            t.setTranslation(p)
            want = coal.distance(coal.Sphere(r), t, shapes[ob.type](ob.size), tf, req, coal.DistanceResult())
            if want > 0:
                assert got[i, o] == pytest.approx(want, abs=1e-6)
            else:  # coal's EPA depth is approximate inside; ours is the exact sdf(c) - r
                assert got[i, o] <= 0 and got[i, o] == pytest.approx(want, abs=0.01), (ob.type, got[i, o], want)
